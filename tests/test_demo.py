"""``decloco demo`` runs the whole pipeline: train, evaluate, plot, film."""

from __future__ import annotations

import json
import re

import imageio.v3 as iio
import numpy as np
import pytest


def test_demo_with_the_smoke_preset_leaves_every_artefact(run_cli, tmp_path):
    """On every core (--threads 0): demo --threads 0 once trained fully and then failed in evaluate."""
    out = tmp_path / "demo"
    code, stdout, stderr = run_cli("demo", "--preset", "smoke", "--out", str(out), "--threads", "0")
    assert code == 0, stderr
    for name in ("best.json", "generations.csv", "config.toml", "evaluation.json", "gecko.mp4"):
        assert (out / name).is_file(), name
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert len(evaluation["bodies"]) == 22
    assert (out / "figures" / "fig8_ablation.png").stat().st_size > 0
    assert len(list((out / "figures").rglob("*.png"))) >= 5
    assert len(iio.imread(out / "gecko.mp4")) > 1
    assert f"In {out}/" in stdout
    closing = stdout.strip().splitlines()[-1]  # this run beside the shipped model, on the same six bodies
    assert closing.startswith("Beside the shipped model")
    assert re.search(r"; models/decloco\.json [+-]\d", closing) and closing.count(" of 6") == 2  # both measured
    assert all(name in closing for name in ("babya", "insect", "spider", "ant", "babyb", "gecko"))
    assert "sample of generation" in stdout or "centre at generation" in stdout  # the title names best.json's solution


def _stats(generation, wall, steps, checked):
    from decloco.evolution.records import GenerationStats, PerturbedMeasure, Solution

    solution = Solution(generation, 0.0, np.zeros(3), {})
    measure = PerturbedMeasure(np.zeros(1), {}, 16, 1e-4) if checked else None
    return GenerationStats(generation, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, solution, None, wall, 0, steps,
                           center_measure=measure)


def test_the_time_left_counts_the_centre_checks_and_the_selection_from_the_first_generation():
    """The estimate after generation 1 includes what runs on the judge's physics (four centre
    checks and the selection of four candidates, RK4 at ~3x the cost of implicitfast) and, once a
    check has run, the judge's measured pace instead of the prior."""
    from decloco.cli.train import STEP_COST, TimeLeft
    from decloco.evolution import load_config

    config = load_config(preset="demo")
    left = TimeLeft(config)
    steps = 32 * 4 * 2 * 6000  # a generation: popsize x bodies x repeats x steps
    check = 4 * 16 * 6000  # the centre on the four bodies, 16 episodes each
    assert left.check_steps == check and config.run.center_every == 5 and config.run.candidates == 4
    left.add(_stats(1, 20.0, steps, False), 21.0)
    per_step = 20.0 / steps
    prior = per_step * STEP_COST["rk4"] / STEP_COST["implicitfast"]
    assert left.seconds(1) == pytest.approx(19 * 20.0 + (4 + 4) * check * prior)
    for generation in (2, 3, 4):
        left.add(_stats(generation, 20.0, steps, False), 20.5)
    # generations 2-4 took 0.5 s beyond themselves (writes); the check 30 s beyond its generation
    left.add(_stats(5, 20.0, steps, True), 20.0 + 30.0)
    assert left.seconds(5) == pytest.approx(15 * 20.5 + (3 + 4) * 29.5)
    assert left.seconds(20) == pytest.approx(4 * 29.5)  # after the last generation: the selection
