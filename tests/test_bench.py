"""``decloco bench``: its JSON document and what it compares (no timing assertions: machines are noisy)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from decloco.bodies import build_model, standard_body
from decloco.errors import UserError
from decloco.simulation import Engine, SimulationConfig
from decloco.benchmark import PairedTiming, scaling_threads, time_pairs, workload
from decloco.controllers import SineGait, random_params


@pytest.fixture(scope="module")
def spider():
    return build_model(standard_body("spider"))


def test_bench_json_has_the_spec_keys_with_positive_numbers_and_a_consistent_ratio(run_cli):
    code, out, _ = run_cli("bench", "--json", "--seconds", "0.2", "--episodes", "4")
    assert code == 0
    document = json.loads(out)
    for key in ("engine_steps_per_s", "rollout_steps_per_s", "ratio", "threads"):
        assert isinstance(document[key], (int, float)) and document[key] > 0
    assert math.isclose(document["ratio"], document["engine_steps_per_s"] / document["rollout_steps_per_s"])
    assert document["episodes"] == 4 and document["body"] == "spider" and document["pairs"] >= 3


def test_bench_json_leaves_out_scaling_unless_asked(run_cli):
    _, out, _ = run_cli("bench", "--json", "--seconds", "0.05", "--episodes", "2", "--pairs", "3")
    assert "scaling" not in json.loads(out)


def test_bench_tables_include_scaling_over_threads_and_episodes(run_cli):
    code, out, _ = run_cli("bench", "--seconds", "0.02", "--episodes", "2", "--pairs", "3", "--threads", "1")
    assert code == 0
    assert "scaling with threads" in out and "scaling with episodes" in out


def test_bench_refuses_fewer_than_three_pairs(run_cli):
    code, _, err = run_cli("bench", "--json", "--seconds", "0.02", "--pairs", "2")
    assert code == 1 and "at least 3 pairs" in err


def test_the_open_loop_replay_simulates_the_same_episodes_as_the_engine(spider):
    controller, params = workload("decloco", 3)
    timing = time_pairs(spider, controller, params, threads=1, pairs=3, config=SimulationConfig(seconds=0.1))
    assert timing.max_end_difference_m < 1e-9
    assert timing.mean_contacts > 0


def test_median_pair_is_the_reported_pair():
    timing = PairedTiming("spider", 1, 1, 100, engine_seconds=[1.0, 2.0, 1.0], rollout_seconds=[1.0, 1.0, 3.0],
                          engine_cpu_seconds=[1.0] * 3, rollout_cpu_seconds=[1.0] * 3,
                          mean_contacts=0.0, max_end_difference_m=0.0)
    assert timing.ratios == [1.0, 0.5, 3.0]
    assert timing.ratio == 1.0 and timing.engine_steps_per_s == 100.0


def test_decloco_workload_is_evaluate_random_with_the_same_seed():
    controller, params = workload("decloco", 5, seed=3)
    assert np.array_equal(params, random_params(controller, 5, 3))


def test_sine_gait_is_revolve2s_brain_sampled_at_control_steps(spider):
    gait = SineGait(amplitude=0.8, frequency_hz=1.0)
    config = SimulationConfig(seconds=0.1)
    with Engine([spider], config=config, threads=1) as engine:
        targets = engine.run(gait, np.zeros((2, 0)))[0].targets
    hinges = spider.num_hinges
    k = np.arange(1, config.num_controls)[:, None]
    expected = 0.8 * np.sin(2 * np.pi * k / 60 + 2 * np.pi * np.arange(hinges) / hinges)
    assert np.all(targets[:, 0] == 0.0)
    np.testing.assert_allclose(targets[:, 1:], np.broadcast_to(expected, targets[:, 1:].shape))


def test_unknown_workload_is_refused():
    with pytest.raises(UserError, match="unknown workload"):
        workload("walk", 1)


def test_scaling_threads_go_in_powers_of_two_up_to_the_cores():
    assert scaling_threads(1) == [1]
    assert scaling_threads(2) == [1, 2]
    assert scaling_threads(6) == [1, 2, 4, 6]
    assert scaling_threads(8) == [1, 2, 4, 8]


def test_bench_preset_times_its_search_physics_against_rk4_on_the_same_episodes(run_cli):
    import json

    import numpy as np

    code, stdout, _ = run_cli("bench", "--preset", "adapt", "--episodes", "3", "--seconds", "0.2", "--threads", "1",
                              "--pairs", "3", "--json")
    assert code == 0
    document = json.loads(stdout)
    search, rk4 = document["search"], document["rk4"]
    assert (document["preset"], document["controller"]) == ("adapt", "scn0")  # the preset's own kind
    assert search["physics"] == "implicitfast, 1 ms" and rk4["physics"] == "rk4, 1 ms"
    assert search["control_period_steps"] == rk4["control_period_steps"] == 17
    assert len(search["wall_s"]) == len(rk4["wall_s"]) == 3  # interleaved rounds, one of each per round
    ratios = [r / s for r, s in zip(rk4["wall_s"], search["wall_s"])]
    assert document["search_vs_rk4"] == float(np.median(ratios)) and rk4["vs_first"] == 1.0
    assert search["simulated_s_per_core_s"] == 3 * 0.2 / float(np.median(search["wall_s"]))


def test_bench_preset_refuses_an_unknown_preset_in_one_line(run_cli):
    code, _, stderr = run_cli("bench", "--preset", "nonsense")
    assert code != 0 and "nonsense" in stderr and "Traceback" not in stderr
