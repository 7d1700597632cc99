"""Controllers that know their body (docs/controllers.md): the hinge layout a controller is
prepared with, the kinds beyond the paper against hand computations (Revolve2's CPG
written down from its source), and the registry as the one place a kind is added."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from decloco.bodies import body_from_tree, build_model, hinge_layout, standard_body
from decloco.bodies.geometry import HINGE_RANGE
from decloco.controllers import (CONTROLLERS, SCN, ControllerKind, Observation, controller_names, make_controller,
                                 random_params, read_params, register, unregister)
from decloco.controllers.networks import CPG_DT, POSITION_SCALE, cpg_connections
from decloco.simulation import Engine, SimulationConfig

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")


def layout_of(tree: dict, name: str = "body"):
    return hinge_layout(build_model(body_from_tree(name, tree)))


def observation(episodes: int, hinges: int, seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    return Observation(rng.uniform(-1, 1, (episodes, hinges, 7)), rng.uniform(-1, 1, (episodes, 7)),
                       rng.uniform(-1, 1, (episodes, 6)))


# --- the layout ----------------------------------------------------------------------------------


def test_the_spider_layout_is_its_rest_pose_and_tree():
    layout = hinge_layout(build_model(standard_body("spider")))
    # 0/1 front hip/knee, 2/3 right, 4/5 back, 6/7 left; hip - brick - knee on each face.
    assert layout.depth.tolist() == [1, 3] * 4
    assert layout.parent.tolist() == [-1, 0, -1, 2, -1, 4, -1, 6]
    assert layout.grid.tolist() == [[1, 0, 0], [3, 0, 0], [0, -1, 0], [0, -3, 0],
                                    [-1, 0, 0], [-3, 0, 0], [0, 1, 0], [0, 3, 0]]
    np.testing.assert_allclose(layout.position[0], [0.079025, 0.0, 0.0], atol=1e-12)  # the front hip's servo
    np.testing.assert_allclose(layout.position[2], [0.0, -0.079025, 0.0], atol=1e-12)  # the right one
    np.testing.assert_allclose(np.abs(layout.axis[0]), [0, 0, 1], atol=1e-12)  # hips turn about z (yaw)
    np.testing.assert_allclose(np.abs(layout.axis[1]), [0, 1, 0], atol=1e-12)  # the front knee about y
    np.testing.assert_allclose(np.linalg.norm(layout.orientation, axis=1), 1.0)
    np.testing.assert_array_equal(layout.neighbours(4), standard_body("spider").hinge_neighbours(4))


def test_the_layout_is_what_the_engine_sees_at_rest_and_not_the_start_state():
    robot = build_model(standard_body("gecko"))
    layout = hinge_layout(robot)
    seen = []

    @dataclasses.dataclass(frozen=True)
    class Probe(SCN):
        def prepare(self, params, layout, num_controls):
            seen.append(layout)
            return super().prepare(params, layout, num_controls)

        def targets(self, prepared, state, observation, t, xp=np):
            if t == 0:
                seen.append(observation.hinges[0, :, :3] - observation.core[0, None, :3])
            return super().targets(prepared, state, observation, t, xp)

    start = robot.initial_state()
    start[1:3] = [3.0, -2.0]  # somewhere else: the layout is the body's, not the episode's
    with Engine([robot], config=SimulationConfig(seconds=0.017), threads=1) as engine:
        engine.run(Probe(name="probe", neighbours=4), np.zeros((1, 84)), initial_states=[start[None]])
    given, relative = seen
    assert given.name == "gecko"
    np.testing.assert_allclose(relative, layout.position, atol=1e-9)


# --- Revolve2's CPG network --------------------------------------------------------------------


def test_cpg_couples_what_revolve2s_neighbour_walk_reaches():
    """Revolve2 1.2.4's ``Module.neighbours(2)`` (run on mock modules when this was written)
    reaches a hinge's child, parent and grandparent: ancestors up to two modules, no siblings."""
    spider = hinge_layout(build_model(standard_body("spider")))
    assert cpg_connections(spider).tolist() == [[0, 1], [2, 3], [4, 5], [6, 7]]  # hip-knee; hips never
    chain = layout_of({"type": "core", "children": {"front": {"type": "hinge", "children": {"attachment": {
        "type": "hinge", "children": {"attachment": {"type": "hinge", "children": {"attachment": {
            "type": "hinge"}}}}}}}}})
    assert cpg_connections(chain).tolist() == [[0, 1], [0, 2], [1, 2], [1, 3], [2, 3]]
    siblings = layout_of({"type": "core", "children": {"front": {"type": "brick", "children": {
        "left": {"type": "hinge"}, "right": {"type": "hinge"}}}}})
    assert cpg_connections(siblings).shape == (0, 2)


