#!/usr/bin/env bash
# The reproduction study, from nothing to docs/results.md in one command:
#     studies/train.sh [--report-only]
# Trains, one after another, every run of studies/study.toml that is missing (resuming any
# that was interrupted: runs resume exactly), then runs `decloco report`, which writes
# docs/results.md, docs/results/*.png and models/. Each run is `decloco train --preset quick`
# with one config of studies/configs/, a controller, a seed, a number of generations and,
# for specialists, one body. Sequentially on 2 free cores: about 2.5 hours.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

train() {  # NAME CONFIG CONTROLLER SEED GENERATIONS [BODIES]
  local name=$1 config=$2 controller=$3 seed=$4 generations=$5 bodies=${6:-}
  local dir=studies/$name
  if [[ -f $dir/checkpoint.pkl ]]; then
    (( $(wc -l < "$dir/generations.csv") - 1 >= generations )) && return 0
    "$DECLOCO" train --resume "$dir" --generations "$generations"
  else
    "$DECLOCO" train --preset quick --config "studies/configs/$config.toml" --controller "$controller" \
      --seed "$seed" --generations "$generations" --out "$dir" ${bodies:+--bodies "$bodies"}
  fi
}

if [[ ${1:-} != --report-only ]]; then
  # Calibrations, stopped where docs/fitness-study.md says why.
  train cal-paper-small-init-decloco-s0 paper-small-init decloco 0 10
  train cal-fwd-min-decloco-s0 fwd-min decloco 0 10
  train cal-fast-min-decloco-s0 fast-min decloco 0 6
  # The study: the walking formulation for the three controllers, the paper's as is, specialists.
  train walk-decloco-s0 walk decloco 0 20    # started as the calibration cal-fast-mean
  train walk-decloco-s1 walk decloco 1 20
  train walk-scn0-s0 walk scn0 0 20
  train walk-scn0-s1 walk scn0 1 20
  train walk-mlp4-s0 walk mlp4 0 20
  train walk-mlp4-s1 walk mlp4 1 20
  train paper-decloco-s0 paper decloco 0 20
  train walk-specialist-babyb-s0 walk decloco 0 20 babyb
  train walk-specialist-gecko-s0 walk decloco 0 20 gecko
fi
"$DECLOCO" report studies/study.toml --out docs/results.md --models models
# The README's GIF: the shipped DecLoco on a test body it never trained on (babyb: of the
# two test bodies, the one it walks on; docs/results.md has both).
MUJOCO_GL=${MUJOCO_GL:-egl} "$DECLOCO" render models/decloco.json --body "${GIF_BODY:-babyb}" \
  -o "docs/decloco-${GIF_BODY:-babyb}.gif" --size 240x180 --fps 10
