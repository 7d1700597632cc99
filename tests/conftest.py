"""Shared fixtures: paths to the reference data and a quick way to call the CLI."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from decloco.cli import main

DATA = Path(__file__).parent / "data"

# Training needs torch, EvoTorch and Ray; the rest of decloco does not (docs/install.md). On a
# Python without them (the torch-free subset run on Python 3.12) the tests that train skip.
needs_training = pytest.mark.skipif(
    any(importlib.util.find_spec(name) is None for name in ("torch", "evotorch", "ray")),
    reason="trains: needs torch, EvoTorch and Ray, which this Python does not have")


# make test's two workers take whole files (--dist loadfile) in collection order, each the next
# file when it is free: the slowest files go first (longest first), so that none of them starts
# while the other worker is nearly done. The rest keep their order. `make test` (--durations=10)
# prints the slowest tests at its end.
SLOWEST_FIRST = ("test_faults_ray.py", "test_study.py", "test_trackers.py", "test_faults.py", "test_warp_engine.py",
                 "test_machines.py", "test_portable.py", "test_api.py", "test_demo.py", "test_perturbation.py",
                 "test_training.py")  # test_warp_engine compiles Warp's kernels on a fresh machine (about 50 s)


def pytest_configure(config):
    # xdist 3.8+ orders the files by how many tests each holds (--loadscope-reorder, its default),
    # which put 135 quick tests of test_bodies.py first and the Ray faults last: keep ours.
    if hasattr(config.option, "loadscopereorder"):
        config.option.loadscopereorder = False


def pytest_collection_modifyitems(session, config, items):
    rank = {name: index for index, name in enumerate(SLOWEST_FIRST)}
    items.sort(key=lambda item: rank.get(item.path.name, len(rank)))  # stable: within a file, its order


@pytest.fixture(scope="session")
def revolve2_reference() -> dict:
    """Numbers Revolve2 1.2.4's own pipeline gives for the 22 bodies (tests/data/REVOLVE2_FACTS.md)."""
    return json.loads((DATA / "revolve2_reference.json").read_text())["bodies"]


@pytest.fixture
def run_cli(capsys):
    """Run ``decloco ARGS`` in-process; returns (exit code, stdout, stderr)."""

    def run(*args: str) -> tuple[int, str, str]:
        try:
            main(list(args))
            code = 0
        except SystemExit as exit_:
            code = exit_.code if isinstance(exit_.code, int) else 1
        captured = capsys.readouterr()
        return code, captured.out, captured.err

    return run
