"""The batched closed-loop engine: live observations, equality with a plain mj_step loop,
determinism, and divergence handling."""

from __future__ import annotations

import dataclasses
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from decloco.bodies import build_model, hinge_layout, standard_body
from decloco.bodies.mjcf import RobotModel
from decloco.controllers import SCN, Observation, controller_names, make_controller
from decloco.controllers.networks import gathered
from decloco.fitness import FITNESS_FLOOR, evaluate
from decloco.simulation import Engine, SimulationConfig

SHORT = SimulationConfig(seconds=0.3)  # 300 steps: 18 control steps, the last one 11 steps long


@pytest.fixture(scope="module")
def spider():
    return build_model(standard_body("spider"))


def random_params(controller, rows, seed=0, scale=0.5):
    return np.random.default_rng(seed).uniform(-scale, scale, (rows, controller.num_params))


@dataclasses.dataclass(frozen=True)
class InputProbe(SCN):
    """DecLoco that also records the inputs it is given at control step 0."""

    seen: list = dataclasses.field(default_factory=list, compare=False)

    def targets(self, prepared, state, observation, t, xp=np):
        if t == 0:
            self.seen.append((gathered(observation.hinges, prepared["inputs"]).copy(), observation.core.copy(),
                              observation.core_velocity.copy()))
        return super().targets(prepared, state, observation, t, xp)


def test_observation_of_a_hand_posed_model_equals_the_pose_set(spider):
    """Core moved to (1, 2), front hip (hinge 0, a yaw joint) turned by 0.5 rad: the knee
    (hinge 1) swings round the hip, and positions are relative to the core's start."""
    theta = 0.5
    state = spider.initial_state()
    state[1:3] = [1.0, 2.0]  # core x, y (state = [time, qpos...])
    state[1 + 7] = theta  # hinge 0 angle
    probe = InputProbe(name="decloco", neighbours=4)
    with Engine([spider], config=SimulationConfig(seconds=0.017), threads=1) as engine:
        engine.run(probe, np.zeros((1, probe.num_params)), initial_states=[state[None]])
    inputs, core, velocity = probe.seen[0]
    own = inputs[0, :, :7]  # each hinge's own state: (hinges x 7)
    np.testing.assert_array_equal(core[0], [0, 0, 0, 0, 0, 0, 1])  # at its start, unturned
    np.testing.assert_array_equal(velocity[0], np.zeros(6))

    hip_anchor = np.array([0.079025, 0.0, 0.0])
    np.testing.assert_allclose(own[0, :3], hip_anchor, atol=1e-12)
    knee = hip_anchor + 0.146561 * np.array([np.cos(theta), np.sin(theta), 0.0])
    np.testing.assert_allclose(own[1, :3], knee, atol=1e-6)
    # The hip body is Rx(90°) then Ry(theta); the knee body is Rz(theta) ([x, y, z, w] order).
    c, s = np.sqrt(0.5), np.sqrt(0.5)
    C, S = np.cos(theta / 2), np.sin(theta / 2)
    np.testing.assert_allclose(own[0, 3:], [s * C, c * S, s * S, c * C], atol=1e-12)
    np.testing.assert_allclose(own[1, 3:], [0.0, 0.0, S, C], atol=1e-12)
    # Neighbour slots hold the neighbours' own states (hinge 1's first neighbour is hinge 0).
    np.testing.assert_array_equal(inputs[0, 1, 7:14], own[0])


def plain_loop(robot: RobotModel, controller, params_row, config):
    """One episode with mj_step, the controller fed by hand-decoded sensors at every control step."""
    model = robot.model
    data = mujoco.MjData(model)
    mujoco.mj_setState(model, data, robot.initial_state(), mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)
    start = data.qpos[:3].copy()
    hinges = robot.num_hinges
    controller = controller.at_period(config.control_seconds)  # the seconds between its calls
    prepared, state = controller.prepare(params_row[None], hinge_layout(robot), config.num_controls)
    targets = []
    done = 0
    for step in range(config.num_controls):
        own = np.empty((hinges, 7))
        for j in range(hinges):
            base = 3 + 7 * j
            own[j, :3] = data.sensordata[base : base + 3] - start
            w, x, y, z = data.sensordata[base + 3 : base + 7]
            own[j, 3:] = [x, y, z, w]
        w, x, y, z = data.qpos[3:7]
        core = np.concatenate([data.sensordata[0:3] - start, [x, y, z, w]])
        seen = Observation(own[None], core[None], data.qvel[None, :6].copy())
        action, state = controller.targets(prepared, state, seen, step)
        action = action[0]
        targets.append(action)
        data.ctrl[:] = action
        for _ in range(min(config.control_period, config.steps - done)):
            previous_qvel = data.qvel.copy()
            mujoco.mj_step(model, data)
            done += 1
        # The engine's warmstart for the next control period (see engine.py).
        data.qacc_warmstart[:] = (data.qvel - previous_qvel) / model.opt.timestep
    return np.array(targets), data.qpos[:3].copy()


