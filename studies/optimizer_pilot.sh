#!/usr/bin/env bash
# The optimiser comparison at equal physics steps (issue: "the optimizer is part of the
# question"): the study preset (walking formulation, 2 micro-perturbed episodes per body,
# 32 x 20) with PGPE + ClipUp, PGPE 64 x 10, SNES and CMA-ES, DecLoco, seed 0. The centre is
# measured on 16 perturbed episodes per training body 10 times in each run (every 2
# generations; every generation for 64 x 10). Two lanes of single-thread runs on 2 cores:
#     studies/optimizer_pilot.sh A & studies/optimizer_pilot.sh B   (then C & D: second seeds)
# Runs resume exactly where a stopped one left off.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

run() {  # NAME CONFIG [SEED]
  local dir=studies/optimizers/$1
  if [[ -f $dir/checkpoint.pkl ]]; then
    "$DECLOCO" train --resume "$dir" --threads 1
  else
    "$DECLOCO" train --preset study --config "studies/configs/$2.toml" --seed "${3:-0}" --threads 1 --out "$dir"
  fi
}

case ${1:-} in
A) run pgpe-32x20 opt-pgpe; run cmaes-32x20 opt-cmaes ;;
B) run snes-32x20 opt-snes; run pgpe-64x10 opt-pgpe-64x10 ;;
# Second seeds of the two that learned best (docs/fitness-study.md §6).
C) run pgpe-32x20-s1 opt-pgpe 1 ;;
D) run snes-32x20-s1 opt-snes 1 ;;
*) echo "usage: $0 A|B|C|D" >&2; exit 2 ;;
esac
