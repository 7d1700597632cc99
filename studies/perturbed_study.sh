#!/usr/bin/env bash
# The study re-done on the perturbed measure (docs/fitness-study.md §6 chose the optimiser):
# the study preset (walking formulation, 2 micro-perturbed episodes per body and generation)
# with SNES, 32 x 20: 30.7 M physics steps per four-body run, twice the old study's 15.4 M.
# DecLoco's seeds 0 and 1 are the optimiser pilot's SNES runs (studies/optimizers/snes-32x20*,
# the same configuration); this trains the rest in two lanes of single-thread runs:
#     studies/perturbed_study.sh A & studies/perturbed_study.sh B
# A stopped run resumes exactly where it left off.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

run() {  # NAME CONTROLLER SEED [BODIES]
  local dir=studies/perturbed/$1
  if [[ -f $dir/checkpoint.pkl ]]; then
    "$DECLOCO" train --resume "$dir" --threads 1
  else
    "$DECLOCO" train --preset study --config studies/configs/opt-snes.toml --controller "$2" \
      --seed "$3" --threads 1 --out "$dir" ${4:+--bodies "$4"}
  fi
}

case ${1:-} in
A) run decloco-s2 decloco 2; run scn0-s1 scn0 1; run mlp4-s0 mlp4 0; run mlp4-s2 mlp4 2 ;;
B) run scn0-s0 scn0 0; run specialist-gecko-s0 decloco 0 gecko; run specialist-babyb-s0 decloco 0 babyb
   run scn0-s2 scn0 2; run mlp4-s1 mlp4 1 ;;
# The baseline: the paper's exact formulation (deterministic episodes, PGPE + ClipUp at the
# paper's speeds), the old study's run copied here and resumed from 20 to 40 generations, so it
# too has 30.7 M physics steps.
C) [[ -d studies/perturbed/paper-decloco-s0 ]] || cp -r studies/paper-decloco-s0 studies/perturbed/
   "$DECLOCO" train --resume studies/perturbed/paper-decloco-s0 --generations 40 --threads 1 ;;
# Second seeds of the specialists, where time allows.
D) run specialist-gecko-s1 decloco 1 gecko; run specialist-babyb-s1 decloco 1 babyb ;;
*) echo "usage: $0 A|B|C|D" >&2; exit 2 ;;
esac
