#!/usr/bin/env bash
# How this session's runs were scheduled on 2 cores: two lanes of single-thread runs.
set -euo pipefail
cd "$(dirname "$0")/.."
D=.venv/bin/decloco
t() { $D train --preset study --config studies/configs/$2.toml --controller $3 --seed $4 --generations 20 --threads 1 --out studies/$1 ${5:+--bodies $5}; }
case $1 in
A) t walk-scn0-s1 walk scn0 1; t paper-decloco-s0 paper decloco 0; t walk-mlp4-s1 walk mlp4 1; t walk-specialist-babyb-s0 walk decloco 0 babyb ;;
B) t walk-decloco-s1 walk decloco 1; t walk-scn0-s0 walk scn0 0; t walk-mlp4-s0 walk mlp4 0; t walk-specialist-gecko-s0 walk decloco 0 gecko ;;
esac
