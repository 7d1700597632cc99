"""Controllers: neighbour lists, outputs against hand computations, params files."""

from __future__ import annotations

import json

import numpy as np
import pytest

from decloco.bodies import body_from_tree, build_model, hinge_layout, standard_body
from decloco.bodies.geometry import HINGE_RANGE
from decloco.controllers import Observation, make_controller, read_params, write_params
from decloco.errors import UserError


def test_spider_neighbours_go_down_before_up():
    # 0/1 front hip/knee, 2/3 right, 4/5 back, 6/7 left. A hip's own knee (a descendant) and the
    # other hips are all 2 modules away; its knee comes first.
    assert standard_body("spider").hinge_neighbours(4).tolist() == [
        [1, 2, 4, 6], [0, 2, 4, 6], [3, 0, 4, 6], [2, 0, 4, 6],
        [5, 0, 2, 6], [4, 0, 2, 6], [7, 0, 2, 4], [6, 0, 2, 4],
    ]


def test_gecko_neighbours():
    # 0 right leg, 1 back spine, 2 spine, 3/4 rear legs, 5 left leg.
    assert standard_body("gecko").hinge_neighbours(4).tolist() == [
        [1, 5, 2, 3], [2, 0, 5, 3], [3, 4, 1, 0], [2, 4, 1, 0], [2, 3, 1, 0], [0, 1, 2, 3],
    ]


def test_insect_neighbours():
    # hinge 1 hangs directly on hinge 0 (distance 1); 4's descendants 5 and 6 come before 1 and 2.
    neighbours = standard_body("insect").hinge_neighbours(4).tolist()
    assert neighbours[0] == [1, 2, 3, 4]
    assert neighbours[4] == [5, 6, 1, 2]
    assert neighbours[8] == [7, 6, 4, 5]


def test_too_few_hinges_repeat_the_nearest_and_a_single_hinge_uses_itself():
    pair = body_from_tree("pair", {"type": "core", "children": {"front": {"type": "hinge"}, "back": {"type": "hinge"}}})
    assert pair.hinge_neighbours(4).tolist() == [[1, 1, 1, 1], [0, 0, 0, 0]]
    three = body_from_tree("three", {"type": "core", "children": {
        "front": {"type": "hinge"}, "left": {"type": "hinge"}, "back": {"type": "hinge"}}})
    assert three.hinge_neighbours(4).tolist()[0] == [1, 2, 1, 2]
    single = body_from_tree("one", {"type": "core", "children": {"front": {"type": "hinge"}}})
    assert single.hinge_neighbours(4).tolist() == [[0, 0, 0, 0]]


def test_parameter_counts_follow_spec():
    assert make_controller("decloco").num_params == 84
    assert make_controller("scn0").num_params == 56
    assert make_controller("mlp4").num_params == 593


def observation(episodes: int, hinges: int, seed: int = 0) -> Observation:
    """Random live readings of ``episodes`` x ``hinges`` (what the engine hands a controller)."""
    rng = np.random.default_rng(seed)
    return Observation(rng.uniform(-1, 1, (episodes, hinges, 7)), rng.uniform(-1, 1, (episodes, 7)),
                       rng.uniform(-1, 1, (episodes, 6)))


@pytest.fixture(scope="module")
def gecko_layout():
    return hinge_layout(build_model(standard_body("gecko")))


def test_scn_output_equals_a_hand_computation(gecko_layout):
    controller = make_controller("decloco")
    rng = np.random.default_rng(1)
    params = rng.uniform(-0.1, 0.1, (2, controller.num_params))
    seen = observation(2, 6, seed=3)
    t = 5
    prepared, state = controller.prepare(params, gecko_layout, num_controls=10)
    got, after = controller.targets(prepared, state, seen, t)
    assert state == {} and after == {}  # the SCN carries nothing between steps
    neighbours = standard_body("gecko").hinge_neighbours(4)
    for e in range(2):
        p = params[e]
        w, b, amp, omega, phase = p[:35], p[35], p[36:52], p[52:68], p[68:84]
        fourier = sum(amp[i] * np.sin(omega[i] * t + phase[i]) for i in range(16))
        for j in range(6):
            x = np.concatenate([seen.hinges[e, j]] + [seen.hinges[e, k] for k in neighbours[j]])
            expected = sum(w[k] * x[k] for k in range(35)) + b + fourier
            assert got[e, j] == pytest.approx(np.clip(expected, -HINGE_RANGE, HINGE_RANGE), abs=1e-12)


def test_scn_targets_are_clipped_to_the_hinge_range(gecko_layout):
    controller = make_controller("scn0")
    params = np.zeros((1, controller.num_params))
    params[0, 7] = 5.0  # the bias alone asks for 5 rad
    prepared, state = controller.prepare(params, gecko_layout, num_controls=1)
    got, _ = controller.targets(prepared, state, observation(1, 6), 0)
    np.testing.assert_array_equal(got, np.full((1, 6), HINGE_RANGE))


def test_mlp_output_equals_a_hand_computation(gecko_layout):
    controller = make_controller("mlp4")
    rng = np.random.default_rng(2)
    params = rng.uniform(-0.5, 0.5, (1, controller.num_params))
    seen = observation(1, 6, seed=4)
    prepared, state = controller.prepare(params, gecko_layout, 1)
    got, _ = controller.targets(prepared, state, seen, 0)
    neighbours = standard_body("gecko").hinge_neighbours(4)
    p = params[0]
    W1, b1, w2, b2 = p[:560].reshape(16, 35), p[560:576], p[576:592], p[592]
    for j in range(6):
        x = np.concatenate([seen.hinges[0, j]] + [seen.hinges[0, k] for k in neighbours[j]])
        hidden = [np.tanh(sum(W1[h, k] * x[k] for k in range(35)) + b1[h]) for h in range(16)]
        expected = np.tanh(sum(w2[h] * hidden[h] for h in range(16)) + b2) * HINGE_RANGE
        assert got[0, j] == pytest.approx(expected, abs=1e-12)


def test_unknown_controller_and_bad_settings_are_refused():
    with pytest.raises(UserError, match="unknown controller 'cppn'"):
        make_controller("cppn")
    with pytest.raises(UserError, match="scn0 uses no neighbours"):
        make_controller("scn0", neighbours=4)
    controller = make_controller("decloco")
    with pytest.raises(UserError, match="takes 84 parameters, got 83"):
        controller.split(np.zeros((1, 83)))


def test_params_file_round_trips(tmp_path):
    controller = make_controller("decloco", neighbours=2)
    params = np.linspace(-1, 1, controller.num_params)
    path = tmp_path / "best.json"
    write_params(path, controller, params, generation=7, seed=3)
    loaded, loaded_params, metadata = read_params(path)
    assert loaded == controller
    np.testing.assert_array_equal(loaded_params, params)
    assert metadata == {"generation": 7, "seed": 3}


@pytest.mark.parametrize(
    "document, message",
    [
        ({"controller": "decloco", "params": [0.0] * 83}, "takes 84 parameters, the file has 83"),
        ({"controller": "cppn", "params": []}, "unknown controller 'cppn'"),
        ({"params": [1.0]}, "not a params file"),
        ({"controller": "mlp4", "params": ["a"] * 593}, "must be a list of numbers"),
    ],
)
def test_bad_params_files_are_refused_clearly(tmp_path, document, message):
    path = tmp_path / "params.json"
    path.write_text(json.dumps(document))
    with pytest.raises(UserError, match=message):
        read_params(path)
