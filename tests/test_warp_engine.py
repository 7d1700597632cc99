"""The MuJoCo Warp engine on Warp's CPU device: the C engine's episode, float32 physics.

Warp's first step compiles its kernels (about 35 s, cached on disk afterwards); every test
here runs a few worlds for 3 control periods, so the file takes under a minute from cold.
``DECLOCO_WARP_DEVICE=cuda`` runs the same tests on a GPU (benchmarks/gpu.sh).
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
import warnings
from typing import ClassVar

import numpy as np
import pytest

pytest.importorskip("mujoco_warp", reason="the warp extra is not installed (pip install -e '.[warp]')")
import torch  # noqa: E402
import warp  # noqa: E402

from decloco.bodies import build_model, hinge_layout, standard_body  # noqa: E402
from decloco.controllers import SCN, Observation, controller_names, make_controller  # noqa: E402
from decloco.errors import UserError  # noqa: E402
from decloco.fitness import FITNESS_FLOOR, evaluate  # noqa: E402
from decloco.simulation import Engine, SimulationConfig, WarpEngine  # noqa: E402
from decloco.benchmark import workload  # noqa: E402
from decloco.simulation.warp_engine import HostControllerWarning, _TorchController, placement  # noqa: E402

DEVICE = os.environ.get("DECLOCO_WARP_DEVICE", "cpu")
if DEVICE == "cpu":
    # Warp's CPU device serves only these tests, whose episodes are 3 control periods: a fresh
    # machine compiles every kernel module first, at -O0 in 44 s of one core against 58 s at the
    # CPU default -O2 (measured). The numbers are checked against the C engine either way.
    warp.config.optimization_level = 0
PERIODS = SimulationConfig(seconds=0.051)  # 3 control periods of 17 steps
WORLDS = 3


@pytest.fixture(scope="module")
def spider():
    return build_model(standard_body("spider"))


@pytest.fixture(scope="module")
def warp_engine(spider):
    with WarpEngine([spider], config=PERIODS, device=DEVICE) as engine:
        yield engine


def random_params(controller, rows, seed=0, scale=0.5):
    return np.random.default_rng(seed).uniform(-scale, scale, (rows, controller.num_params))


@pytest.mark.parametrize("name", controller_names())
def test_every_kind_runs_on_the_device_and_gives_the_numpy_targets(name):
    """Each registered kind on the device (torch, float32) against its numpy targets over ten
    control steps on the same readings, its state carried by each side on its own."""
    controller = make_controller(name)
    assert controller.on_device, f"{name} would run on the host"
    params = random_params(controller, 4, scale=1.0)
    layout = hinge_layout(build_model(standard_body("gecko")))
    on_device = _TorchController(controller, params, layout, 10, torch.device("cpu"))
    prepared, state = controller.prepare(params, layout, 10)
    rng = np.random.default_rng(1)
    for t in range(10):
        parts = (rng.normal(size=(4, 6, 7)), rng.normal(size=(4, 7)), rng.normal(size=(4, 6)))
        expected, state = controller.targets(prepared, state, Observation(*parts), t)
        got = on_device.targets(Observation(*(torch.as_tensor(part, dtype=torch.float32) for part in parts)), t)
        np.testing.assert_allclose(got.numpy(), expected, atol=2e-5)


@pytest.mark.parametrize("name", controller_names())
def test_in_the_air_the_episode_equals_the_c_engine_to_float32(spider, warp_engine, name):
    """Dropped from 1 m (no contact within the episode) the two physics agree to float32
    rounding: what is left to differ is the observation, controller and timing, and they do not."""
    controller = make_controller(name)
    params = random_params(controller, 2)
    start = np.tile(spider.initial_state(), (2, 1))
    start[:, 3] += 1.0  # core z (state = [time, qpos...])
    with Engine([spider], config=PERIODS, threads=1) as engine:
        (c,) = engine.run(controller, params, record_states=True, initial_states=[start])
    (w,) = warp_engine.run(controller, params, record_states=True, initial_states=[start])
    np.testing.assert_allclose(w.targets, c.targets, atol=2e-5)
    np.testing.assert_allclose(w.states, c.states, atol=5e-5)


@dataclasses.dataclass(frozen=True)
class InputProbe(SCN):
    """DecLoco that records what it is given at control step 0, in numpy only: the host path."""

    seen: list = dataclasses.field(default_factory=list, compare=False)
    on_device: ClassVar[bool] = False

    def targets(self, prepared, state, observation, t, xp=np):
        if t == 0:
            self.seen.append(np.concatenate([observation.hinges.reshape(len(observation.core), -1),
                                             observation.core, observation.core_velocity], axis=1))
        return super().targets(prepared, state, observation, t, xp)


def test_a_host_only_kind_sees_what_it_sees_on_the_c_engine_and_the_engine_says_so(spider, warp_engine):
    """A hand-posed start (core moved and turned, a hip turned): the same readings, to float32,
    the subclass's own ``targets`` called on the host, and one warning saying so."""
    state = spider.initial_state()
    state[1:3] = [1.0, 2.0]  # core x, y
    state[4:8] = [np.cos(0.2), 0.0, 0.0, np.sin(0.2)]  # core turned 0.4 rad about z
    state[1 + 7] = 0.5  # hinge 0 angle
    probe = InputProbe(name="decloco", neighbours=4)
    params = random_params(probe, 1, seed=6)
    with Engine([spider], config=PERIODS, threads=1) as engine:
        (c,) = engine.run(probe, params, initial_states=[state[None]])
    with pytest.warns(HostControllerWarning, match="decloco: no device implementation"):
        (w,) = warp_engine.run(probe, params, initial_states=[state[None]])
    c_inputs, w_inputs = probe.seen
    np.testing.assert_allclose(w_inputs, c_inputs, atol=1e-6)
    np.testing.assert_allclose(w.targets[:, 0], c.targets[:, 0], atol=1e-6)


