"""Batched closed-loop simulation: many episodes at the speed of MuJoCo's C rollout.

A body's episodes are split into one lane per thread. In each lane, all its episodes advance
together one control period at a time: MuJoCo's ``Rollout`` steps every episode of the lane 17
physics steps on the lane's thread (the C rollout releases the GIL), then one vectorised
controller call computes every target of every hinge of every episode of the lane from the live
sensor readings. Nothing in the loop is per episode or per hinge. Lanes meet only when a run
ends, not at every control period: one lane's Python work overlaps the others' physics, and no
thread waits for the slowest episode of each period (benchmarks/RESULTS.md, section 1).

The C rollout takes a solver warmstart in but does not hand the final one back. Starting each
control period cold costs about 7 % (the constraint solver needs more iterations), so the
engine passes the acceleration over the period's last step, (qvel_T - qvel_{T-1}) / dt, read
from the states the rollout returns: the chunked loop then runs as fast as one open-loop
rollout. An episode's result depends only on (body, parameters, config), whatever the thread
count, batch size or order; a plain ``mj_step`` loop that sets ``qacc_warmstart`` the same way
at each control step gives the same bits (tests/test_engine.py).
"""

from __future__ import annotations

import math
import os
import threading
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor, wait
from dataclasses import dataclass, replace
from typing import Protocol

import mujoco
import numpy as np
from mujoco import rollout

from decloco.bodies.geometry import HINGE_RANGE
from decloco.bodies.layout import hinge_layout
from decloco.bodies.mjcf import (CORE_SENSOR_SIZE, HINGE_SENSOR_SIZE, LINE_SEARCH_ITERATIONS, SOLVER_ITERATIONS,
                                 TIMESTEP, RobotModel, compiled_physics)
from decloco.controllers.networks import STATE_SIZE, Controller, Observation, yaw_of

WARP_DEVICES = ("cuda", "cpu")  # MuJoCo Warp's devices: the first GPU, or its CPU device for tests
FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS.value
CTRL = mujoco.mjtState.mjSTATE_CTRL.value


# The settings that make the physics (SimulationConfig's fields of those names): the judge may
# name each (evolution.config.JudgeConfig), and ``paper_physics`` resets them all.
PHYSICS = ("integrator", "timestep", "iterations", "ls_iterations", "cone", "collisions")


@dataclass(frozen=True)
class SimulationConfig:
    """Episode length and control period (docs/model.md), the servo torque limit
    switch, the σ (rad) of training's micro-perturbed episodes (0: the paper's deterministic
    episodes; ``simulation.perturbation``; the engine itself takes the draws as target noise),
    and the physics: integrator and timestep (RK4 at 1 ms, the paper's), the constraint
    solver's iterations and line-search iterations, the friction cone and which contacts are
    looked for (MuJoCo's defaults, the paper's; cheaper ones are search physics, benchmarks/RESULTS.md
    section 9). control_period counts physics steps."""

    seconds: float = 6.0
    control_period: int = 17
    torque_limited: bool = True
    perturbation: float = 0.0
    integrator: str = "rk4"
    timestep: float = TIMESTEP
    backend: str = "mujoco"  # mujoco (the C engine) | warp (MuJoCo Warp; simulation.factory)
    warp_device: str = "cuda"  # with backend warp: cuda (the first GPU) | cpu (Warp's CPU device)
    iterations: int = SOLVER_ITERATIONS
    ls_iterations: int = LINE_SEARCH_ITERATIONS
    cone: str = "pyramidal"  # pyramidal | elliptic (bodies.mjcf.CONES)
    collisions: str = "all"  # all | floor: only module-floor contacts (bodies.mjcf.COLLISIONS)

    @property
    def steps(self) -> int:
        """Physics steps in an episode."""
        return round(self.seconds / self.timestep)

    def model_options(self) -> dict:
        """What ``build_model`` needs to compile a body for these episodes."""
        return {"torque_limited": self.torque_limited, **{name: getattr(self, name) for name in PHYSICS}}

    @property
    def physics(self) -> str:
        """The physics in words, as every reported number names it: "rk4, 1 ms" (", warp" on Warp),
        with each solver setting that is not MuJoCo's default ("implicitfast, 1 ms, 10 iterations")."""
        words = [self.integrator, f"{self.timestep * 1000:g} ms"]
        if self.iterations != SOLVER_ITERATIONS:
            words.append(f"{self.iterations} iterations")
        if self.ls_iterations != LINE_SEARCH_ITERATIONS:
            words.append(f"{self.ls_iterations} line-search iterations")
        if self.cone != "pyramidal":
            words.append(f"{self.cone} cone")
        if self.collisions != "all":
            words.append(f"{self.collisions} contacts only")
        return ", ".join(words + (["warp"] if self.backend == "warp" else []))

    @property
    def control_seconds(self) -> float:
        """The real time between two control steps (s): control_period physics steps of timestep."""
        return self.control_period * self.timestep

    def paper_physics(self) -> SimulationConfig:
        """These episodes on the paper's physics (every ``PHYSICS`` setting at its default: RK4 at
        1 ms, MuJoCo's solver, every contact), with the same control period in seconds."""
        paper = SimulationConfig()
        return replace(self, **{name: getattr(paper, name) for name in PHYSICS},
                       control_period=round(self.control_seconds / paper.timestep))

    @property
    def num_controls(self) -> int:
        """Control steps in an episode (6 s: 353; the last holds for the 16 steps left)."""
        return math.ceil(self.steps / self.control_period)


