#!/usr/bin/env bash
# The engine's lanes (one single-threaded rollout per thread, meeting at the end of a run)
# against the shared pool they replaced (one threaded rollout call per control period), side
# by side: `decloco bench --json` of each, interleaved ROUNDS times, on the same workload.
#     benchmarks/lanes_vs_pool.sh POOL_CHECKOUT [ROUNDS [SECONDS]] > results.jsonl
# POOL_CHECKOUT: a folder holding the src/ of commit 48f90da, the last with the shared pool
# (mkdir POOL_CHECKOUT && git archive 48f90da src | tar -x -C POOL_CHECKOUT).
set -euo pipefail
cd "$(dirname "$0")/.."
POOL=$1; ROUNDS=${2:-3}; SECONDS_PER_EPISODE=${3:-6}
PY=${PY:-.venv/bin/python}
for round in $(seq "$ROUNDS"); do
  for side in lanes pool; do
    src=src; [[ $side == pool ]] && src=$POOL/src
    load=$(cut -d' ' -f1 /proc/loadavg)
    PYTHONPATH=$src "$PY" -c "from decloco.cli import main; main()" bench --json --episodes 64 --threads 2 --pairs 3 --seconds "$SECONDS_PER_EPISODE" \
      | "$PY" -c "import json,sys; d=json.load(sys.stdin); d.update(side='$side', round=$round, load_before=$load); print(json.dumps(d))"
  done
done
