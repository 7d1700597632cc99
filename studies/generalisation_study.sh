#!/usr/bin/env bash
# The generalisation study: DecLoco and SCN-0 trained on (b) the paper's four bodies plus the 16
# other standard bodies and (c) 200 generated bodies, 4 drawn per generation, at the physics-step
# budget of the perturbed study's four-body runs (popsize 32, 20 generations, 2 perturbed
# episodes per body: 30.7 M steps); pool (a), the paper's four, is that study's runs. Two lanes
# of single-thread runs on 2 cores:
#     studies/generalisation_study.sh A & studies/generalisation_study.sh B
# A stopped run resumes exactly where it left off.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

run() {  # NAME CONFIG CONTROLLER SEED
  local dir=studies/generalisation/$1
  if [[ -f $dir/checkpoint.pkl ]]; then
    "$DECLOCO" train --resume "$dir" --threads 1
  else
    "$DECLOCO" train --preset study --config "studies/configs/$2.toml" --controller "$3" --seed "$4" \
      --threads 1 --out "$dir"
  fi
}

case ${1:-} in
A) run generated-decloco-s0 pool-generated decloco 0; run others-decloco-s0 pool-others decloco 0
   run generated-scn0-s0 pool-generated scn0 0; run others-scn0-s0 pool-others scn0 0 ;;
B) run generated-decloco-s1 pool-generated decloco 1; run others-decloco-s1 pool-others decloco 1
   run generated-scn0-s1 pool-generated scn0 1; run others-scn0-s1 pool-others scn0 1 ;;
*) echo "usage: $0 A|B" >&2; exit 2 ;;
esac
