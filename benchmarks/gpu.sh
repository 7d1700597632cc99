#!/usr/bin/env bash
# The MuJoCo Warp engine on the GPU machine as it is (docs/gpu.md): offline, its own Python 3.12
# with CUDA torch, numpy, matplotlib, rich, click and scipy, and nothing else of ours. It installs
# decloco and the wheels benchmarks/gpu_wheels.sh prepared here (.gpu/part-1 .. part-N) with
# `pip install --no-index --no-deps --target`, then measures, all in the command that carries the
# last part. From the repository root, one call per part while the machine stays warm:
#     benchmarks/gpu.sh receive      a part (every part but the last): kept under $GPU_STORE
#     benchmarks/gpu.sh all          the last part: install, then bench and fidelity (6 min at most)
#     benchmarks/gpu.sh bench | fidelity | ladder | tests | install      one stage (install: the imports only)
# Results go to $OUT (the device tool's folder) if set, else benchmarks/results/gpu-DATE/:
#   install.log, devices.txt; bench: warp_bench.json (steps/s against batch size, spider, the C
#   engine alongside at 254 worlds), warp_bench_nondeterministic.json (what bitwise repeatability
#   costs), generation.json (one 6 s generation of the paper: 254 worlds on each of its 4
#   training bodies); fidelity (benchmarks/warp_vs_c.py on micro-perturbed episodes):
#   fidelity_models.json (the shipped models' dx quartiles on six bodies, 16 episodes, both
#   backends), fidelity_random_BODY.json (64 random solutions' rank agreement between backends
#   against the C engine's own between two seeds); ladder (issue 37's search physics on Warp):
#   ladder_warp.json and ladder_c.json, each setting of benchmarks/search_cost.py against RK4 at
#   1 ms on the same episodes, on Warp and on the C engine; tests: tests.log (the warp engine's tests).
# Environment: GPU_PYTHON (python3), GPU_STORE (/tmp/decloco-gpu), GPU_DEVICE (cuda; `cpu`
# rehearses every stage on Warp's CPU device at toy sizes, as docs/gpu.md does here),
# GPU_INSTALL (1; 0: GPU_PYTHON has decloco and the wheels already, as the development venv).
set -euo pipefail
cd "$(dirname "$0")/.."
STAGE=${1:-all}
case $STAGE in receive|install|all|bench|fidelity|ladder|tests) ;;
    *) echo "usage: $0 [receive|install|all|bench|fidelity|ladder|tests]" >&2; exit 2 ;; esac
PY=${GPU_PYTHON:-python3}
STORE=${GPU_STORE:-/tmp/decloco-gpu}
DEVICE=${GPU_DEVICE:-cuda}
OUT="${OUT:-benchmarks/results/gpu-$(date +%Y-%m-%d)}"
mkdir -p "$OUT" "$STORE/files"