def revolve2_step(W: np.ndarray, X: np.ndarray, dt: float) -> np.ndarray:
    """One step of BrainCpgInstance._rk45 (the classic 4-stage formula) of X' = WX, clipped to ±1."""
    A1 = W @ X
    A2 = W @ (X + dt / 2 * A1)
    A3 = W @ (X + dt / 2 * A2)
    A4 = W @ (X + dt * A3)
    return np.clip(X + dt / 6 * (A1 + 2 * (A2 + A3) + A4), -1, 1)


def test_cpg_targets_follow_revolve2s_equations_on_two_hinges():
    """Two hinges in a row (core - hinge - hinge), written down from BrainCpgInstance and
    CpgNetworkStructure: state [x1, x2, y1, y2] from [+√2/2, +√2/2, -√2/2, -√2/2];
    W[0,2] = c11, W[2,0] = -c11, W[1,3] = c22, W[3,1] = -c22, W[0,1] = c12, W[1,0] = -c12;
    one RK4 step of X' = WX with dt = 1/60 per control step, clipped to ±1; target = x × range."""
    layout = layout_of({"type": "core", "children": {"front": {"type": "hinge", "children": {
        "attachment": {"type": "hinge"}}}}})
    assert layout.grid.tolist() == [[1, 0, 0], [2, 0, 0]]
    controller = make_controller("cpg")
    params = np.random.default_rng(3).normal(0, 1.5, (1, controller.num_params))
    p = params[0]
    W1, w2, b2 = p[:112].reshape(16, 7), p[112:128], p[128]

    def cppn(g1, g2):
        return float(w2 @ np.tanh(W1 @ np.array([1.0, *g1, *g2])) + b2)

    c11, c22, c12 = cppn((1, 0, 0), (1, 0, 0)), cppn((2, 0, 0), (2, 0, 0)), cppn((1, 0, 0), (2, 0, 0))
    W = np.array([[0, c12, c11, 0], [-c12, 0, 0, c22], [-c11, 0, 0, 0], [0, -c22, 0, 0]])
    X = np.array([1, 1, -1, -1]) * 0.5 * math.sqrt(2)
    prepared, state = controller.prepare(params, layout, num_controls=5)
    np.testing.assert_allclose(prepared["W"][0], W, atol=1e-12)
    np.testing.assert_array_equal(state["cpg"][0], X)
    seen = observation(1, 2)
    for t in range(5):
        X = revolve2_step(W, X, 1 / 60)
        got, state = controller.targets(prepared, state, seen, t)
        np.testing.assert_allclose(got[0], X[:2] * HINGE_RANGE, atol=1e-12)
        np.testing.assert_allclose(state["cpg"][0], X, atol=1e-12)
    assert CPG_DT == 1 / 60