@dataclass
class BodyEpisodes:
    """What one body's episodes produced: all that fitness and reporting need.

    targets: (episodes x num_controls x hinges) clipped targets sent at each control step.
    core_start, core_end: (episodes x 3) core position at t = 0 and at the end.
    diverged: (episodes,) True where the state went non-finite or MuJoCo reset it.
    states: (episodes x num_controls + 1 x nstate) full physics state at each control step
        and at the end, only when asked for (video, tests).
    heading_start, heading_end: (episodes,) the core's heading (rad) at t = 0 and at the end:
        the yaw of its x axis in the world's plane (``core_heading``); the start's at the end
        where the episode diverged.
    """

    body_name: str
    targets: np.ndarray
    core_start: np.ndarray
    core_end: np.ndarray
    diverged: np.ndarray
    states: np.ndarray | None = None
    heading_start: np.ndarray | None = None
    heading_end: np.ndarray | None = None

    @property
    def displacement_x(self) -> np.ndarray:
        return self.core_end[:, 0] - self.core_start[:, 0]

    @property
    def displacement_y(self) -> np.ndarray:
        return self.core_end[:, 1] - self.core_start[:, 1]

    @property
    def net_turn(self) -> np.ndarray:
        """(episodes,) how far the core turned about the vertical over the episode (rad, in
        (-π, π], counter-clockwise positive): its end heading less its start heading."""
        turn = self.heading_end - self.heading_start
        return turn - 2.0 * np.pi * np.ceil((turn - np.pi) / (2.0 * np.pi))


def core_heading(quaternion: np.ndarray) -> np.ndarray:
    """(episodes,) the heading (rad) of cores whose quaternions (episodes x 4) are MuJoCo's
    [w, x, y, z]: the yaw of the core's x axis in the world's plane."""
    return yaw_of(quaternion[:, 1], quaternion[:, 2], quaternion[:, 3], quaternion[:, 0])


def _at_period(controller, config: SimulationConfig):
    """The controller for ``config``'s control steps: its ``at_period(config.control_seconds)`` (a
    kind that integrates over the real time between calls, ``cpg-exact``, learns it so) where it
    has one; the rest of the protocol (``prepare``, ``targets``) needs no such method, so a
    controller without it (a test's stand-in, the bench's sine gait) is used as it is."""
    at_period = getattr(controller, "at_period", None)
    return at_period(config.control_seconds) if at_period is not None else controller


def check_compiled(robots: Sequence[RobotModel], config: SimulationConfig) -> None:
    """ValueError unless every robot was compiled with ``config``'s physics (its integrator,
    timestep and solver settings): an engine never steps other physics than its episodes name."""
    for robot in robots:
        compiled = compiled_physics(robot.model)
        for name in PHYSICS:
            if compiled[name] != getattr(config, name):
                raise ValueError(f"{robot.body.name} was compiled with {name} {compiled[name]}, "
                                 f"the episodes need {getattr(config, name)}")


