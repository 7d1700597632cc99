#!/usr/bin/env bash
# Does cheaper physics buy better controllers? (docs/fitness-study.md, "Physics for search")
# DecLoco, the walking formulation with SNES (opt-snes), on the same 2-core machine:
# - RK4 at the study's budget: 20 generations of 32 (the committed runs optimizers/snes-32x20
#   and optimizers/snes-32x20-s1, seeds 0 and 1);
# - implicitfast at 1 ms with three times the generations (60 of 32), judged on RK4 (its centre
#   checks and final selection: [judge] integrator = "rk4"), seeds 0 and 1.
# Three times the generations rather than the population: at this budget the runs are far from
# converged (the fitness still climbs at generation 20), so more steps of the search, not a
# better estimate of each step, is what the saved time should buy; the population of 32 and
# the 2 perturbed episodes per body stay the study's.
#
# Decision rule, stated before the implicitfast runs: every model is judged by the perturbed
# measure on RK4 (16 episodes per body) on the six bodies and on generated:100:9 (8 each).
# Implicitfast-trained models are "at least as good" when the seed mean of the six bodies'
# median dx (mean over the six) is no more than 0.05 m below RK4's and the seed mean of the
# held-out median dx no more than 0.02 m below RK4's. If so, the quick preset trains on
# implicitfast (judged on RK4) and README says so with the numbers; if not, RK4 stays.
#     studies/physics_study.sh [SEED]
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}
seed=${1:-0}
dir=studies/physics/implicitfast-decloco-s$seed
if [[ -f $dir/checkpoint.pkl ]]; then
  "$DECLOCO" train --resume "$dir" --threads 1
else
  "$DECLOCO" train --preset study --config studies/configs/opt-snes-implicitfast.toml --controller decloco \
    --seed "$seed" --generations 60 --threads 1 --out "$dir"
fi