@pytest.mark.parametrize("name", controller_names())
def test_closed_loop_batch_equals_a_plain_mj_step_loop(spider, name):
    controller = make_controller(name)
    params = random_params(controller, 3)
    with Engine([spider], config=SHORT, threads=2) as engine:
        (episodes,) = engine.run(controller, params)
    for row in range(3):
        targets, core_end = plain_loop(spider, controller, params[row], SHORT)
        np.testing.assert_array_equal(episodes.targets[row], targets)
        np.testing.assert_array_equal(episodes.core_end[row], core_end)
    assert not np.allclose(episodes.targets[:, 1:], episodes.targets[:, :-1])  # the joints did move


def test_results_do_not_depend_on_threads_batch_size_or_order(spider):
    controller = make_controller("decloco")
    params = random_params(controller, 5, seed=3)
    with Engine([spider], config=SHORT, threads=1) as engine:
        (alone,) = engine.run(controller, params)
    with Engine([spider], config=SHORT, threads=2) as engine:
        (together,) = engine.run(controller, params)
        (subset,) = engine.run(controller, params[[4, 1]])
    np.testing.assert_array_equal(together.targets, alone.targets)
    np.testing.assert_array_equal(together.core_end, alone.core_end)
    np.testing.assert_array_equal(subset.targets, alone.targets[[4, 1]])
    np.testing.assert_array_equal(subset.core_end, alone.core_end[[4, 1]])


def test_lanes_split_every_body_and_its_options_the_same_way(spider):
    """Three lanes over five episodes on two bodies, run in reverse order, with start states,
    target noise and recorded states: each body's episodes come back whole and in order."""
    gecko = build_model(standard_body("gecko"))
    controller = make_controller("decloco")
    params = random_params(controller, 5, seed=4)
    rng = np.random.default_rng(0)
    noise = [rng.normal(0, 0.05, (5, SHORT.num_controls, robot.num_hinges)) for robot in (gecko, spider)]
    starts = [np.tile(robot.initial_state(), (5, 1)) for robot in (gecko, spider)]
    for start in starts:
        start[:, 1] += np.arange(5)  # each episode starts somewhere else along x
    options = {"bodies": ["gecko", "spider"], "target_noise": noise, "initial_states": starts, "record_states": True}
    with Engine([spider, gecko], config=SHORT, threads=1) as engine:
        alone = engine.run(controller, params, **options)
    with Engine([spider, gecko], config=SHORT, threads=3) as engine:
        lanes = engine.run(controller, params, **options)
    assert [episodes.body_name for episodes in lanes] == ["gecko", "spider"]
    for one, split in zip(alone, lanes):
        for name in ("targets", "core_start", "core_end", "diverged", "states", "heading_start", "heading_end"):
            np.testing.assert_array_equal(getattr(split, name), getattr(one, name))
    np.testing.assert_allclose(lanes[0].core_start[:, 0] - lanes[0].core_start[0, 0], np.arange(5))


