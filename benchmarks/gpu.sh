#!/usr/bin/env bash
# On a machine with an NVIDIA GPU, from the repository root: install, test the warp engine
# on the GPU, and benchmark it (benchmarks/RESULTS.md, "MuJoCo Warp"). A few minutes, most
# of it the first compile of Warp's CUDA kernels. Results go to $OUT if set, else to
# benchmarks/results/gpu-DATE/:
#   setup.log, devices.txt, tests.log, warp_bench.json (steps/s against batch size, spider,
#   the C engine alongside at 254 worlds), warp_bench_nondeterministic.json (what bitwise
#   repeatability costs), generation.json (one 6 s generation of the paper: 254 worlds on
#   each of its 4 training bodies); then the fidelity measures (benchmarks/warp_vs_c.py on the
#   micro-perturbed episodes): fidelity_models.json (the shipped models' dx quartiles on six
#   bodies, 16 episodes, both backends) and fidelity_random_BODY.json (64 random solutions,
#   rank correlation of their perturbed fitness between backends against the C engine's own
#   between two seeds).
#     benchmarks/gpu.sh [all | bench | fidelity]    (default all; each stage under 10 minutes)
# Needs torch built with CUDA in .venv (the default Linux wheel from PyPI is).
set -euo pipefail
cd "$(dirname "$0")/.."
OUT="${OUT:-benchmarks/results/gpu-$(date +%Y-%m-%d)}"
mkdir -p "$OUT"
PY=.venv/bin/python

STAGE=${1:-all}
case $STAGE in all|bench|fidelity) ;; *) echo "usage: $0 [all|bench|fidelity]" >&2; exit 2 ;; esac

make setup > "$OUT/setup.log" 2>&1
{
    nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv || true
    "$PY" -c 'import torch, warp; warp.init(); print("torch", torch.__version__, "cuda", torch.cuda.is_available()); print("warp", warp.__version__, [str(d) for d in warp.get_devices()])'
} > "$OUT/devices.txt" 2>&1
cat "$OUT/devices.txt"

if [[ $STAGE != fidelity ]]; then
# The warp engine's tests on the GPU (make test runs them on Warp's CPU device).
DECLOCO_WARP_DEVICE=cuda timeout 480 "$PY" -m pytest tests/test_warp_engine.py -q -p no:cacheprovider \
    2>&1 | tee "$OUT/tests.log" || true

timeout 480 "$PY" benchmarks/warp_bench.py --device cuda --batches 64,254,1016,4096,8192 --seconds 1 \
    --repeats 3 --c-engine 254 --out "$OUT/warp_bench.json" > "$OUT/warp_bench.log" 2>&1 || true
tail -n 40 "$OUT/warp_bench.log"
timeout 240 "$PY" benchmarks/warp_bench.py --device cuda --batches 1016,4096 --seconds 1 --repeats 3 \
    --nondeterministic --out "$OUT/warp_bench_nondeterministic.json" > "$OUT/warp_bench_nondeterministic.log" 2>&1 || true
tail -n 5 "$OUT/warp_bench_nondeterministic.log"
timeout 300 "$PY" benchmarks/warp_bench.py --device cuda --bodies babya,insect,spider,ant --batches 254 \
    --seconds 6 --repeats 2 --out "$OUT/generation.json" > "$OUT/generation.log" 2>&1 || true
tail -n 20 "$OUT/generation.log"
fi

if [[ $STAGE != bench ]]; then
timeout 300 "$PY" benchmarks/warp_vs_c.py models models/decloco.json models/scn0.json models/mlp4.json \
    --perturb 1e-4 --repeats 16 --device cuda --out "$OUT/fidelity_models.json" > "$OUT/fidelity_models.log" 2>&1 || true
tail -n 20 "$OUT/fidelity_models.log"
for body in spider gecko; do
    timeout 150 "$PY" benchmarks/warp_vs_c.py random --body $body --solutions 64 --perturb 1e-4 --repeats 6 \
        --device cuda --out "$OUT/fidelity_random_$body.json" > "$OUT/fidelity_random_$body.log" 2>&1 || true
    tail -n 12 "$OUT/fidelity_random_$body.log"
done
fi
echo "results in $OUT"