@dataclasses.dataclass(frozen=True)
class Doubled(SCN):
    """A kind of one's own: an SCN subclass with its own targets, written for numpy and torch."""

    def targets(self, prepared, state, observation, t, xp=np):
        raw, state = super().targets(prepared, state, observation, t, xp)
        return xp.clip(2 * raw, -1.0, 1.0), state


def test_a_subclass_of_a_device_kind_runs_on_the_device_without_a_word(spider, warp_engine):
    controller = Doubled(name="doubled", neighbours=4)
    params = random_params(controller, 2, seed=7)
    assert placement(controller) == "doubled: targets on the device (torch, float32)"
    with warnings.catch_warnings():
        warnings.simplefilter("error", HostControllerWarning)
        (w,) = warp_engine.run(controller, params)
    with Engine([spider], config=PERIODS, threads=1) as engine:
        (c,) = engine.run(controller, params)
    np.testing.assert_allclose(w.targets[:, 0], c.targets[:, 0], atol=1e-6)


def test_first_control_periods_match_the_c_engine(spider, warp_engine):
    """With contacts Warp's own collision pipeline (fewer box-floor contact points) makes the
    two drift apart from the first step; over three periods by well under a millimetre."""
    controller = make_controller("decloco")
    params = random_params(controller, WORLDS)
    with Engine([spider], config=PERIODS, threads=1) as engine:
        (c,) = engine.run(controller, params, record_states=True)
    (w,) = warp_engine.run(controller, params, record_states=True)
    np.testing.assert_allclose(w.targets[:, 0], c.targets[:, 0], atol=1e-6)  # same start, same sensors
    np.testing.assert_allclose(w.targets, c.targets, atol=5e-3)
    np.testing.assert_allclose(w.states[:, :, 1:4], c.states[:, :, 1:4], atol=1e-3)  # core position
    np.testing.assert_allclose(w.states[:, :, 4:8], c.states[:, :, 4:8], atol=5e-3)  # core quaternion
    np.testing.assert_allclose(w.core_end, c.core_end, atol=1e-3)
    np.testing.assert_array_equal(w.core_start, c.core_start)
    np.testing.assert_array_equal(w.heading_start, c.heading_start)
    np.testing.assert_allclose(w.heading_end, c.heading_end, atol=1e-2)  # the quaternions' 5e-3, as a yaw
    assert not w.diverged.any()
    assert w.states.shape == c.states.shape and w.targets.shape == (WORLDS, PERIODS.num_controls, 8)


def test_a_diverging_world_gets_the_floor_without_poisoning_the_others(spider, warp_engine):
    controller = make_controller("decloco")
    params = random_params(controller, WORLDS, seed=2)
    rest = np.tile(spider.initial_state(), (WORLDS, 1))
    absurd = rest.copy()
    absurd[1, 1 + spider.model.nq :] = 1e12  # a world thrown at 1e12 m/s and rad/s
    result = evaluate(warp_engine, controller, params, initial_states=[absurd])
    terms = result.bodies["spider"]
    assert terms["diverged"].tolist() == [False, True, False]
    assert terms["fitness"][1] == FITNESS_FLOOR
    assert np.all(terms["fitness"][[0, 2]] > FITNESS_FLOOR)
    (alone,) = warp_engine.run(controller, params, initial_states=[rest])
    (mixed,) = warp_engine.run(controller, params, initial_states=[absurd])
    np.testing.assert_array_equal(mixed.targets[[0, 2]], alone.targets[[0, 2]])
    np.testing.assert_array_equal(mixed.core_end[[0, 2]], alone.core_end[[0, 2]])
    assert mixed.displacement_x[1] == 0.0