def test_the_net_turn_is_the_cores_heading_at_the_end_less_at_the_start(spider):
    """Episodes started turned by α about the vertical (their core's quaternion) read α as their
    start heading; each end heading is the yaw of the core's x axis in the recorded end state (by
    scipy's rotation), and the net turn is their difference wrapped into (-π, π]."""
    from scipy.spatial.transform import Rotation

    controller = make_controller("decloco")
    params = random_params(controller, 4, seed=8, scale=1.0)
    alpha = np.array([0.0, 1.0, -2.5, 3.1])
    start = np.tile(spider.initial_state(), (4, 1))
    start[:, 4:8] = Rotation.from_euler("z", alpha[:, None]).as_quat(scalar_first=True)  # qpos: x y z, then w x y z
    config = SimulationConfig(seconds=1.0)
    with Engine([spider], config=config, threads=1) as engine:
        (episodes,) = engine.run(controller, params, initial_states=[start], record_states=True)
    np.testing.assert_allclose(episodes.heading_start, alpha, atol=1e-12)
    x_axis = Rotation.from_quat(episodes.states[:, -1, 4:8], scalar_first=True).apply([1.0, 0.0, 0.0])
    np.testing.assert_allclose(episodes.heading_end, np.arctan2(x_axis[:, 1], x_axis[:, 0]), atol=1e-12)
    turn = episodes.heading_end - alpha
    np.testing.assert_allclose(np.exp(1j * episodes.net_turn), np.exp(1j * turn), atol=1e-12)
    assert np.all((-np.pi < episodes.net_turn) & (episodes.net_turn <= np.pi)) and np.abs(episodes.net_turn).max() > 0.01
    # across ±π: a core that turned 0.28 rad past the back reads 0.28, not -6.0
    # (a half turn reads +π, the end of (-π, π] it lies in)
    crossing = dataclasses.replace(episodes, heading_start=np.array([3.0, -3.0, 0.5, np.pi]),
                                   heading_end=np.array([-3.0, 3.0, 0.2, -np.pi]))
    np.testing.assert_allclose(crossing.net_turn, [2 * np.pi - 6.0, 6.0 - 2 * np.pi, -0.3, 0.0], atol=1e-12)
    half = dataclasses.replace(episodes, heading_start=np.array([-np.pi / 2, 0.0]), heading_end=np.array([np.pi / 2, np.pi]))
    np.testing.assert_allclose(half.net_turn, [np.pi, np.pi], atol=0)


def test_a_failing_lane_fails_the_run_and_leaves_the_engine_usable(spider):
    controller = make_controller("decloco")
    params = random_params(controller, 4, seed=5)

    class FailsOnOneLane:
        """The controller, except that the lane holding params[0] raises at its third control step."""
        neighbours, num_params = controller.neighbours, controller.num_params

        def prepare(self, rows, layout, controls):
            inner, state = controller.prepare(rows, layout, controls)
            return {**inner, "failing": bool((rows == params[0]).all(axis=1).any())}, state

        def targets(self, prepared, state, observation, step, xp=np):
            if prepared["failing"] and step == 2:
                raise ArithmeticError("lane 0 failed")
            return controller.targets(prepared, state, observation, step)

    with Engine([spider], config=SHORT, threads=2) as engine:
        with pytest.raises(ArithmeticError, match="lane 0 failed"):
            engine.run(FailsOnOneLane(), params)
        (after,) = engine.run(controller, params)
    with Engine([spider], config=SHORT, threads=1) as engine:
        (alone,) = engine.run(controller, params)
    np.testing.assert_array_equal(after.core_end, alone.core_end)


def test_results_do_not_depend_on_the_process(spider):
    script = (
        "import numpy as np\n"
        "from decloco.bodies import build_model, standard_body\n"
        "from decloco.controllers import make_controller\n"
        "from decloco.simulation import Engine, SimulationConfig\n"
        "c = make_controller('decloco')\n"
        "p = np.random.default_rng(3).uniform(-0.5, 0.5, (2, c.num_params))\n"
        "with Engine([build_model(standard_body('spider'))], config=SimulationConfig(seconds=0.3), threads=1) as e:\n"
        "    (r,) = e.run(c, p)\n"
        "print(' '.join(v.hex() for v in r.core_end.ravel()))\n"
    )
    output = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout.split()
    controller = make_controller("decloco")
    with Engine([spider], config=SHORT, threads=2) as engine:
        (here,) = engine.run(controller, random_params(controller, 2, seed=3))
    assert output == [v.hex() for v in here.core_end.ravel()]


