#!/usr/bin/env bash
# Here, where the package registries are: everything benchmarks/gpu.sh installs on the GPU
# machine, which reaches no registry (docs/gpu.md). Downloads the wheels its Python lacks
# (Python 3.12, x86-64 Linux: MuJoCo, MuJoCo Warp, warp-lang) and builds decloco's own, then cuts
# them into parts that each fit one command's carry beside the working tree (64 MiB in all):
# warp-lang's 150 MB wheel travels as byte chunks, joined and checked there against
# .gpu/MANIFEST (sha256 of every whole file). Writes .gpu/part-1 .. .gpu/part-N (ignored by git)
# and prints the calls that send them.
#     benchmarks/gpu_wheels.sh [PYTHON_VERSION]      (default 3.12: the GPU machine's)
set -euo pipefail
cd "$(dirname "$0")/.."
VERSION=${1:-3.12}
PY=${PY:-.venv/bin/python}
OUT=.gpu
# Wheels the GPU machine's Python does not have (its package list: numpy, torch, matplotlib,
# rich, click, scipy, absl-py, etils, imageio, threadpoolctl are there). mujoco-studio, glfw and
# pyopengl serve the viewer only: decloco's GPU stages never import them.
WHEELS=(mujoco-core==4.0.1 mujoco==4.0.1 mujoco-warp==4.0.0 warp-lang==1.20.1)

rm -rf "$OUT" && mkdir -p "$OUT/wheels" "$OUT/chunks"
"$PY" -m pip download -q --no-deps --only-binary=:all: --python-version "$VERSION" --implementation cp \
    --platform manylinux_2_28_x86_64 --platform manylinux_2_27_x86_64 --platform manylinux_2_17_x86_64 \
    --platform manylinux2014_x86_64 -d "$OUT/wheels" "${WHEELS[@]}"
"$PY" -m pip wheel -q --no-deps --no-build-isolation -w "$OUT/wheels" . >/dev/null
(cd "$OUT/wheels" && sha256sum -- *.whl) > "$OUT/MANIFEST"

# What one command may carry beside the working tree (tracked files and untracked ones git
# does not ignore travel with every command).
TREE=$( (git ls-files -z; git ls-files -z --others --exclude-standard) | xargs -0 -r stat -c %s -- 2>/dev/null \
        | awk '{s += $1} END {print s + 0}')
LIMIT=$(( 62 * 1024 * 1024 - TREE ))
(( LIMIT > 8 * 1024 * 1024 )) || { echo "the working tree ($((TREE / 1048576)) MiB) leaves no room to carry wheels" >&2; exit 1; }
CHUNK=$(( LIMIT - 1024 * 1024 ))

# Cut every wheel larger than a chunk into byte chunks (NAME.chunk-000, -001, ...).
for wheel in "$OUT"/wheels/*.whl; do
    if (( $(stat -c %s "$wheel") > CHUNK )); then
        split -b "$CHUNK" -d -a 3 "$wheel" "$OUT/chunks/$(basename "$wheel").chunk-"
        rm "$wheel"
    fi
done
# Fill parts in order, each under the limit (a greedy pass over the files, largest first).
part=1; used=0
mkdir -p "$OUT/part-$part"
cp "$OUT/MANIFEST" "$OUT/part-$part/"
for file in $(ls -S "$OUT"/chunks/* "$OUT"/wheels/*.whl 2>/dev/null); do
    size=$(stat -c %s "$file")
    if (( used + size > LIMIT )); then
        part=$((part + 1)); used=0; mkdir -p "$OUT/part-$part"
    fi
    mv "$file" "$OUT/part-$part/"
    used=$((used + size))
done
rmdir "$OUT/wheels" "$OUT/chunks"
echo "$part" > "$OUT/part-$part/PARTS"
for p in $(seq 1 "$part"); do echo "$part" > "$OUT/part-$p/PARTS"; done

echo "wrote $part parts under $OUT/ (at most $((LIMIT / 1048576)) MiB each beside a $((TREE / 1048576)) MiB tree):"
for p in $(seq 1 "$part"); do
    echo "  part-$p: $(du -sh "$OUT/part-$p" | cut -f1)  $(ls "$OUT/part-$p" | grep -v -e MANIFEST -e PARTS | tr '\n' ' ')"
done
echo "on the GPU machine, one call after another while it stays warm (docs/gpu.md):"
for p in $(seq 1 $((part - 1))); do
    echo "  run  command='benchmarks/gpu.sh receive'  carry=['$OUT/part-$p']"
done
echo "  run  command='benchmarks/gpu.sh all'      carry=['$OUT/part-$part']   (receives it, installs, measures)"
