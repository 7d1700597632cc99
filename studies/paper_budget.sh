#!/usr/bin/env bash
# The paper's experiment as written, at the paper's budget (issue 21, item 3):
#     studies/paper_budget.sh [THREADS]
# `--preset paper` (its fitness 3·dx² − M − σ_A with min over bodies, bounds (−1, 1), PGPE +
# ClipUp, popsize 254, babya, insect, spider and ant, 6 s deterministic RK4 episodes), seed 0,
# to generation 150, where the paper reads its best: 914,400,000 physics steps per run. DecLoco
# first, then SCN-0 (Figure 8's comparison at the same budget). Each run resumes exactly where
# its last checkpoint left it, so the study spans sessions: about 3.2 min a generation with 2
# threads on 2 free cores (AMD EPYC), about 8 min with 1 thread beside another run.
# Then `decloco report studies/study.toml` writes its section of docs/results.md.
#
# The rules, stated before generation 150 was read (src/decloco/reporting/budget.py):
#   Figure 6, converges after about 100 generations: at most 5 % of the gain of the best fitness so
#     far (generation 1 to 150) comes after generation 100.
#   Figure 7a, the test bodies beat insect and spider: babyb's and gecko's median fitness (16
#     micro-perturbed episodes) both above insect's and spider's.
#   Figure 7a, stable: on each of the six bodies dx's p10 to p90 over those episodes within 0.05 m.
#   Figure 8, DecLoco as good as SCN-0: their perturbed training fitness within 10 % of DecLoco's.
#   Walks (the study's claim on the paper's fitness): |dx| at least 0.25 m on each of the six.
set -euo pipefail
cd "$(dirname "$0")/.."
DECLOCO=${DECLOCO:-.venv/bin/decloco}
THREADS=${1:-1}

train() {  # DIR CONTROLLER
  local dir=studies/paper-budget/$1 controller=$2
  if [[ -f $dir/checkpoint.pkl ]]; then
    (( $(wc -l < "$dir/generations.csv") - 1 >= 150 )) && return 0
    "$DECLOCO" train --resume "$dir" --threads "$THREADS"  # config.toml records the last resume's threads
  else
    "$DECLOCO" train --preset paper --controller "$controller" --seed 0 --generations 150 --threads "$THREADS" --out "$dir"
  fi
}

train decloco-s0 decloco
train scn0-s0 scn0
"$DECLOCO" report studies/study.toml --out docs/results.md --models models