def test_runs_are_deterministic_on_a_device(spider, warp_engine):
    controller = make_controller("mlp4")
    params = random_params(controller, WORLDS, seed=4)
    noise = [np.random.default_rng(5).normal(0, 0.1, (WORLDS, PERIODS.num_controls, 8))]
    first, = warp_engine.run(controller, params, target_noise=noise)
    second, = warp_engine.run(controller, params, target_noise=noise)
    with WarpEngine([spider], config=PERIODS, device=DEVICE) as fresh:
        third, = fresh.run(controller, params, target_noise=noise)
    for other in (second, third):
        np.testing.assert_array_equal(other.targets, first.targets)
        np.testing.assert_array_equal(other.core_end, first.core_end)


def test_a_missing_install_or_device_is_one_line(spider, monkeypatch):
    with pytest.raises(UserError, match="warp device must be one of"):
        WarpEngine([spider], device="tpu")
    if not warp.is_cuda_available():
        with pytest.raises(UserError, match="sees no CUDA device"):
            WarpEngine([spider], device="cuda")
    monkeypatch.setitem(sys.modules, "mujoco_warp", None)  # as if the extra were not installed
    with pytest.raises(UserError, match=r"pip install 'decloco\[warp\]'"):
        WarpEngine([spider], device=DEVICE)


def test_the_bench_sine_gait_runs_and_states_are_recorded_as_the_c_engine_does(spider, warp_engine):
    """``decloco bench``'s duck-typed sine gait runs on the host path; recorded states have the
    C engine's layout ([time, qpos, qvel] at each control step and at the end)."""
    gait, params = workload("sine", WORLDS)
    with Engine([spider], config=PERIODS, threads=1) as engine:
        (c,) = engine.run(gait, params, record_states=True)
    with pytest.warns(HostControllerWarning, match="sine: no device implementation"):
        (w,) = warp_engine.run(gait, params, record_states=True)
    np.testing.assert_allclose(w.targets, c.targets, atol=1e-7)
    assert w.states.shape == c.states.shape == (WORLDS, PERIODS.num_controls + 1, 1 + spider.model.nq + spider.model.nv)
    np.testing.assert_allclose(w.states[0, :, 0], np.arange(PERIODS.num_controls + 1) * 0.017, atol=1e-6)
    np.testing.assert_array_equal(w.states[:, -1, 1:4], w.core_end)
    from decloco.simulation.engine import core_heading
    np.testing.assert_array_equal(core_heading(w.states[:, -1, 4:8]), w.heading_end)


def test_the_factory_and_the_config_reach_the_warp_backend():
    from decloco.evolution import load_config
    from decloco.simulation import make_engine

    config = SimulationConfig(seconds=0.1, backend="warp", warp_device="cpu")
    robot = build_model(standard_body("spider"))
    controller = make_controller("decloco")
    params = np.zeros((2, controller.num_params))
    with make_engine([robot], config, 1) as engine:
        assert isinstance(engine, WarpEngine)
        (episodes,) = engine.run(controller, params, bodies=["spider"])
    assert episodes.targets.shape == (2, config.num_controls, 8)
    with pytest.raises(UserError, match="unknown backend 'gpu'"):
        load_config(preset="smoke", overrides={"simulation": {"backend": "gpu"}})
    assert load_config(preset="smoke", overrides={"simulation": {"backend": "warp"}}).simulation.backend == "warp"


def test_evaluate_runs_on_the_warp_backend_from_the_command_line(run_cli, tmp_path):
    code, out, err = run_cli("evaluate", "--random", "2", "--bodies", "spider", "--seconds", "0.1", "--repeats", "2",
                             "--backend", "warp", "--warp-device", "cpu", "--json")
    assert code == 0, err
    import json

    episodes = json.loads(out)["bodies"]["spider"]["episodes"]["displacement_x"]
    assert np.array(episodes).shape == (2, 2) and np.all(np.isfinite(episodes))


def test_bench_on_warp_says_where_each_kind_computes_its_targets(run_cli):
    code, stdout, stderr = run_cli("bench", "--backend", "warp", "--warp-device", DEVICE, "--batches", "1",
                                   "--seconds", "0.051", "--pairs", "3")
    assert code == 0, stderr
    text = " ".join(stdout.split())
    for name in controller_names():
        assert f"{name}: targets on the device" in text
    assert "sine: no device implementation (on_device is False), so its targets run on the host" in text
    code, stdout, _ = run_cli("bench", "--backend", "warp", "--warp-device", DEVICE, "--batches", "1",
                              "--seconds", "0.051", "--pairs", "3", "--json")
    assert json.loads(stdout)["controllers"] == {**{name: "device" for name in controller_names()}, "sine": "host"}
