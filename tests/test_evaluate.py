"""``decloco evaluate``: per-body numbers equal the engine's, repeats, noise, --random and --json."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from decloco.bodies import build_model, resolve_body, role
from decloco.controllers import make_controller, random_params, write_params
from decloco.fitness import FitnessConfig, evaluate
from decloco.reporting import statistics
from decloco.reporting.statistics import RATIO_MIN_TRAINING_M
from decloco.reporting.evaluation import (
    REPORTED_TERMS as TERMS, evaluate_solutions, select_bodies, yawed_state,
)
from decloco.simulation import Engine, SimulationConfig

ROOT = Path(__file__).parent.parent
SHORT = SimulationConfig(seconds=0.2)
BODIES = ("babya", "gecko")


@pytest.fixture(scope="module")
def solution():
    controller = make_controller("decloco")
    return controller, np.random.default_rng(7).uniform(-1, 1, controller.num_params)


@pytest.fixture
def params_file(tmp_path, solution):
    controller, params = solution
    path = tmp_path / "best.json"
    write_params(path, controller, params, config={
        "run": {"controller": "decloco", "bodies": ["babya"]},
        "simulation": {"seconds": 0.2, "control_period": 17, "torque_limited": True},
        "fitness": {},
    })
    return path


def _bodies():
    return [resolve_body(name) for name in BODIES]


def test_repeats_of_a_fixed_solution_are_identical(solution):
    controller, params = solution
    report = evaluate_solutions(controller, params, _bodies(), simulation=SHORT, repeats=3, threads=2)
    for body in report.bodies.values():
        for term in TERMS:
            assert body.terms[term].shape == (1, 3)
            assert np.array_equal(body.terms[term], np.repeat(body.terms[term][:, :1], 3, axis=1))
            assert body.spread(term)[0] == 0.0


def test_evaluation_equals_the_engine_s_own_numbers(solution):
    controller, params = solution
    report = evaluate_solutions(controller, params, _bodies(), simulation=SHORT, repeats=2, threads=1)
    robots = [build_model(body) for body in _bodies()]
    with Engine(robots, config=SHORT, threads=1) as engine:
        expected = evaluate(engine, controller, params[None], FitnessConfig())
        episodes = engine.run(controller, params[None])
    assert report.fitness[0] == expected.fitness[0]
    for name, terms in expected.bodies.items():
        for term in TERMS:
            assert report.bodies[name].mean(term)[0] == terms[term][0]
    assert report.bodies["babya"].mean("speed")[0] == episodes[0].displacement_x[0] / 0.2


def test_training_fitness_is_the_minimum_over_the_bodies(solution):
    controller, params = solution
    report = evaluate_solutions(controller, params, _bodies(), simulation=SHORT, threads=1)
    assert report.fitness[0] == min(body.mean("fitness")[0] for body in report.bodies.values())


@pytest.mark.parametrize("threshold", ["real", "below the fixture's training mean"])
def test_groups_and_effect_sizes_are_reported_between_training_and_test(solution, monkeypatch, threshold):
    # The fixture's training mean (about -0.05 m) is below the real threshold: the n/a branch. A
    # threshold far below it runs the ratio branch on the same episodes.
    if threshold != "real":
        monkeypatch.setattr(statistics, "RATIO_MIN_TRAINING_M", -10.0)
    controller, params = solution
    bodies = [resolve_body(name) for name in ("babya", "insect", "gecko", "park")]
    report = evaluate_solutions(controller, params, bodies, simulation=SHORT, training=("babya", "insect"), threads=2)
    assert [b.group for b in report.bodies.values()] == ["train", "train", "test", "other"]
    comparison = report.effect_sizes["fitness"]
    assert (comparison.n_train, comparison.n_test) == (2, 1)
    train = [report.bodies[n].mean("displacement_x")[0] for n in ("babya", "insect")]
    if threshold != "real":
        assert report.generalisation == pytest.approx(report.bodies["gecko"].mean("displacement_x")[0] / np.mean(train))
    else:  # a training mean this small gives no ratio (docs/results.md shows n/a)
        assert np.mean(train) < RATIO_MIN_TRAINING_M
        assert math.isnan(report.generalisation)


def test_noise_makes_repeats_differ_and_is_reproducible_by_seed(solution):
    controller, params = solution
    run = lambda seed: evaluate_solutions(controller, params, _bodies()[:1], simulation=SHORT, repeats=2,
                                          noise=0.1, seed=seed, threads=2)
    first, again, other = run(1), run(1), run(2)
    displacement = first.bodies["babya"].terms["displacement_x"]
    assert displacement[0, 0] != displacement[0, 1]
    assert first.bodies["babya"].spread("fitness")[0] > 0
    assert np.array_equal(displacement, again.bodies["babya"].terms["displacement_x"])
    assert not np.array_equal(displacement, other.bodies["babya"].terms["displacement_x"])


def test_noise_of_a_body_does_not_depend_on_the_other_bodies(solution):
    controller, params = solution
    alone = evaluate_solutions(controller, params, _bodies()[1:], simulation=SHORT, noise=0.1, seed=3, threads=1)
    both = evaluate_solutions(controller, params, _bodies(), simulation=SHORT, noise=0.1, seed=3, threads=1)
    assert np.array_equal(alone.bodies["gecko"].terms["fitness"], both.bodies["gecko"].terms["fitness"])


def test_a_yawed_start_turns_the_core_about_z_and_keeps_it_on_the_ground():
    robot = build_model(resolve_body("spider"))
    rest = robot.initial_state()
    states = yawed_state(rest, np.array([0.0, math.pi / 2]))
    assert np.array_equal(states[0], rest)
    assert np.array_equal(states[1, :4], rest[:4])  # time and the core's position
    assert states[1, 4:8] == pytest.approx([math.cos(math.pi / 4), 0, 0, math.sin(math.pi / 4)])
    assert np.array_equal(states[1, 8:], rest[8:])  # hinge angles and velocities


def test_random_solutions_are_drawn_row_by_row():
    controller = make_controller("decloco")
    five = random_params(controller, 5, seed=11)
    assert five.shape == (5, 84) and np.all(np.abs(five) < 1)
    assert np.array_equal(random_params(controller, 2, seed=11), five[:2])
    rng = np.random.default_rng(11)
    assert np.array_equal(five[0], rng.uniform(-1, 1, 84))


def test_select_bodies_understands_sets_and_names():
    names = lambda text: [b.name for b in select_bodies(text, ("babya", "spider"))]
    assert names("train") == ["babya", "spider"]
    assert names("test,babya") == ["babyb", "gecko", "babya"]
    assert len(names("all")) == 22 and names("all")[:4] == ["babya", "spider", "babyb", "gecko"]
    assert role("spider", ("babya", "spider")) == "train" and role("ant", ("babya",)) == "other"


def _random_json(run_cli, count):
    code, out, err = run_cli("evaluate", "--random", str(count), "--seed", "5", "--seconds", "0.2",
                             "--bodies", ",".join(BODIES), "--threads", "2", "--json")
    assert code == 0, err
    return json.loads(out)  # exactly one document: json.loads refuses trailing text


def test_random_json_has_the_documented_schema(run_cli):
    document = _random_json(run_cli, 3)
    assert document["solutions"] == 3
    assert len(document["fitness"]) == 3
    assert list(document["bodies"]) == list(BODIES)
    for terms in document["bodies"].values():
        for term in TERMS:
            assert len(terms[term]) == 3 and all(isinstance(v, float) for v in terms[term])
    fitness = np.min([document["bodies"][n]["fitness"] for n in BODIES], axis=0)
    assert document["fitness"] == fitness.tolist()


def test_random_first_k_of_n_equal_random_k(run_cli):
    three, two = _random_json(run_cli, 3), _random_json(run_cli, 2)
    assert two["fitness"] == three["fitness"][:2]
    for name in BODIES:
        assert two["bodies"][name]["displacement_x"] == three["bodies"][name]["displacement_x"][:2]


def test_random_defaults_to_the_training_bodies(run_cli):
    code, out, _ = run_cli("evaluate", "--random", "1", "--seconds", "0.05", "--threads", "2", "--json",
                           "--controller", "scn0")
    assert code == 0
    document = json.loads(out)
    assert list(document["bodies"]) == ["babya", "insect", "spider", "ant"]
    assert document["controller"] == "scn0"


def test_evaluate_json_of_a_params_file_with_repeats(run_cli, params_file):
    code, out, _ = run_cli("evaluate", str(params_file), "--deterministic", "--repeats", "2", "--json", "--threads", "2")
    assert code == 0
    document = json.loads(out)
    assert document["solutions"] == 1 and document["repeats"] == 2 and document["seconds"] == 0.2
    assert document["groups"] == {"train": ["babya"], "test": ["babyb", "gecko"], "other": []}
    assert document["bodies"]["gecko"]["spread"]["fitness"] == [0.0]
    assert set(document["effect_size"]["fitness"]) == {"n_train", "n_test", "cohens_d", "cliffs_delta"}


def test_evaluate_prints_a_table_grouped_by_set_with_effect_sizes(run_cli, params_file):
    code, out, _ = run_cli("evaluate", str(params_file), "--deterministic", "--repeats", "2",
                           "--bodies", "train,test,park", "--threads", "2")
    assert code == 0
    for text in ("training", "test", "other", "babya", "park", "displacement (m)", "speed (m/s)",
                 "Cohen's d", "Cliff's δ", "n = 2 vs 1", "generalisation ratio", "(deterministic)"):
        assert text in out


def test_with_noise_the_fitness_is_the_minimum_of_the_per_body_means(solution):
    controller, params = solution
    report = evaluate_solutions(controller, params, _bodies(), simulation=SHORT, repeats=2, noise=0.1, threads=2)
    assert report.fitness[0] == min(body.mean("fitness")[0] for body in report.bodies.values())


def test_the_transfer_summary_counts_bodies_whose_median_walks(solution):
    controller, params = solution
    bodies = [resolve_body(name) for name in ("babya", "gecko", "salamander", "snake")]
    report = evaluate_solutions(controller, params, bodies, simulation=SHORT, repeats=3, perturb=1e-4, threads=2)
    summary = report.transfer()
    assert set(summary) == {"train", "test", "other"} and summary["other"]["bodies"] == 2
    medians = np.array([report.bodies[name].median("displacement_x")[0] for name in ("salamander", "snake")])
    assert summary["other"]["median_displacement_x"] == [float(np.median(medians))]
    assert summary["other"]["share_at_least_0.15_m"] == [float(np.mean(medians >= 0.15))]
    assert report.to_json()["transfer"] == summary


def test_the_evaluation_title_names_the_solution_best_json_holds(run_cli, tmp_path):
    """best.json of a run is the selected candidate: the title says which (a sample of an earlier
    generation, or the centre), not only the generation the run ended at."""
    from decloco.reporting.runs import load_solution

    solution = load_solution(ROOT / "models" / "decloco.json")
    assert solution.origin.startswith(solution.metadata["selected"])
    code, out, err = run_cli("evaluate", str(ROOT / "models" / "decloco.json"), "--bodies", "spider",
                             "--repeats", "1", "--seconds", "0.1", "--threads", "1")
    assert code == 0, err
    assert f"(decloco, {solution.origin})" in " ".join(out.split())


def test_the_net_turn_is_the_core_s_heading_at_the_end_less_at_the_start_and_the_transfer_takes_its_median(solution):
    """Per episode, net_turn is the yaw of the core's x axis at the end less at the start, wrapped
    into (-pi, pi], computed here by hand from the recorded quaternions of the same episodes
    (random initial yaws: ``--noise``); the transfer summary's turn is the median over the bodies
    of each body's median |net turn|, in degrees."""
    from decloco.reporting.evaluation import _noise_inputs

    controller, params = solution
    config = SimulationConfig(seconds=1.0)
    bodies = [resolve_body(name) for name in ("snake", "penguin", "salamander")]
    report = evaluate_solutions(controller, params, bodies, simulation=config, repeats=3, noise=0.05, seed=4,
                                threads=1)
    robots = [build_model(body) for body in bodies]
    inputs = [_noise_inputs(robot, config, 3, 1, 0.05, 4) for robot in robots]
    with Engine(robots, config=config, threads=1) as engine:
        episodes = engine.run(controller, np.tile(params, (3, 1)), record_states=True,
                              initial_states=[i[0] for i in inputs], target_noise=[i[1] for i in inputs])

    def yaw(state):  # the heading of the core's x axis, from its quaternion (w x y z) at qpos[3:7]
        w, x, y, z = state[..., 4], state[..., 5], state[..., 6], state[..., 7]
        return np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))

    medians = []
    for body, run in zip(bodies, episodes):
        turn = yaw(run.states[:, -1]) - yaw(run.states[:, 0])
        turn = np.where(turn > np.pi, turn - 2 * np.pi, np.where(turn <= -np.pi, turn + 2 * np.pi, turn))
        assert np.ptp(yaw(run.states[:, 0])) > 0.5  # the starts differ: the start's heading is subtracted
        np.testing.assert_allclose(report.bodies[body.name].terms["net_turn"][0], turn, rtol=0, atol=1e-9)
        medians.append(np.median(np.abs(turn)))
    summary = report.transfer()["other"]
    assert summary["bodies"] == 3 and summary["median_abs_net_turn_deg"][0] == pytest.approx(
        np.degrees(np.median(medians)), abs=1e-7)
    assert summary["median_abs_net_turn_deg"][0] > 1.0  # these gaits turn: a zero column would fail here