@pytest.mark.parametrize("period", [0.017, 0.05])
def test_the_exact_cpg_follows_revolve2_with_sine_bounded_weights_at_the_real_control_period(period):
    """cpg-exact on the same two hinges: Revolve2's CPPN output is a signed sine, so each weight is
    sin(network output), in [-1, 1]; and its dt is the time between two brain calls, here the
    engine's control period (17 ms as decloco simulates, 50 ms as Revolve2's standard 20 Hz)."""
    layout = layout_of({"type": "core", "children": {"front": {"type": "hinge", "children": {
        "attachment": {"type": "hinge"}}}}})
    exact = make_controller("cpg-exact")
    params = np.random.default_rng(3).normal(0, 1.5, (1, exact.num_params))
    p = params[0]
    W1, w2, b2 = p[:112].reshape(16, 7), p[112:128], p[128]

    def cppn(g1, g2):
        return math.sin(float(w2 @ np.tanh(W1 @ np.array([1.0, *g1, *g2])) + b2))

    c11, c22, c12 = cppn((1, 0, 0), (1, 0, 0)), cppn((2, 0, 0), (2, 0, 0)), cppn((1, 0, 0), (2, 0, 0))
    W = np.array([[0, c12, c11, 0], [-c12, 0, 0, c22], [-c11, 0, 0, 0], [0, -c22, 0, 0]])
    X = np.array([1, 1, -1, -1]) * 0.5 * math.sqrt(2)
    timed = exact.at_period(period)
    assert exact.dt == CPG_DT and timed.dt == period and timed.num_params == exact.num_params
    prepared, state = timed.prepare(params, layout, num_controls=5)
    np.testing.assert_allclose(prepared["W"][0], W, atol=1e-12)
    assert np.abs(prepared["W"]).max() <= 1.0
    seen = observation(1, 2)
    for t in range(5):
        X = revolve2_step(W, X, period)
        got, state = timed.targets(prepared, state, seen, t)
        np.testing.assert_allclose(got[0], X[:2] * HINGE_RANGE, atol=1e-12)
    # cpg, as its runs were trained, is unchanged: its weights unbounded, its dt 1/60 s whatever the engine
    assert make_controller("cpg").at_period(period).dt == CPG_DT


def test_the_engine_runs_the_exact_cpg_at_its_own_control_period():
    """The C engine tells cpg-exact its control period (control_period x timestep): the same
    parameters at another period give other targets, and cpg (fixed 1/60 s) the same ones."""
    robot = build_model(standard_body("spider"))
    layout = hinge_layout(robot)
    for name, differs in (("cpg-exact", True), ("cpg", False)):
        controller = make_controller(name)
        params = random_params(controller, 2, seed=4)
        runs = []
        for period in (17, 50):
            config = SimulationConfig(seconds=0.2, control_period=period)
            with Engine([robot], config=config, threads=1) as engine:
                (episodes,) = engine.run(controller, params)
            prepared, state = controller.at_period(period * 0.001).prepare(params, layout, config.num_controls)
            expected, _ = controller.at_period(period * 0.001).targets(prepared, state, observation(2, layout.num_hinges), 0)
            np.testing.assert_allclose(episodes.targets[:, 0], expected, atol=1e-12)  # the open loop's first step
            runs.append(episodes.targets[:, 0])
        assert (not np.allclose(runs[0], runs[1])) == differs, name


def test_cpg_is_open_loop_and_its_state_is_all_it_carries():
    layout = hinge_layout(build_model(standard_body("spider")))
    controller = make_controller("cpg")
    params = np.random.default_rng(4).normal(0, 2, (3, controller.num_params))
    prepared, state = controller.prepare(params, layout, 10)
    a, after_a = controller.targets(prepared, state, observation(3, 8, seed=1), 0)
    b, after_b = controller.targets(prepared, state, observation(3, 8, seed=2), 0)
    np.testing.assert_array_equal(a, b)  # readings do not matter
    np.testing.assert_array_equal(state["cpg"][:, :8], np.full((3, 8), math.sqrt(0.5)))  # not mutated
    np.testing.assert_array_equal(after_a["cpg"], after_b["cpg"])


# --- the travelling wave and global information ---------------------------------------------------


def test_wave_targets_equal_a_hand_computation():
    layout = hinge_layout(build_model(standard_body("gecko")))
    controller = make_controller("wave")
    assert controller.num_params == 84 + 96
    params = np.random.default_rng(5).uniform(-0.5, 0.5, (2, controller.num_params))
    seen = observation(2, 6, seed=3)
    t = 7
    prepared, state = controller.prepare(params, layout, 10)
    got, _ = controller.targets(prepared, state, seen, t)
    neighbours = layout.neighbours(4)
    for e in range(2):
        p = params[e]
        w, b, amp, omega, phase = p[:35], p[35], p[36:52], p[52:68], p[68:84]
        k, m = p[84:132].reshape(16, 3), p[132:180].reshape(16, 3)
        for j in range(6):
            place = layout.position[j] / POSITION_SCALE
            fourier = sum(amp[i] * (1 + m[i] @ place) * np.sin(omega[i] * t + phase[i] + k[i] @ place)
                          for i in range(16))
            x = np.concatenate([seen.hinges[e, j]] + [seen.hinges[e, n] for n in neighbours[j]])
            expected = w @ x + b + fourier
            assert got[e, j] == pytest.approx(np.clip(expected, -HINGE_RANGE, HINGE_RANGE), abs=1e-12)


