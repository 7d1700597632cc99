#!/usr/bin/env bash
# The study, from nothing to docs/results.md in one command:
#     studies/train.sh [--report-only]
# Trains, one after another, every run of studies/study.toml that is missing (resuming any
# that was interrupted: runs resume exactly), then runs `decloco report`, which writes
# docs/results.md, docs/results/*.png and models/. Each run is `decloco train --preset study`
# with one config of studies/configs/, a controller, a seed, a number of generations and,
# for specialists, one body. Sequentially on 2 free cores: about 5 hours; the runs as committed
# were trained two at a time (studies/optimizer_pilot.sh, studies/perturbed_study.sh).
# The deterministic study's runs (studies/deterministic-study.toml) came from studies/lanes.sh.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}

train() {  # DIR CONFIG CONTROLLER SEED GENERATIONS [BODIES]
  local dir=studies/$1 config=$2 controller=$3 seed=$4 generations=$5 bodies=${6:-}
  if [[ -f $dir/checkpoint.pkl ]]; then
    (( $(wc -l < "$dir/generations.csv") - 1 >= generations )) && return 0
    "$DECLOCO" train --resume "$dir" --generations "$generations"
  else
    "$DECLOCO" train --preset study --config "studies/configs/$config.toml" --controller "$controller" \
      --seed "$seed" --generations "$generations" --out "$dir" ${bodies:+--bodies "$bodies"}
  fi
}

if [[ ${1:-} != --report-only ]]; then
  # The shipped groups: SNES, the walking formulation, 2 perturbed episodes per body.
  train optimizers/snes-32x20 opt-snes decloco 0 20
  train optimizers/snes-32x20-s1 opt-snes decloco 1 20
  train perturbed/decloco-s2 opt-snes decloco 2 20
  for seed in 0 1 2; do train perturbed/scn0-s$seed opt-snes scn0 $seed 20; done
  for seed in 0 1 2; do train perturbed/mlp4-s$seed opt-snes mlp4 $seed 20; done
  # The study preset's own optimiser, PGPE + ClipUp (the pilot), for the fitness-study table.
  train optimizers/pgpe-32x20 opt-pgpe decloco 0 20
  train optimizers/pgpe-32x20-s1 opt-pgpe decloco 1 20
  # Specialists: the same training on one test body.
  train perturbed/specialist-babyb-s0 opt-snes decloco 0 20 babyb
  train perturbed/specialist-gecko-s0 opt-snes decloco 0 20 gecko
  # The paper's exact formulation at the same 30.7 M physics steps. The committed run was trained
  # to 20 generations before runs selected their model, then resumed to 40; trained from nothing
  # it goes through the same generations but may select another candidate at the end.
  train perturbed/paper-decloco-s0 paper decloco 0 40
fi
"$DECLOCO" report studies/study.toml --out docs/results.md --models models
# The README's GIF: the shipped DecLoco on a test body it never trained on, its median episode of 16.
MUJOCO_GL=${MUJOCO_GL:-egl} "$DECLOCO" render models/decloco.json --body "${GIF_BODY:-gecko}" --median-of 16 \
  -o "docs/decloco-${GIF_BODY:-gecko}.gif" --size 240x180 --fps 10
