#!/usr/bin/env bash
# Which inputs let a shared controller carry to new bodies (README, "Controllers"): the three
# kinds that know their body (cpg, wave, global) beside DecLoco and SCN-0, trained with the
# walking formulation and SNES at the study's budget (popsize 32, 20 generations, 2 perturbed
# episodes per body: 30.7 M physics steps on four bodies), on the paper's four (opt-snes) and
# on 200 generated bodies, 4 drawn per generation (pool-generated). DecLoco and SCN-0 on both
# pools are the committed runs of the perturbed and generalisation studies (same configs).
#
# Stage 1, the pilot: one seed of each kind on each pool (6 runs).
# Stage 2: seeds 1 and 2 of the two most promising (kind, pool) pairs.
#
# Decision rule, stated before the pilot ran:
# - "Most promising" ranks the pilot runs by the share of the 100 held-out bodies
#   (generated:100:9, 8 micro-perturbed episodes each, RK4) whose median dx reaches 0.15 m,
#   ties broken by the held-out median dx; the two best pairs get stage 2.
# - A kind meets the issue's goal when, over its 3 seeds, the seed means are: share >= 80 % of
#   held-out bodies with median dx >= 0.15 m, and babyb and gecko median dx >= 0.25 m each.
# - A kind "carries better" than DecLoco / SCN-0 on the same pool when the 95 % bootstrap
#   interval over seeds of the difference of held-out medians lies above 0 (below: worse;
#   otherwise undecided), the rule of the generalisation study.
#
# Two lanes of single-thread runs on 2 cores; a stopped run resumes exactly:
#     studies/body_aware_study.sh A & studies/body_aware_study.sh B
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

run() {  # NAME CONFIG CONTROLLER SEED
  local dir=studies/body-aware/$1
  if [[ -f $dir/checkpoint.pkl ]]; then
    "$DECLOCO" train --resume "$dir" --threads 1
  else
    "$DECLOCO" train --preset quick --config "studies/configs/$2.toml" --controller "$3" --seed "$4" \
      --threads 1 --out "$dir"
  fi
}

case ${1:-} in
A) run four-wave-s0 opt-snes wave 0; run four-global-s0 opt-snes global 0; run four-cpg-s0 opt-snes cpg 0 ;;
B) run generated-wave-s0 pool-generated wave 0; run generated-global-s0 pool-generated global 0
   run generated-cpg-s0 pool-generated cpg 0 ;;
*) echo "usage: $0 A|B" >&2; exit 2 ;;
esac
