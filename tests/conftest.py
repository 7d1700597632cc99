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