def test_with_zero_wave_and_gain_the_wave_is_decloco():
    layout = hinge_layout(build_model(standard_body("spider")))
    wave, decloco = make_controller("wave"), make_controller("decloco")
    params = np.random.default_rng(6).uniform(-0.3, 0.3, (2, decloco.num_params))
    seen = observation(2, 8)
    prepared, state = wave.prepare(np.concatenate([params, np.zeros((2, 96))], axis=1), layout, 10)
    reference, _ = decloco.prepare(params, layout, 10)
    for t in (0, 9):
        np.testing.assert_allclose(wave.targets(prepared, state, seen, t)[0],
                                   decloco.targets(reference, {}, seen, t)[0], atol=1e-12)


def test_steer_targets_equal_a_hand_computation_and_with_zero_steer_are_the_wave():
    """A core turned by ψ: each sinusoid's amplitude gains s_i y_j sin ψ, y_j the hinge's lateral
    rest position; with s = 0, or facing +x, the targets are the wave's."""
    layout = hinge_layout(build_model(standard_body("gecko")))
    steer, wave = make_controller("steer"), make_controller("wave")
    assert steer.num_params == wave.num_params + 16 == 196
    params = np.random.default_rng(9).uniform(-0.5, 0.5, (2, steer.num_params))
    psi, t = np.array([0.6, -2.0]), 5
    seen = observation(2, 6, seed=4)
    seen.core[:, 3:] = np.stack([np.zeros(2), np.zeros(2), np.sin(psi / 2), np.cos(psi / 2)], 1)
    prepared, state = steer.prepare(params, layout, 10)
    got, after = steer.targets(prepared, state, seen, t)
    assert after == {}
    for e in range(2):
        p = params[e]
        w, b, amp, omega, phase = p[:35], p[35], p[36:52], p[52:68], p[68:84]
        k, m, turn = p[84:132].reshape(16, 3), p[132:180].reshape(16, 3), p[180:196]
        for j, row in enumerate(layout.neighbours(4)):
            place = layout.position[j] / POSITION_SCALE
            fourier = sum(amp[i] * (1 + m[i] @ place + turn[i] * place[1] * np.sin(psi[e]))
                          * np.sin(omega[i] * t + phase[i] + k[i] @ place) for i in range(16))
            x = np.concatenate([seen.hinges[e, j]] + [seen.hinges[e, n] for n in row])
            assert got[e, j] == pytest.approx(np.clip(w @ x + b + fourier, -HINGE_RANGE, HINGE_RANGE), abs=1e-12)
    reference, _ = wave.prepare(params[:, :180], layout, 10)
    expected, _ = wave.targets(reference, {}, seen, t)
    unsteered = params.copy()
    unsteered[:, 180:] = 0.0
    np.testing.assert_allclose(steer.targets(steer.prepare(unsteered, layout, 10)[0], {}, seen, t)[0], expected,
                               atol=1e-12)
    seen.core[:, 3:] = [0, 0, 0, 1.0]
    np.testing.assert_allclose(steer.targets(prepared, {}, seen, t)[0], expected, atol=1e-12)
    assert not np.allclose(got, expected)


