"""Micro-perturbed measures: common random numbers, deterministic across threads and batches,
training on them exactly resumable, and model selection by the perturbed fitness."""

from __future__ import annotations

import json

import numpy as np
import pytest

from decloco.bodies import standard_body
from decloco.controllers import make_controller, random_params
from decloco.reporting.evaluation import evaluate_solutions
from decloco.simulation import SimulationConfig
from decloco.simulation.perturbation import episode_perturbations, target_perturbations

SHORT = SimulationConfig(seconds=0.3)
BODIES = [standard_body("spider"), standard_body("gecko")]


def test_draws_depend_only_on_key_repeat_and_body():
    a = target_perturbations("spider", 8, 20, 1e-4, (3,), 4)
    assert a.shape == (4, 20, 8) and 0.5e-4 < a.std() < 2e-4
    np.testing.assert_array_equal(a[:2], target_perturbations("spider", 8, 20, 1e-4, (3,), 2))  # prefix of repeats
    assert not np.array_equal(a, target_perturbations("gecko", 8, 20, 1e-4, (3,), 4))
    assert not np.array_equal(a, target_perturbations("spider", 8, 20, 1e-4, (4,), 4))
    tiled = episode_perturbations("spider", 8, 20, 1e-4, (3,), 4, solutions=3)
    np.testing.assert_array_equal(tiled[5], a[1])  # solution 1, repeat 1: every solution meets the same draws


def test_perturbed_evaluation_is_the_same_whatever_threads_batch_or_other_bodies():
    controller = make_controller("decloco")
    params = random_params(controller, 3, 7)
    options = dict(simulation=SHORT, repeats=4, perturb=1e-4, seed=2)
    one = evaluate_solutions(controller, params, BODIES, threads=1, **options)
    two = evaluate_solutions(controller, params, BODIES, threads=2, **options)
    alone = evaluate_solutions(controller, params[2:], BODIES[1:], threads=2, **options)
    for name in ("spider", "gecko"):
        np.testing.assert_array_equal(one.bodies[name].terms["displacement_x"], two.bodies[name].terms["displacement_x"])
    np.testing.assert_array_equal(alone.bodies["gecko"].terms["fitness"], one.bodies["gecko"].terms["fitness"][2:])
    spread = one.bodies["spider"].terms["displacement_x"].std(axis=1)
    assert np.all(spread > 0)  # the repeats are different episodes


def test_deterministic_equals_the_single_unperturbed_episode(run_cli, tmp_path):
    from decloco.controllers import write_params

    controller = make_controller("decloco")
    path = tmp_path / "p.json"
    params = random_params(controller, 1, 3)
    write_params(path, controller, params[0])
    code, out, err = run_cli("evaluate", str(path), "--deterministic", "--bodies", "spider", "--seconds", "0.3",
                             "--json")
    assert code == 0, err
    document = json.loads(out)
    expected = evaluate_solutions(controller, params, BODIES[:1], simulation=SHORT)
    assert document["repeats"] == 1 and document["perturb"] is None
    assert document["bodies"]["spider"]["displacement_x"] == expected.bodies["spider"].mean("displacement_x").tolist()


def test_evaluate_reports_the_distribution_by_default(run_cli, tmp_path):
    code, out, err = run_cli("evaluate", "--random", "2", "--bodies", "spider", "--seconds", "0.3", "--json")
    assert code == 0, err
    document = json.loads(out)
    body = document["bodies"]["spider"]
    assert document["repeats"] == 16 and document["perturb"] == 1e-4
    episodes = np.array(body["episodes"]["displacement_x"])
    assert episodes.shape == (2, 16)
    np.testing.assert_allclose(body["median"]["displacement_x"], np.median(episodes, axis=1))
    np.testing.assert_allclose(body["p10"]["displacement_x"], np.quantile(episodes, 0.1, axis=1))
    np.testing.assert_allclose(body["displacement_x"], episodes.mean(axis=1))  # existing keys: means


@pytest.mark.parametrize("args, message", [
    (("--deterministic", "--perturb", "1e-3"), "takes neither --perturb nor --noise"),
    (("--noise", "0.1", "--perturb", "1e-3"), "choose one"),
])
def test_contradictory_measures_are_refused(run_cli, args, message):
    code, _, err = run_cli("evaluate", "--random", "1", *args)
    assert code == 1 and message in err and err.count("\n") == 1


