#!/usr/bin/env bash
# Create a throwaway virtual environment with Revolve2 1.2.4, for
# benchmarks/revolve2_simulate_scenes.py only.
#
# Revolve2 is never a dependency of decloco: it pins numpy<2 and mujoco<3
# (it pulls mujoco 2.3.7), so it lives in its own venv, outside the repository.
#
# Usage: benchmarks/make_revolve2_venv.sh [VENV_DIR]
#   VENV_DIR defaults to ${TMPDIR:-/tmp}/revolve2-1.2.4-venv
# Needs python3.11 (Revolve2 1.2.4 requires >=3.10,<3.12) and access to PyPI.
set -euo pipefail

venv="${1:-${TMPDIR:-/tmp}/revolve2-1.2.4-venv}"
python="${PYTHON:-python3.11}"

"$python" -m venv "$venv"
# On PyPI the simulator package is revolve2-mujoco-simulator
# (there is no revolve2-simulators-mujoco-simulator).
"$venv/bin/pip" install revolve2-modular-robot-simulation==1.2.4 revolve2-mujoco-simulator==1.2.4 revolve2-standards==1.2.4

echo "Revolve2 venv ready: $venv"
echo "Run: $venv/bin/python benchmarks/revolve2_simulate_scenes.py --episodes 64 --threads 2"