def test_global_inputs_are_poses_in_the_heading_frame_and_the_cores_motion():
    """A body turned by ψ about z sees its hinges where an unturned one does; the broadcast is
    its velocity in the heading frame, its angular velocity, cos ψ and sin ψ."""
    layout = hinge_layout(build_model(standard_body("spider")))
    controller = make_controller("global")
    assert controller.num_params == 35 + 8 + 1 + 48
    params = np.random.default_rng(7).uniform(-0.5, 0.5, (1, controller.num_params))
    p = params[0]
    w, u, b, amp, omega, phase = p[:35], p[35:43], p[43], p[44:60], p[60:76], p[76:92]
    psi, centre, t = 0.7, np.array([0.3, -0.2, 0.05]), 4
    turn = np.array([[np.cos(psi), -np.sin(psi), 0], [np.sin(psi), np.cos(psi), 0], [0, 0, 1]])
    hinges = np.zeros((1, 8, 7))
    hinges[0, :, :3] = centre + layout.position @ turn.T
    hinges[0, :, 3:] = [0, 0, np.sin(psi / 2), np.cos(psi / 2)]  # each hinge body turned as the core
    core = np.array([[*centre, 0, 0, np.sin(psi / 2), np.cos(psi / 2)]])
    velocity = np.array([[0.2 * np.cos(psi), 0.2 * np.sin(psi), 0.01, 0.1, 0.2, 0.3]])
    prepared, state = controller.prepare(params, layout, 10)
    got, _ = controller.targets(prepared, state, Observation(hinges, core, velocity), t)
    broadcast = np.array([0.2, 0.0, 0.01, 0.1, 0.2, 0.3, np.cos(psi), np.sin(psi)])
    fourier = sum(amp[i] * np.sin(omega[i] * t + phase[i]) for i in range(16))
    own = np.concatenate([layout.position, np.tile([0, 0, 0, 1.0], (8, 1))], axis=1)  # unturned, at the core
    for j, row in enumerate(layout.neighbours(4)):
        x = np.concatenate([own[j]] + [own[n] for n in row])
        expected = w @ x + u @ broadcast + b + fourier
        assert got[0, j] == pytest.approx(np.clip(expected, -HINGE_RANGE, HINGE_RANGE), abs=1e-9)


def test_urma_describes_each_hinge_in_the_cores_frame_over_the_bodys_size():
    """A hinge on each face of the core (canonical order front, right, back, left), the back one
    turned 90° about its own x: each reads its face's direction at |p|/ρ = 1, and its joint axis,
    a hinge's y, turned by its face's yaw ψ to (-sin ψ, cos ψ, 0), or upright for the turned one.
    Behind a chain the farthest hinge sets ρ; the same tree at another size reads the same."""
    from decloco.controllers.urma import body_size, description

    faces = layout_of({"type": "core", "children": {"left": {"type": "hinge"}, "front": {"type": "hinge"},
                                                     "right": {"type": "hinge"},
                                                     "back": {"type": "hinge", "rotation_deg": 90}}})
    np.testing.assert_allclose(description(faces), [[1, 0, 0, 0, 1, 0], [0, -1, 0, 1, 0, 0], [-1, 0, 0, 0, 0, 1],
                                                    [0, 1, 0, -1, 0, 0]], atol=1e-12)
    chain = layout_of({"type": "core", "children": {
        "left": {"type": "hinge", "children": {"attachment": {"type": "brick"}}},
        "front": {"type": "hinge", "children": {"attachment": {"type": "hinge"}}}}})
    d = description(chain)
    distances = np.linalg.norm(chain.position, axis=1)
    assert body_size(chain) == pytest.approx(distances.max()) and d[:, :3].max() <= 1.0 + 1e-12
    np.testing.assert_allclose(np.linalg.norm(d[:, :3], axis=1), distances / distances.max(), atol=1e-12)
    outer = int(np.argmax(chain.position[:, 0]))
    np.testing.assert_allclose(d[outer, :3], [1.0, 0.0, 0.0], atol=1e-12)  # the outer front hinge is the farthest
    scaled = dataclasses.replace(chain, position=chain.position * 2.5)
    np.testing.assert_allclose(description(scaled), d, atol=1e-12)