@pytest.mark.parametrize("algorithm", ["snes", "cmaes"])
def test_other_algorithms_resume_exactly(run_cli, tmp_path, algorithm):
    config = tmp_path / "c.toml"
    config.write_text(f'[optimizer]\nalgorithm = "{algorithm}"\n[run]\ngenerations = 3\n')
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert run_cli("train", "--preset", "smoke", "--config", str(config), "--out", str(whole))[0] == 0
    assert run_cli("train", "--preset", "smoke", "--config", str(config), "--generations", "2",
                   "--out", str(halves))[0] == 0
    assert run_cli("train", "--resume", str(halves), "--generations", "3")[0] == 0

    def rows(run):
        lines = (run / "generations.csv").read_text().splitlines()
        wall = lines[0].split(",").index("wall_seconds")
        return [[cell for i, cell in enumerate(line.split(",")) if i != wall] for line in lines]

    assert rows(whole) == rows(halves)
    assert json.loads((whole / "best.json").read_text()) == json.loads((halves / "best.json").read_text())


def test_selection_picks_the_candidate_with_the_best_perturbed_fitness(run_cli, tmp_path):
    from decloco.reporting.runs import load_run

    out = tmp_path / "run"
    code, stdout, err = run_cli("train", "--preset", "smoke", "--generations", "3", "--out", str(out))
    assert code == 0, err
    assert "selection on 4 perturbed episodes per body" in stdout
    best = json.loads((out / "best.json").read_text())
    candidates = best["candidates"]
    assert best["kind"] == "selected" and len(candidates) == 3 and candidates[0]["candidate"] == "centre"
    scores = [candidate["fitness"] for candidate in candidates]
    assert best["fitness"] == max(scores) and best["selected"] == candidates[int(np.argmax(scores))]["candidate"]
    sample = json.loads((out / "best_sample.json").read_text())
    assert sample["fitness"] == max(float(row.split(",")[1]) for row in
                                    (out / "generations.csv").read_text().splitlines()[1:])
    # The centre is measured every generation here (smoke: center_every 1), and kept.
    generations = load_run(out).generations
    assert np.all(np.isfinite(generations["center_fitness"]))
    assert json.loads((out / "center.json").read_text())["generation"] == 3
    # Re-measuring the chosen candidate with the same draws gives the recorded number.
    from decloco.evolution import Training, config_from_params_metadata

    config = config_from_params_metadata(best)
    with Training.start(config, threads=1, actors=0) as training:
        measure = training.measure(np.asarray(best["params"])[None])
    assert float(measure.fitness[0]) == best["fitness"]


def test_compare_reports_the_perturbed_median_and_deterministic_the_single_episode(run_cli, tmp_path):
    out = tmp_path / "run"
    assert run_cli("train", "--preset", "smoke", "--generations", "1", "--out", str(out))[0] == 0
    code, stdout, err = run_cli("compare", str(out), "--bodies", "spider", "--repeats", "4", "--json")
    assert code == 0, err
    (summary,) = json.loads(stdout)["runs"]
    assert summary["repeats"] == 4 and summary["perturb"] == 1e-4
    assert summary["displacement_x_p10"]["spider"] <= summary["displacement_x"]["spider"] \
        <= summary["displacement_x_p90"]["spider"]
    code, stdout, _ = run_cli("compare", str(out), "--bodies", "spider", "--deterministic", "--json")
    single = json.loads(stdout)["runs"][0]["displacement_x"]["spider"]
    code, stdout, _ = run_cli("evaluate", str(out), "--bodies", "spider", "--deterministic", "--json")
    assert single == json.loads(stdout)["bodies"]["spider"]["displacement_x"][0]


def test_perturbed_figures_draw_medians_with_p10_p90_bars():
    from decloco.reporting import figures

    controller = make_controller("decloco")
    report = evaluate_solutions(controller, random_params(controller, 1, 5), BODIES, simulation=SHORT, repeats=5,
                                perturb=1e-4)
    figure = figures.displacement_figure(report, "t")
    bars = figure.axes[0].patches
    heights = [bar.get_height() for bar in bars[:2]]
    assert heights == [float(report.bodies[name].median("displacement_x")[0]) for name in ("spider", "gecko")]
    assert "p10 to p90 over 5 perturbed episodes" in figure.axes[0].get_ylabel()