def default_threads() -> int:
    """The machine's cores available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


class EpisodeEngine(Protocol):
    """What fitness, training and reporting need of an engine, whatever its backend."""

    robots: list[RobotModel]

    def run(self, controller: Controller, params: np.ndarray, *, record_states: bool = False,
            initial_states: Sequence[np.ndarray] | None = None,
            target_noise: Sequence[np.ndarray] | None = None,
            bodies: Sequence[str] | None = None) -> list[BodyEpisodes]: ...

    def close(self) -> None: ...

    def __enter__(self) -> "EpisodeEngine": ...

    def __exit__(self, *exc) -> None: ...


class Engine:
    """Runs batches of closed-loop episodes on a fixed set of robot models (MuJoCo's C rollout).

    Use as a context manager (it owns its lanes' threads)::

        with Engine(robots, threads=2) as engine:
            results = engine.run(controller, params)   # one BodyEpisodes per robot
    """

    def __init__(self, robots: Sequence[RobotModel], *, config: SimulationConfig = SimulationConfig(),
                 threads: int | None = None):
        self.robots = list(robots)
        self.config = config
        self.threads = default_threads() if threads is None else int(threads)
        if self.threads < 1:
            raise ValueError(f"threads must be at least 1, got {threads}")
        check_compiled(self.robots, config)
        # One single-threaded rollout (nthread=0: it steps on the calling thread) and one MjData
        # per body for each lane; lane 0 runs on the caller's thread, the others on the executor's.
        self._rollouts = [rollout.Rollout(nthread=0) for _ in range(self.threads)]
        self._datas = [[mujoco.MjData(r.model) for r in self.robots] for _ in range(self.threads)]
        self._lanes = ThreadPoolExecutor(max(self.threads - 1, 1), thread_name_prefix="decloco-lane")
        self._stop = threading.Event()  # set: every lane stops at its next control period
        self._closed = False
        self._initial = [_initial_readings(r) for r in self.robots]
        self.layouts = [hinge_layout(r) for r in self.robots]  # what a controller may know of each body

    def __enter__(self) -> "Engine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        self._lanes.shutdown()
        for lane_rollout in self._rollouts:
            lane_rollout.close()

    def run(self, controller: Controller, params: np.ndarray, *, record_states: bool = False,
            initial_states: Sequence[np.ndarray] | None = None,
            target_noise: Sequence[np.ndarray] | None = None,
            bodies: Sequence[str] | None = None) -> list[BodyEpisodes]:
        """Simulate every row of ``params`` (episodes x controller.num_params) on every robot.

        bodies: names of the robots to run, in this order (default: all, in the engine's order);
        the options below then follow that order.
        initial_states: per robot, (episodes x nstate) start states instead of rest (e.g. a yaw).
        target_noise: per robot, (episodes x num_controls x hinges) added to targets before clipping.
        ValueError for arrays of the wrong shape or a closed engine, before anything runs (the C
        rollout is called without its own checks).
        """
        if self._closed:
            raise ValueError("the engine is closed")
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        if params.ndim != 2 or params.shape[1] != controller.num_params:
            raise ValueError(f"params must be (episodes x {controller.num_params}), got {params.shape}")
        indices = self._indices(bodies)
        episodes, controls = len(params), self.config.num_controls
        for label, arrays, shape in (
            ("initial_states", initial_states, lambda robot: (episodes, self._initial[robot][0].size)),
            ("target_noise", target_noise, lambda robot: (episodes, controls, self.robots[robot].num_hinges)),
        ):
            if arrays is None:
                continue
            if len(arrays) != len(indices):
                raise ValueError(f"{label} needs one array per robot run ({len(indices)}), got {len(arrays)}")
            for array, robot in zip(arrays, indices):
                if np.shape(array) != shape(robot):
                    raise ValueError(f"{label} for {self.robots[robot].body.name} must be {shape(robot)}, "
                                     f"got {np.shape(array)}")
        # Contiguous rows per lane: slices, so params, start states and noise are views, not copies.
        split = np.array_split(np.arange(episodes), self.threads)
        lanes = [slice(rows[0], rows[-1] + 1) for rows in split if rows.size]

        def run_lane(lane_number: int) -> list[BodyEpisodes]:
            """Lane ``lane_number``'s episodes of every body, in the order of ``indices``."""
            rows = lanes[lane_number]
            return [
                self._run_lane(
                    lane_number, index, controller, params[rows], record_states,
                    None if initial_states is None else np.asarray(initial_states[position])[rows],
                    None if target_noise is None else np.asarray(target_noise[position])[rows],
                )
                for position, index in enumerate(indices)
            ]

        # Lane 0 runs on the calling thread, so Ctrl-C reaches it between two control periods.
        futures = [self._lanes.submit(run_lane, lane_number) for lane_number in range(1, len(lanes))]
        try:
            by_lane = [run_lane(0)] + [future.result() for future in futures]
        except BaseException:  # a lane failed, or Ctrl-C: stop the others now, not after the run
            self._stop.set()
            wait(futures)
            self._stop.clear()
            raise
        return [_joined([lane[position] for lane in by_lane]) for position in range(len(indices))]

    def _indices(self, bodies: Sequence[str] | None) -> list[int]:
        """Positions in ``robots`` of the named bodies (all robots for None)."""
        if bodies is None:
            return list(range(len(self.robots)))
        names = [robot.body.name for robot in self.robots]
        missing = [name for name in bodies if name not in names]
        if missing:
            raise ValueError(f"the engine has no robot {missing[0]!r} (it has {', '.join(names)})")
        return [names.index(name) for name in bodies]

    def _run_lane(self, lane_number, index, controller, params, record_states, start, noise) -> BodyEpisodes:
        """One lane's episodes (a row of ``params`` each) on robot ``index``, on that lane's rollout and MjData."""
        robot = self.robots[index]
        model, datas, pool = robot.model, [self._datas[lane_number][index]], self._rollouts[lane_number]
        rest_state, rest_sensors = self._initial[index]
        config = self.config
        hinges, period, controls = robot.num_hinges, config.control_period, config.num_controls
        episodes = len(params)
        controller = _at_period(controller, config)
        prepared, memory = controller.prepare(params, self.layouts[index], controls)

        state = np.tile(rest_state, (episodes, 1)) if start is None else np.array(start, dtype=np.float64)
        sensors = np.tile(rest_sensors, (episodes, 1)) if start is None else _sensors_at(model, state)
        core_start = state[:, 1:4].copy()  # state = [time, qpos (free joint x y z first), ...]
        heading_start = core_heading(state[:, 4:8])
        models = [model] * episodes
        warmstart = np.zeros((episodes, model.nv))
        qvel = slice(1 + model.nq, 1 + model.nq + model.nv)  # state = [time, qpos, qvel, ...]
        dt = model.opt.timestep
        buffers: dict[int, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        # core_velocity is a view of the state's free-joint velocity: it follows the state in place
        observation = Observation(np.empty((episodes, hinges, STATE_SIZE)), np.empty((episodes, STATE_SIZE)),
                                  state[:, qvel.start : qvel.start + 6])
        targets = np.empty((episodes, controls, hinges))
        diverged = np.zeros(episodes, dtype=bool)
        states = np.empty((episodes, controls + 1, state.shape[1])) if record_states else None

        done = 0
        for step in range(controls):
            if self._stop.is_set():
                raise _LaneStopped
            nstep = min(period, config.steps - done)
            if nstep not in buffers:
                buffers[nstep] = (
                    np.empty((episodes, nstep, model.nu)),
                    np.empty((episodes, nstep, state.shape[1])),
                    np.empty((episodes, nstep, model.nsensordata)),
                )
            control, state_out, sensor_out = buffers[nstep]
            _observe(sensors, state, core_start, observation)
            action, memory = controller.targets(prepared, memory, observation, step)
            if noise is not None:
                action = np.clip(action + noise[:, step], -HINGE_RANGE, HINGE_RANGE)
            bad = ~np.isfinite(action).all(axis=1)
            if bad.any():
                diverged |= bad
                action[bad] = 0.0
            targets[:, step] = action
            control[:] = action[:, None, :]
            if states is not None:
                states[:, step] = state
            pool.rollout(
                models, datas, state, control, skip_checks=True, nstep=nstep, control_spec=CTRL,
                initial_warmstart=warmstart, state=state_out, sensordata=sensor_out,
            )
            done += nstep
            previous_qvel = state_out[:, -2, qvel] if nstep > 1 else state[:, qvel]
            np.subtract(state_out[:, -1, qvel], previous_qvel, out=warmstart)
            warmstart /= dt
            np.copyto(state, state_out[:, -1])
            sensors = sensor_out[:, -1]
            # MuJoCo resets an episode whose acceleration blew up (its clock restarts at 0).
            broken = ~np.isfinite(state).all(axis=1) | (np.abs(state[:, 0] - done * dt) > dt / 2)
            if broken.any():
                diverged |= broken
                state[broken] = rest_state
                warmstart[broken] = 0.0
                sensors = sensors.copy()
                sensors[broken] = rest_sensors
        if states is not None:
            states[:, controls] = state
        core_end = state[:, 1:4].copy()
        core_end[diverged] = core_start[diverged]
        heading_end = core_heading(state[:, 4:8])  # qpos: the core's x y z, then its quaternion w x y z
        heading_end[diverged] = heading_start[diverged]
        return BodyEpisodes(robot.body.name, targets, core_start, core_end, diverged, states, heading_start,
                            heading_end)


class _LaneStopped(Exception):
    """A lane left its run because another lane failed or the run was interrupted."""


def _joined(parts: list[BodyEpisodes]) -> BodyEpisodes:
    """One body's lanes as one BodyEpisodes, episodes in their original order."""
    if len(parts) == 1:
        return parts[0]
    states = None if parts[0].states is None else np.concatenate([p.states for p in parts])
    arrays = {name: np.concatenate([getattr(p, name) for p in parts])
              for name in ("targets", "core_start", "core_end", "diverged", "heading_start", "heading_end")}
    return BodyEpisodes(parts[0].body_name, states=states, **arrays)


def _initial_readings(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(rest state, sensor readings at rest) of a robot."""
    state = robot.initial_state()
    return state, _sensors_at(robot.model, state[None])[0]


def _sensors_at(model: mujoco.MjModel, states: np.ndarray) -> np.ndarray:
    """(episodes x nsensordata) readings at the given full physics states (outside the hot loop)."""
    data = mujoco.MjData(model)
    readings = np.empty((len(states), model.nsensordata))
    for row, state in enumerate(states):
        mujoco.mj_setState(model, data, state, FULLPHYSICS)
        mujoco.mj_forward(model, data)
        readings[row] = data.sensordata
    return readings


def _observe(sensors: np.ndarray, state: np.ndarray, core_start: np.ndarray, out: Observation) -> None:
    """Fill ``out`` (``Observation``) from the readings and the state (episodes x nstate):
    each moved body's position relative to its episode's core start (episodes x 3) and its
    quaternion in the paper's [x, y, z, w] order, and the core's the same way (its velocity is a
    view of ``state``, so nothing is copied for it).

    Sensor readings from a rollout step are computed at the start of that step (as in any
    ``mj_step`` loop that reads ``sensordata``), so a control step sees the pose of 1 ms before;
    the core's position is read so too (the same instant as the hinges'), its quaternion and
    velocity, which no sensor reads, from the state at the control step.
    """
    hinges_out, core_out = out.hinges, out.core
    episodes, hinges = hinges_out.shape[:2]
    raw = sensors[:, CORE_SENSOR_SIZE:].reshape(episodes, hinges, HINGE_SENSOR_SIZE)
    np.subtract(raw[..., 0:3], core_start[:, None, :], out=hinges_out[..., 0:3])
    hinges_out[..., 3:6] = raw[..., 4:7]
    hinges_out[..., 6] = raw[..., 3]
    np.subtract(sensors[:, 0:3], core_start, out=core_out[:, 0:3])
    core_out[:, 3:6] = state[:, 5:8]  # state = [time, x, y, z, qw, qx, qy, qz, ...]
    core_out[:, 6] = state[:, 4]