def test_urma_reads_the_cores_state_in_the_cores_own_frame():
    """Gravity and the linear velocity turned into the core's frame, by scipy's rotation as the
    reference: a core pitched nose-down by 90° feels gravity along its own +x; one turned by ψ about
    z moving along the world's +x moves along its own (cos ψ, -sin ψ); the angular velocity is
    the free joint's, already in the core's frame."""
    from scipy.spatial.transform import Rotation

    from decloco.controllers.urma import body_frame

    rng = np.random.default_rng(2)
    quaternions = Rotation.random(5, random_state=3).as_quat()  # [x, y, z, w]
    core = np.concatenate([rng.uniform(-1, 1, (5, 3)), quaternions], axis=1)
    velocity = rng.uniform(-1, 1, (5, 6))
    got = body_frame(core, velocity)
    inverse = Rotation.from_quat(quaternions).inv()
    np.testing.assert_allclose(got[:, 0:3], inverse.apply(velocity[:, :3]), atol=1e-12)
    np.testing.assert_allclose(got[:, 3:6], velocity[:, 3:], atol=0)
    np.testing.assert_allclose(got[:, 6:9], inverse.apply(np.array([0.0, 0.0, -1.0])), atol=1e-12)
    pitched = np.array([[0, 0, 0, *Rotation.from_euler("y", 90, degrees=True).as_quat()]])
    np.testing.assert_allclose(body_frame(pitched, np.zeros((1, 6)))[0, 6:], [1.0, 0.0, 0.0], atol=1e-12)
    psi = 0.8
    turned = np.array([[0, 0, 0, 0, 0, np.sin(psi / 2), np.cos(psi / 2)]])
    moving = np.array([[1.0, 0, 0, 0, 0, 0]])
    np.testing.assert_allclose(body_frame(turned, moving)[0, :3], [np.cos(psi), -np.sin(psi), 0.0], atol=1e-12)


def test_urma_targets_equal_a_hand_computation():
    from scipy.spatial.transform import Rotation

    from decloco.controllers.urma import body_size, description

    layout = hinge_layout(build_model(standard_body("gecko")))
    controller = make_controller("urma")
    assert controller.num_params == 35 + 63 + 1 + 48 + 96 + 96 == 339
    params = np.random.default_rng(11).uniform(-0.5, 0.5, (2, controller.num_params))
    seen = observation(2, 6, seed=8)
    seen.core[:, 3:] = Rotation.random(2, random_state=1).as_quat()
    seen.hinges[..., 3:] /= np.linalg.norm(seen.hinges[..., 3:], axis=-1, keepdims=True)  # unit, as scipy reads them
    t = 3
    prepared, state = controller.prepare(params, layout, 10)
    got, after = controller.targets(prepared, state, seen, t)
    assert after == {}
    d, rho = description(layout), body_size(layout)
    for e in range(2):
        p = params[e]
        w, u, b = p[:35], p[35:98].reshape(7, 9), p[98]
        amp, omega, phase = p[99:115], p[115:131], p[131:147]
        k, m = p[147:243].reshape(16, 6), p[243:339].reshape(16, 6)
        core = Rotation.from_quat(seen.core[e, 3:])
        g = np.concatenate([core.inv().apply(seen.core_velocity[e, :3]), seen.core_velocity[e, 3:] / 10,
                            core.inv().apply([0.0, 0.0, -1.0])])  # the angular velocity in units of 10 rad/s
        psi = np.arctan2(*core.apply([1.0, 0.0, 0.0])[[1, 0]])  # the heading: the core's x axis in the plane
        heading = Rotation.from_euler("z", psi)
        local = np.concatenate([heading.inv().apply(seen.hinges[e, :, :3] - seen.core[e, :3]) / rho,
                                (heading.inv() * Rotation.from_quat(seen.hinges[e, :, 3:])).as_quat(canonical=False)],
                               axis=1)
        for j, row in enumerate(layout.neighbours(4)):
            fourier = sum(amp[i] * (1 + m[i] @ d[j]) * np.sin(omega[i] * t + phase[i] + k[i] @ d[j]) for i in range(16))
            x = np.concatenate([local[j]] + [local[n] for n in row])
            expected = w @ x + np.concatenate([[1.0], d[j]]) @ u @ g + b + fourier
            assert got[e, j] == pytest.approx(np.clip(expected, -HINGE_RANGE, HINGE_RANGE), abs=1e-9)