# Every part carried by this command joins the store (a part left by an earlier call stays).
for part in .gpu/part-*; do
    [[ -d $part ]] || continue
    cp -f "$part"/* "$STORE/files/"
    echo "received $part: $(ls "$part" | grep -v -e MANIFEST -e PARTS | tr '\n' ' ')"
done
[[ $STAGE == receive ]] && exit 0

# Install once per machine: join the chunks, check every wheel against the manifest, install.
SITE=$STORE/site
if [[ ${GPU_INSTALL:-1} == 0 ]]; then
    SITE=  # the Python has decloco and every wheel already (a rehearsal with the development venv)
elif [[ ! -f $SITE/.installed ]]; then
    [[ -f $STORE/files/MANIFEST ]] || { echo "no parts received: run benchmarks/gpu_wheels.sh here first, then receive each part" >&2; exit 3; }
    cd "$STORE/files"
    for first in *.chunk-000; do
        [[ -e $first ]] || continue
        wheel=${first%.chunk-000}
        cat "$wheel".chunk-* > "$wheel.joining" && mv "$wheel.joining" "$wheel"
    done
    if ! sha256sum --quiet -c MANIFEST; then
        echo "parts missing or damaged (received: $(ls | grep -c chunk) chunks; of $(cat PARTS) parts): receive every part, then rerun" >&2
        exit 3
    fi
    cd - >/dev/null
    "$PY" -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --upgrade --target "$SITE" \
        $(awk '{print "'"$STORE"'/files/" $2}' "$STORE/files/MANIFEST") > "$OUT/install.log" 2>&1 \
        || { tail -n 5 "$OUT/install.log" >&2; exit 4; }
    touch "$SITE/.installed"
fi
[[ -z $SITE ]] || export PYTHONPATH=$SITE${PYTHONPATH:+:$PYTHONPATH}
export MUJOCO_GL=${MUJOCO_GL:-egl}
{
    nvidia-smi --query-gpu=name,memory.total,driver_version --format=csv 2>/dev/null || echo "no nvidia-smi"
    "$PY" -c 'import sys, numpy, mujoco, decloco, warp, mujoco_warp; warp.init()
print("python", sys.version.split()[0], "numpy", numpy.__version__, "mujoco", mujoco.__version__, "decloco", decloco.__file__)
print("warp", warp.__version__, [str(d) for d in warp.get_devices()])
try:
    import torch; print("torch", torch.__version__, "cuda", torch.cuda.is_available())
except ImportError:
    print("torch: not installed (the warp engine needs it)")'
} > "$OUT/devices.txt" 2>&1 || { cat "$OUT/devices.txt" >&2; exit 5; }
cat "$OUT/devices.txt"
[[ $STAGE == install ]] && exit 0

# Sizes: the GPU's; on Warp's CPU device a rehearsal of the same calls at toy sizes.
if [[ $DEVICE == cuda ]]; then
    BATCHES=64,254,1016,4096,8192 NONDET=1016,4096 EPISODE_S=1 REPEATS=3 GENERATION="--batches 254 --seconds 6 --repeats 2"
    MODELS="--repeats 16" RANDOM_N="--solutions 64 --repeats 6" C_ENGINE=254 T=1
    LADDER="--episodes 1016 --seconds 2 --rounds 3 --bodies spider,gecko" LADDER_C="--episodes 32 --seconds 2 --rounds 3 --bodies spider,gecko"
else
    BATCHES=4,8 NONDET=4 EPISODE_S=0.05 REPEATS=1 GENERATION="--batches 4 --seconds 0.1 --repeats 1"
    MODELS="--repeats 2 --seconds 0.2 --bodies spider" RANDOM_N="--solutions 4 --repeats 2 --seconds 0.2" C_ENGINE=4 T=3
    LADDER="--episodes 4 --seconds 0.1 --rounds 1 --bodies spider --rungs 0,1,4" LADDER_C=$LADDER
fi

if [[ $STAGE == tests ]]; then
    DECLOCO_WARP_DEVICE=$DEVICE timeout $((480 * T)) "$PY" -m pytest tests/test_warp_engine.py -q -p no:cacheprovider \
        2>&1 | tee "$OUT/tests.log" || true
fi

if [[ $STAGE == all || $STAGE == bench ]]; then
    timeout $((120 * T)) "$PY" benchmarks/warp_bench.py --device "$DEVICE" --batches "$BATCHES" --seconds "$EPISODE_S" \
        --repeats "$REPEATS" --c-engine "$C_ENGINE" --out "$OUT/warp_bench.json" > "$OUT/warp_bench.log" 2>&1 || true
    tail -n 20 "$OUT/warp_bench.log"
    timeout $((40 * T)) "$PY" benchmarks/warp_bench.py --device "$DEVICE" --batches "$NONDET" --seconds "$EPISODE_S" \
        --repeats "$REPEATS" --nondeterministic --out "$OUT/warp_bench_nondeterministic.json" \
        > "$OUT/warp_bench_nondeterministic.log" 2>&1 || true
    tail -n 5 "$OUT/warp_bench_nondeterministic.log"
    # shellcheck disable=SC2086
    timeout $((60 * T)) "$PY" benchmarks/warp_bench.py --device "$DEVICE" --bodies babya,insect,spider,ant $GENERATION \
        --out "$OUT/generation.json" > "$OUT/generation.log" 2>&1 || true
    tail -n 10 "$OUT/generation.log"
fi

if [[ $STAGE == all || $STAGE == fidelity ]]; then
    # shellcheck disable=SC2086
    timeout $((60 * T)) "$PY" benchmarks/warp_vs_c.py models models/decloco.json models/scn0.json models/mlp4.json \
        --perturb 1e-4 $MODELS --device "$DEVICE" --out "$OUT/fidelity_models.json" > "$OUT/fidelity_models.log" 2>&1 || true
    tail -n 12 "$OUT/fidelity_models.log"
    for body in spider gecko; do
        # shellcheck disable=SC2086
        timeout $((35 * T)) "$PY" benchmarks/warp_vs_c.py random --body $body --perturb 1e-4 $RANDOM_N \
            --device "$DEVICE" --out "$OUT/fidelity_random_$body.json" > "$OUT/fidelity_random_$body.log" 2>&1 || true
        tail -n 6 "$OUT/fidelity_random_$body.log"
    done
fi
if [[ $STAGE == ladder ]]; then  # not in `all`: the 15 minutes a session has go to bench and fidelity first
    # shellcheck disable=SC2086
    timeout $((240 * T)) "$PY" benchmarks/search_cost.py --backend warp --warp-device "$DEVICE" $LADDER \
        --out "$OUT/ladder_warp.json" > "$OUT/ladder_warp.log" 2>&1 || true
    tail -n 4 "$OUT/ladder_warp.log"
    # shellcheck disable=SC2086
    timeout $((120 * T)) "$PY" benchmarks/search_cost.py $LADDER_C --out "$OUT/ladder_c.json" > "$OUT/ladder_c.log" 2>&1 || true
    tail -n 4 "$OUT/ladder_c.log"
fi
echo "results in $OUT"