def test_an_unstable_model_gets_the_fitness_floor_not_an_exception(spider):
    unstable = build_model(dataclasses.replace(standard_body("spider"), name="unstable"), torque_limited=False)
    unstable.model.actuator_gainprm[:, 0] = 1e9  # servos far too stiff for a 1 ms step
    unstable.model.actuator_biasprm[:, 1] = -1e9
    controller = make_controller("decloco")
    with Engine([spider, unstable], config=SHORT, threads=2) as engine:
        result = evaluate(engine, controller, random_params(controller, 2))
    assert result.bodies["spider"]["diverged"].tolist() == [False, False]
    assert np.all(result.bodies["spider"]["fitness"] > FITNESS_FLOOR)
    assert result.bodies["unstable"]["diverged"].tolist() == [True, True]
    assert result.fitness.tolist() == [FITNESS_FLOOR, FITNESS_FLOOR]  # the min over bodies
    assert result.floor_episodes == 2


def test_episode_length_and_recorded_states(spider):
    config = SimulationConfig()
    assert (config.steps, config.num_controls) == (6000, 353)
    controller = make_controller("scn0")
    with Engine([spider], config=SHORT, threads=1) as engine:
        (episodes,) = engine.run(controller, random_params(controller, 2), record_states=True)
    assert episodes.targets.shape == (2, SHORT.num_controls, 8)
    assert episodes.states.shape[:2] == (2, SHORT.num_controls + 1)
    np.testing.assert_allclose(episodes.states[0, :-1, 0], np.arange(SHORT.num_controls) * 0.017)
    assert episodes.states[0, -1, 0] == pytest.approx(0.3)
    np.testing.assert_array_equal(episodes.states[:, -1, 1:4], episodes.core_end)


@pytest.mark.parametrize("name", ["decloco", "cpg"])
def test_the_live_episode_a_viewer_shows_is_the_engines_episode(spider, name):
    """What `decloco view` draws, step by step, is the episode the engine measures: the same targets
    and displacement, unperturbed and with the measure's micro-perturbation of a given repeat."""
    from decloco.simulation.live import LiveEpisode
    from decloco.simulation.perturbation import target_perturbations

    controller = make_controller(name)
    params = random_params(controller, 2, seed=5)
    noise = target_perturbations("spider", spider.num_hinges, SHORT.num_controls, 1e-4, (0,), 2)
    with Engine([spider], config=SHORT, threads=1) as engine:
        (plain,) = engine.run(controller, params[1:])
        (perturbed,) = engine.run(controller, params[1:], target_noise=[noise[1][None]])
    live = LiveEpisode(spider, controller, params[1], SHORT)
    steps = 0
    while live.step():
        steps += 1
    assert steps == SHORT.num_controls and live.done and not live.step()
    np.testing.assert_array_equal(live.targets, plain.targets[0])
    assert live.displacement_x == plain.displacement_x[0]
    live.reset(live.perturbed(1, 1e-4))
    assert live.time == 0.0 and live.step_index == 0
    while live.step():
        pass
    np.testing.assert_array_equal(live.targets, perturbed.targets[0])
    assert live.displacement_x == perturbed.displacement_x[0] != plain.displacement_x[0]


def test_the_live_episode_diverges_where_the_engine_does():
    """An episode MuJoCo resets mid-way (its acceleration blew up) is diverged in the viewer too:
    the same targets, dx 0 as the engine counts it, and the episode's clock not restarted."""
    from decloco.bodies import resolve_body
    from decloco.controllers import random_params as uniform_params
    from decloco.simulation.live import LiveEpisode

    config = SimulationConfig(seconds=3.0, integrator="euler", timestep=0.01, torque_limited=False)
    robot = build_model(resolve_body("spider"), **config.model_options())
    controller = make_controller("decloco")
    params = uniform_params(controller, 16, seed=0)[12:13] * 100  # blows up at 1.64 s
    with Engine([robot], config=config, threads=1) as engine:
        (episodes,) = engine.run(controller, params)
    assert episodes.diverged[0]  # the case under test: the engine saw a blow-up
    live = LiveEpisode(robot, controller, params[0], config)
    while live.step():
        pass
    assert live.diverged and live.displacement_x == episodes.displacement_x[0] == 0.0
    assert live.time == pytest.approx(config.seconds)
    np.testing.assert_array_equal(live.targets, episodes.targets[0])