# --- the registry is the one place a kind is added --------------------------------------------------


@dataclasses.dataclass(frozen=True)
class Toy(SCN):
    """A kind of one's own with body features and state: the SCN plus a bias per hinge depth and
    a counter of control steps carried in its state."""

    def parameter_slices(self):
        slices = super().parameter_slices()
        end = max(part.stop for part in slices.values())
        return {**slices, "depth": slice(end, end + 1)}

    def prepare(self, params, layout, num_controls):
        prepared, _ = super().prepare(params, layout, num_controls)
        extra = self.split(params)["depth"] * layout.depth[None, :] * 0.01  # (E, H)
        return {**prepared, "extra": extra}, {"steps": np.zeros(len(params))}

    def targets(self, prepared, state, observation, t, xp=np):
        assert float(state["steps"][0]) == t  # the state came back from the previous step
        raw, _ = super().targets(prepared, {}, observation, t, xp)
        return xp.clip(raw + prepared["extra"], -HINGE_RANGE, HINGE_RANGE), {"steps": state["steps"] + 1}


@pytest.fixture
def toy_kind():
    register(ControllerKind("toy", "#000000", Toy, adds="a bias per tree depth (a test's kind)"))
    yield CONTROLLERS["toy"]
    unregister("toy")


def test_a_kind_registered_at_run_time_trains_resumes_and_evaluates(tmp_path, run_cli, toy_kind):
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    assert run_cli("train", "--preset", "smoke", "--controller", "toy", "--out", str(whole))[0] == 0
    assert run_cli("train", "--preset", "smoke", "--controller", "toy", "--generations", "1",
                   "--out", str(resumed))[0] == 0
    code, _, stderr = run_cli("train", "--resume", str(resumed), "--generations", "2")
    assert code == 0, stderr
    def rows(run):
        return [line.split(",")[:-2] for line in (run / "generations.csv").read_text().splitlines()]
    assert rows(whole) == rows(resumed)
    controller, params, metadata = read_params(whole / "best.json")
    assert isinstance(controller, Toy) and params.size == 85 and metadata["config"]["run"]["controller"] == "toy"
    code, stdout, stderr = run_cli("evaluate", str(whole / "best.json"), "--bodies", "spider", "--repeats", "2",
                                   "--json")
    assert code == 0, stderr
    assert json.loads(stdout)["controller"] == "toy"


def test_unknown_kinds_are_refused_with_the_registry_named():
    code = subprocess.run([sys.executable, "-m", "decloco", "train", "--controller", "nosuch"],
                          capture_output=True, text=True)
    assert code.returncode == 2 and "nosuch" in code.stderr
    assert all(name in code.stderr for name in controller_names())


def test_python_dash_m_decloco_is_the_command_line():
    done = subprocess.run([sys.executable, "-m", "decloco", "--help"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "train" in done.stdout and "evaluate" in done.stdout


def test_the_controllers_table_lists_every_kind_and_nothing_else():
    """The manual's controllers table (docs/controllers.md) has one row per registered kind with
    its parameter count, and each place in README.md and docs/ that lists the names lists exactly
    the registry's."""
    page = (ROOT / "docs" / "controllers.md").read_text()
    table = [line for line in page.splitlines() if line.startswith("| `") and "parameters" not in line]
    rows = {line.split("`")[1]: line for line in table if line.split("`")[1] in CONTROLLERS or "|" in line}
    for name in controller_names():
        assert name in rows, f"docs/controllers.md's controllers table has no row for {name}"
        assert f"| {make_controller(name).num_params} |" in rows[name]
    listed = "|".join(controller_names())
    assert (ROOT / "docs" / "cli.md").read_text().count(listed) >= 1
    for path in [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]:
        for line in path.read_text().splitlines():
            if "decloco|scn0" in line:
                assert listed in line, f"{path.relative_to(ROOT)} lists controllers by hand: {line.strip()}"
    row = next(line for line in (ROOT / "docs" / "run-directory.md").read_text().splitlines()
               if line.startswith("| run | `controller` |"))
    assert all(f"`{name}`" in row for name in controller_names()), "docs/run-directory.md misses a kind"
