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
#     studies/body_aware_study.sh A & studies/body_aware_study.sh B      (stage 1)
#     studies/body_aware_study.sh C & studies/body_aware_study.sh D      (stage 2)
#
# Stage 1's ranking (share >= 0.15 m, then held-out median dx; measures/*.json): wave on the
# generated pool 34 % (+0.057 m), wave on the four 34 % (+0.045 m), cpg on the four 31 %,
# global on the four 26 %, global on the pool 6 %, cpg on the pool 3 %. Stage 2 is therefore
# wave on both pools, seeds 1 and 2.
#
# Stage 3, steering (2026-12-18): on the dev set generated:20:5, wave-four's gaits turn the new
# bodies by a median 57-94 degrees in 6 s (40 % by more than 90), 62 % of the moving ones travel
# sideways (45-135 degrees off +x) and 13 % backwards, so a reversed clock did not help (fitness study §9).
# `steer` adds a turn signal to the wave. Its pilot is one seed on the four (E), at the same
# budget and seed as four-wave-s0. Rule, stated before it ran: steer gets seeds 1 and 2 when its
# share of held-out bodies at median dx >= 0.15 m is at least four-wave-s0's 34 %; a seed-0 pilot
# decides nothing against wave on its own.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

run() {  # NAME CONFIG CONTROLLER SEED
  local dir=studies/body-aware/$1
  if [[ -f $dir/checkpoint.pkl ]]; then
    "$DECLOCO" train --resume "$dir" --threads 1
  else
    "$DECLOCO" train --preset study --config "studies/configs/$2.toml" --controller "$3" --seed "$4" \
      --threads 1 --out "$dir"
  fi
}

case ${1:-} in
A) run four-wave-s0 opt-snes wave 0; run four-global-s0 opt-snes global 0; run four-cpg-s0 opt-snes cpg 0 ;;
B) run generated-wave-s0 pool-generated wave 0; run generated-global-s0 pool-generated global 0
   run generated-cpg-s0 pool-generated cpg 0 ;;
C) run four-wave-s1 opt-snes wave 1; run four-wave-s2 opt-snes wave 2 ;;
D) run generated-wave-s1 pool-generated wave 1; run generated-wave-s2 pool-generated wave 2 ;;
E) run four-steer-s0 opt-snes steer 0 ;;
*) echo "usage: $0 A|B|C|D|E" >&2; exit 2 ;;
esac
