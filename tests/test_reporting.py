"""Run directories and params files as reporting reads them, effect sizes, and bad inputs."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

from decloco.bodies import TRAIN_BODIES
from decloco.controllers import make_controller, write_params
from decloco.errors import UserError
from decloco.fitness import FitnessConfig
from decloco.reporting.runs import convergence_generation, load_run, load_solution, read_generations
from decloco.reporting.statistics import cliffs_delta, cohens_d, compare_groups, generalisation_ratio
from decloco.simulation import SimulationConfig

BODIES = ("babya", "gecko")


def make_run(folder, *, controller="decloco", generations=5, seconds=0.2, seed=0, config=None):
    """A run directory as training writes it: best.json with its config, and generations.csv."""
    folder.mkdir(parents=True, exist_ok=True)
    chosen = make_controller(controller)
    params = np.random.default_rng(seed).uniform(-1, 1, chosen.num_params)
    if config is None:
        config = {
            "run": {"controller": controller, "bodies": list(BODIES[:1]), "seed": seed, "popsize": 4},
            "simulation": {"seconds": seconds, "control_period": 17, "torque_limited": True},
            "fitness": {"distance_weight": 3.0, "aggregate": "min"},
        }
    write_params(folder / "best.json", chosen, params, config=config, generation=generations - 1,
                 fitness=-1.0, seed=seed)
    columns = ["generation", "best", "median", "mean", "worst", "best_ever", "stdev_norm"]
    columns += [f"{b}_{t}" for b in BODIES[:1] for t in ("fitness", "distance", "movement", "asymmetry", "displacement_x")]
    columns += ["wall_seconds", "floor_episodes"]
    best = -3.0 + np.arange(generations) * 0.5
    with open(folder / "generations.csv", "w", newline="") as stream:
        writer = csv.writer(stream)
        writer.writerow(columns)
        for g in range(generations):
            worst = -1000.0 if g == 1 else best[g] - 4
            writer.writerow([g, best[g], best[g] - 1, best[g] - 1.2, worst, best[: g + 1].max(), 1.0]
                            + [0.1] * 5 + [2.0, int(g == 1)])
    return folder


def test_cohens_d_equals_the_hand_computed_value():
    # means 2.5 and 4; variances (ddof 1) 5/3 and 2; pooled sd sqrt((3·5/3 + 1·2) / 4) = sqrt(1.75)
    assert cohens_d([1, 2, 3, 4], [3, 5]) == pytest.approx(1.5 / math.sqrt(1.75), rel=1e-12)


def test_cohens_d_is_signed_test_minus_training():
    assert cohens_d([3, 5], [1, 2, 3, 4]) == pytest.approx(-1.5 / math.sqrt(1.75), rel=1e-12)


def test_cliffs_delta_equals_the_hand_computed_value():
    # test 3 vs training 1, 2, 3, 4: +1 +1 0 -1; test 5: four +1; (1 + 4) / 8 pairs
    assert cliffs_delta([1, 2, 3, 4], [3, 5]) == pytest.approx(5 / 8, rel=1e-12)


def test_effect_sizes_without_enough_samples_are_nan():
    assert math.isnan(cohens_d([1.0], [2.0]))
    assert math.isnan(cliffs_delta([], [1.0]))
    assert math.isnan(cohens_d([1.0, 1.0], [2.0, 2.0]))  # no spread, different means


def test_effect_size_of_identical_constant_groups_is_zero():
    assert cohens_d([1.0, 1.0], [1.0, 1.0]) == 0.0
    assert cliffs_delta([1.0, 1.0], [1.0]) == 0.0


def test_compare_groups_reports_the_group_sizes():
    comparison = compare_groups([1, 2, 3, 4], [3, 5])
    assert (comparison.n_train, comparison.n_test) == (4, 2)
    assert comparison.cliffs_delta == pytest.approx(5 / 8)


def test_generalisation_ratio_is_test_mean_displacement_over_training_mean():
    assert generalisation_ratio([0.1, 0.3], [0.4]) == pytest.approx(2.0)
    assert math.isnan(generalisation_ratio([0.0], [0.4]))
    # a training mean near 0 (or below it) would give -25299 %: no ratio, the table says n/a
    assert math.isnan(generalisation_ratio([0.0003, -0.0001], [-0.04]))
    assert math.isnan(generalisation_ratio([-0.2], [0.1]))
    assert generalisation_ratio([0.05], [0.05]) == pytest.approx(1.0)


def test_convergence_is_the_first_generation_within_one_percent_of_the_final_best_ever():
    generations = {"generation": np.array([10, 11, 12, 13, 14]),
                   "best_ever": np.array([-5.0, -2.0, -1.005, -1.0, -1.0])}
    assert convergence_generation(generations) == 12


def test_a_run_directory_gives_back_the_settings_it_was_trained_with(tmp_path):
    run = load_run(make_run(tmp_path / "run", seconds=0.3))
    assert run.best.simulation == SimulationConfig(seconds=0.3, control_period=17, torque_limited=True)
    assert run.best.fitness == FitnessConfig()
    assert run.best.training_bodies == ("babya",)
    assert run.best.generation == 4
    assert list(run.generations["generation"]) == [0, 1, 2, 3, 4]
    assert run.generations["worst"][1] == -1000.0
    assert run.controller_name == "decloco"


def test_a_bare_params_file_uses_the_default_settings(tmp_path):
    controller = make_controller("scn0")
    write_params(tmp_path / "p.json", controller, np.zeros(controller.num_params))
    solution = load_solution(tmp_path / "p.json")
    assert solution.simulation == SimulationConfig()
    assert solution.fitness == FitnessConfig()
    assert solution.training_bodies == TRAIN_BODIES
    assert solution.controller.name == "scn0"


def _error(call) -> str:
    with pytest.raises(UserError) as caught:
        call()
    message = str(caught.value)
    assert "\n" not in message
    return message


def test_a_missing_run_directory_is_refused(tmp_path):
    assert "no such run directory" in _error(lambda: load_solution(tmp_path / "nope"))
    assert "not a run directory" in _error(lambda: load_run(tmp_path / "nope"))


def test_a_run_directory_without_best_json_is_refused(tmp_path):
    (tmp_path / "run").mkdir()
    assert "no best.json" in _error(lambda: load_run(tmp_path / "run"))


def test_a_run_directory_without_generations_is_refused(tmp_path):
    run = make_run(tmp_path / "run")
    (run / "generations.csv").unlink()
    assert "no generations.csv" in _error(lambda: load_run(run))


@pytest.mark.parametrize("text, expected", [
    ("", "empty"),
    ("generation,best\n0,1\n", "missing column median"),
    ("generation,best,median,mean,worst,best_ever\n", "no generations"),
    ("generation,best,median,mean,worst,best_ever\n0,1,x,1,1,1\n", "line 2, column median"),
    ("generation,best,median,mean,worst,best_ever\n0,1,1\n", "line 2 has 3 fields"),
    ("generation,best,median,mean,worst,best_ever\n0.5,1,1,1,1,1\n", "whole numbers"),
])
def test_a_corrupt_generations_log_is_refused_with_the_place(tmp_path, text, expected):
    (tmp_path / "generations.csv").write_text(text)
    assert expected in _error(lambda: read_generations(tmp_path / "generations.csv"))


def test_a_corrupt_best_json_is_refused(tmp_path):
    run = make_run(tmp_path / "run")
    (run / "best.json").write_text("{not json")
    assert "invalid JSON" in _error(lambda: load_run(run))


def test_a_params_file_with_the_wrong_parameter_count_is_refused(tmp_path):
    run = make_run(tmp_path / "run")
    document = json.loads((run / "best.json").read_text())
    document["params"] = document["params"][:-3]
    (run / "best.json").write_text(json.dumps(document))
    assert "takes 84 parameters, the file has 81" in _error(lambda: load_solution(run))


def test_a_params_file_whose_controller_differs_from_its_run_is_refused(tmp_path):
    run = make_run(tmp_path / "run")
    document = json.loads((run / "best.json").read_text())
    document["config"]["run"]["controller"] = "mlp4"
    (run / "best.json").write_text(json.dumps(document))
    assert "holds decloco parameters but its run was configured for 'mlp4'" in _error(lambda: load_solution(run))


@pytest.mark.parametrize("simulation, expected", [
    ({"seconds": -1}, "[simulation] seconds must be positive"),
    ({"control_period": 1.5}, "[simulation] control_period must be a whole number"),
    ({"torque_limited": "yes"}, "[simulation] torque_limited must be true or false"),
    ({"gravity": 9.81}, "unknown setting [simulation] gravity"),
])
def test_bad_simulation_settings_in_best_json_are_refused(tmp_path, simulation, expected):
    config = {"run": {"controller": "decloco"}, "simulation": simulation}
    run = make_run(tmp_path / "run", config=config)
    message = _error(lambda: load_solution(run))
    # Read through the same checks as a training config, naming the file they are in.
    assert expected in message and "best.json: config" in message


def test_bad_fitness_settings_in_best_json_are_refused(tmp_path):
    run = make_run(tmp_path / "run", config={"fitness": {"aggregate": "max"}})
    assert "fitness.aggregate must be one of" in _error(lambda: load_solution(run))


@pytest.mark.parametrize("args, expected", [
    (("evaluate", "{missing}"), "no such run directory or params file"),
    (("evaluate", "{run}", "--bodies", "nobody"), "unknown body 'nobody'"),
    (("evaluate", "{run}", "--controller", "mlp4"), "holds decloco parameters, not mlp4"),
    (("evaluate",), "give either RUN_DIR|PARAMS_FILE or --random N"),
    (("evaluate", "{run}", "--random", "2"), "give either RUN_DIR|PARAMS_FILE or --random N"),
    (("evaluate", "{run}", "--repeats", "0"), "--repeats must be at least 1"),
    (("evaluate", "{run}", "--noise", "-1"), "--noise must be a finite"),
    (("plot", "{missing}"), "not a run directory"),
    (("compare", "{run}", "{missing}"), "not a run directory"),
    (("compare", "{run}", "--bodies", "nobody"), "unknown body 'nobody'"),
    (("render", "{run}", "--body", "nobody", "-o", "{tmp}/v.mp4"), "unknown body 'nobody'"),
    (("render", "{missing}", "--body", "babya", "-o", "{tmp}/v.mp4"), "no such run directory"),
    (("render", "{run}", "--body", "babya", "-o", "{tmp}/v.avi"), "must be a .mp4 or .gif file"),
    (("render", "{run}", "--body", "babya", "-o", "{tmp}/v.mp4", "--size", "big"), "WIDTHxHEIGHT"),
    (("render", "{run}", "--body", "babya", "-o", "{tmp}/v.mp4", "--size", "33x20"), "even width and height"),
])
def test_bad_input_gets_one_clear_line_and_no_traceback(run_cli, tmp_path, args, expected):
    run = make_run(tmp_path / "run")
    names = {"run": str(run), "missing": str(tmp_path / "missing"), "tmp": str(tmp_path)}
    code, out, err = run_cli(*(arg.format(**names) for arg in args))
    assert code == 1
    assert expected in err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert not (tmp_path / "v.mp4").exists()


def test_a_wrong_length_params_file_is_refused_by_every_command(run_cli, tmp_path):
    controller = make_controller("decloco")
    write_params(tmp_path / "p.json", controller, np.zeros(controller.num_params))
    document = json.loads((tmp_path / "p.json").read_text())
    document["controller"], document["neighbours"] = "scn0", 0  # 84 numbers where scn0 takes 56
    (tmp_path / "p.json").write_text(json.dumps(document))
    for args in (("evaluate", str(tmp_path / "p.json")),
                 ("render", str(tmp_path / "p.json"), "--body", "babya", "-o", str(tmp_path / "v.gif"))):
        code, _, err = run_cli(*args)
        assert code == 1 and "scn0" in err and "56 parameters, the file has 84" in err


def test_a_bodys_quantiles_are_each_their_own_in_any_order_and_read_only():
    """BodyReport remembers each (term, q) it was asked: asking the median first must not answer
    p10 or p90, nor another term, and a caller cannot change what the next one is given."""
    from decloco.reporting.evaluation import BodyReport

    terms = {"displacement_x": np.array([[0.0, 1.0, 2.0, 3.0, 10.0], [5.0, 4.0, 3.0, 2.0, 1.0]]),
             "fitness": np.array([[-1.0, -2.0, -3.0, -4.0, -5.0], [0.0, 0.0, 0.0, 0.0, 0.0]])}
    body = BodyReport("spider", "train", 8, terms)
    for term in ("displacement_x", "fitness", "displacement_x"):
        for q in (0.5, 0.1, 0.9, 0.5):
            np.testing.assert_array_equal(body.quantile(term, q), np.quantile(terms[term], q, axis=1))
    np.testing.assert_array_equal(body.median("displacement_x"), [2.0, 3.0])
    with pytest.raises(ValueError):
        body.median("displacement_x")[0] = 99.0
