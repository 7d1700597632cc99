"""What a run's bits depend on across machines (docs/install.md, "Across machines"): EvoTorch samples
with torch, whose CPU kernels are chosen per machine (ATEN_CPU_CAPABILITY: default, avx2, avx512).
A run started under one capability and resumed under another is the run never stopped."""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import needs_training

DECLOCO = [str(Path(sys.executable).with_name("decloco"))]


def _rows(run: Path) -> list[list[str]]:
    table = list(csv.reader((run / "generations.csv").open()))
    cut = table[0].index("wall_seconds")
    return [row[:cut] for row in table]


def _train(capability: str, *args: str) -> None:
    done = subprocess.run([*DECLOCO, "train", *args], capture_output=True, text=True, timeout=600,
                          env={**os.environ, "ATEN_CPU_CAPABILITY": capability})
    assert done.returncode == 0, done.stderr[-2000:]


@needs_training
@pytest.mark.parametrize("algorithm", ["pgpe", "snes"])
def test_a_run_resumed_under_another_torch_cpu_capability_is_the_run_never_stopped(tmp_path, algorithm, run_cli):
    """Started under torch's plainest kernels (default), resumed under avx2, against the run never
    stopped in this process (under the capability torch chose here: avx2 or avx512)."""
    config = tmp_path / "c.toml"
    config.write_text(f'[run]\ngenerations = 2\n[optimizer]\nalgorithm = "{algorithm}"\n')
    common = ["--preset", "smoke", "--config", str(config), "--threads", "1"]
    code, _, stderr = run_cli("train", *common, "--out", str(tmp_path / "whole"))
    assert code == 0, stderr
    _train("default", *common, "--generations", "1", "--out", str(tmp_path / "part"))
    _train("avx2", "--resume", str(tmp_path / "part"), "--generations", "2")
    assert _rows(tmp_path / "part") == _rows(tmp_path / "whole")
    best = [json.loads((tmp_path / name / "best.json").read_text())["params"] for name in ("whole", "part")]
    assert best[0] == best[1]
