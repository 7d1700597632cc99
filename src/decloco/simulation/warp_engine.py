"""The engine on MuJoCo Warp: every episode of a body as one world of a batched Warp model.

Same interface and the same episode as ``Engine`` (see engine.py): control every
``control_period`` physics steps from step 0, each hinge fed its own and its neighbours'
``xbody`` poses relative to the core's start (quaternion in [x, y, z, w] order), targets
(plus optional noise) clipped to ±HINGE_RANGE and held for the period, a world whose state
goes non-finite or past MuJoCo's 1e10 (or whose constraint rows overflow) reset to rest and
marked diverged. The physics is MuJoCo Warp's: float32 and
its own contact and solver kernels, so trajectories agree with the C engine only for the
first control periods; over 6 s only their distributions can agree (benchmarks/RESULTS.md).

Everything in the control loop stays on the device: the observation, the controller (torch
on the same device, sharing Warp's memory without copies) and the divergence check. The host
reads the targets and the core's end once per episode, for the fitness. The physics steps
of one control period are replayed from one captured graph (a CUDA graph on a GPU). A
controller kind runs on the device when its class says ``on_device`` (its ``targets`` is
written for numpy and torch alike, networks.py); any other, such as the bench's sine gait,
runs its numpy ``targets`` on the host, and the engine says so once per kind
(``HostControllerWarning``, ``placement``), never silently.

MuJoCo Warp is an optional install (``pip install 'decloco[warp]'``); this module imports
without it and says so in one line when the engine is made.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Sequence

import numpy as np
import torch

from decloco.bodies.geometry import HINGE_RANGE
from decloco.bodies.mjcf import CORE_SENSOR_SIZE, HINGE_SENSOR_SIZE, RobotModel
from decloco.bodies.layout import hinge_layout
from decloco.controllers.networks import Controller, Observation
from decloco.errors import UserError
from decloco.simulation.engine import (WARP_DEVICES, BodyEpisodes, SimulationConfig, _at_period, check_compiled,
                                      core_heading)

DEVICES = WARP_DEVICES
# MuJoCo resets a state whose entries pass this (mjMAXVAL); Warp does not, so we check.
MAX_VALUE = 1e10
CONTACTS_PER_GEOM = 4  # a box resting on the floor touches it at up to 4 corners


def _import_warp():
    """(warp, mujoco_warp), or one line saying how to install them."""
    try:
        import mujoco_warp
        import warp
    except ImportError as error:
        raise UserError(
            f"the warp backend needs MuJoCo Warp ({error.name} is not installed): "
            "pip install 'decloco[warp]'"
        ) from None
    warp.config.log_level = warp.LOG_WARNING  # no line per compiled kernel module
    return warp, mujoco_warp


class WarpEngine:
    """Runs batches of closed-loop episodes on MuJoCo Warp, one batched model per robot.

    ``device`` is ``"cuda"`` (the first GPU, the point of this backend) or ``"cpu"`` (Warp's
    CPU device: the same kernels compiled for the host, one core, for tests). ``threads`` is
    accepted for the same signature as ``Engine`` and unused: Warp runs its CPU kernels on
    one thread. ``deterministic`` (default) makes a GPU give the same bits run after run
    (MuJoCo Warp sorts contacts and constraint rows and orders its atomic sums); without it a
    GPU may be faster (benchmarks/gpu.sh measures it) and differs in the last bits between
    runs. The first run on a device compiles Warp's kernels (about 35 s on the CPU device,
    cached on disk afterwards)::

        with WarpEngine(robots, config=config, device="cuda") as engine:
            results = engine.run(controller, params)   # one BodyEpisodes per robot
    """

    def __init__(self, robots: Sequence[RobotModel], *, config: SimulationConfig = SimulationConfig(),
                 threads: int | None = None, device: str = "cuda", deterministic: bool = True):
        self._wp, self._mjw = _import_warp()
        if device not in DEVICES:
            raise UserError(f"warp device must be one of {', '.join(DEVICES)}, got {device!r}")
        self._wp.init()
        if device == "cuda" and not self._wp.is_cuda_available():
            raise UserError("the warp backend was asked for a GPU but Warp sees no CUDA device (use device 'cpu' "
                            "for Warp's slow CPU device, or the mujoco backend)")
        if device == "cuda" and not torch.cuda.is_available():
            raise UserError(f"the warp backend on a GPU needs a CUDA build of torch, this one is {torch.__version__}")
        self.robots = list(robots)
        check_compiled(self.robots, config)
        self.config = config
        self.threads = threads
        self.deterministic = deterministic
        self.device = self._wp.get_device("cuda:0" if device == "cuda" else "cpu")
        self._torch_device = self._wp.device_to_torch(self.device)
        self._bodies = [_WarpBody(self, robot) for robot in self.robots]
        self._told: set[type] = set()  # kinds whose host fallback was announced

    def __enter__(self) -> "WarpEngine":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Free the device memory of every body's batch."""
        self._bodies = []

    def run(self, controller: Controller, params: np.ndarray, *, record_states: bool = False,
            initial_states: Sequence[np.ndarray] | None = None,
            target_noise: Sequence[np.ndarray] | None = None,
            bodies: Sequence[str] | None = None) -> list[BodyEpisodes]:
        """Simulate every row of ``params`` (episodes x controller.num_params) on every robot.

        bodies: names of the robots to run, in this order (default: all); the options follow it.
        initial_states: per robot, (episodes x nstate) start states instead of rest.
        target_noise: per robot, (episodes x num_controls x hinges) added to targets before clipping.
        """
        if not self._bodies and self.robots:
            raise ValueError("the engine is closed")
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        if params.ndim != 2 or params.shape[1] != controller.num_params:
            raise ValueError(f"params must be (episodes x {controller.num_params}), got {params.shape}")
        names = [robot.body.name for robot in self.robots]
        if bodies is not None and any(name not in names for name in bodies):
            missing = next(name for name in bodies if name not in names)
            raise ValueError(f"the engine has no robot {missing!r} (it has {', '.join(names)})")
        chosen = [self._bodies[names.index(name)] for name in bodies] if bodies is not None else self._bodies
        for label, arrays in (("initial_states", initial_states), ("target_noise", target_noise)):
            if arrays is not None and len(arrays) != len(chosen):
                raise ValueError(f"{label} needs one array per robot run ({len(chosen)}), got {len(arrays)}")
        if not controller.on_device and type(controller) not in self._told:
            self._told.add(type(controller))
            warnings.warn(placement(controller), HostControllerWarning, stacklevel=2)
        with self._wp.ScopedDevice(self.device), self._on_stream():
            return [
                body.run(
                    controller, params, record_states,
                    None if initial_states is None else initial_states[index],
                    None if target_noise is None else target_noise[index],
                )
                for index, body in enumerate(chosen)
            ]

    def _on_stream(self):
        """Make torch work on Warp's stream, so both see each other's results in order."""
        if not self.device.is_cuda:
            return contextlib.nullcontext()
        return torch.cuda.stream(self._wp.stream_to_torch(self._wp.get_stream(self.device)))


class HostControllerWarning(UserWarning):
    """A controller kind without a device implementation runs its targets on the host."""


def placement(controller) -> str:
    """Where the Warp engine computes ``controller``'s targets, in one line."""
    if controller.on_device:
        return f"{controller.name}: targets on the device (torch, float32)"
    return (f"{controller.name}: no device implementation (on_device is False), so its targets run on the host "
            "with a copy each way per control step")


def _policy(controller, params: np.ndarray, layout, num_controls: int, device: torch.device):
    """The controller's targets on the device (``on_device``) or, for any other, on the host."""
    if controller.on_device:
        return _TorchController(controller, params, layout, num_controls, device)
    return _HostController(controller, params, layout, num_controls, device)


class _HostController:
    """A controller's own numpy ``targets``, fed from and returned to the device."""

    def __init__(self, controller, params: np.ndarray, layout, num_controls: int, device: torch.device):
        self.controller, self.device = controller, device
        self.prepared, self.state = controller.prepare(params, layout, num_controls)

    def targets(self, observation: Observation, t: int) -> torch.Tensor:
        host = Observation(*(part.to(torch.float64).cpu().numpy() for part in
                             (observation.hinges, observation.core, observation.core_velocity)))
        action, self.state = self.controller.targets(self.prepared, self.state, host, t)
        return torch.as_tensor(action, dtype=torch.float32, device=self.device)


def _on(value, device: torch.device) -> torch.Tensor:
    """A prepared or state array on the device: floats as float32, integers (indices) as int64."""
    value = np.asarray(value)
    dtype = torch.int64 if np.issubdtype(value.dtype, np.integer) else torch.float32
    return torch.as_tensor(value, dtype=dtype, device=device)


class _TorchController:
    """A kind's own ``targets`` run by torch on the engine's device (float32).

    ``Controller.prepare`` (float64, on the host, once per body and run) hoists what does not
    change during an episode (the SCNs' Fourier terms, the CPG's weight matrix); the per-step
    part runs here with ``xp = torch``, its state kept on the device between steps.
    """

    def __init__(self, controller: Controller, params: np.ndarray, layout, num_controls: int, device: torch.device):
        self.controller = controller
        prepared, state = controller.prepare(params, layout, num_controls)
        self.prepared = {key: _on(value, device) for key, value in prepared.items()}
        self.state = {key: _on(value, device) for key, value in state.items()}

    def targets(self, observation: Observation, t: int) -> torch.Tensor:
        """Joint targets (episodes x hinges) at control step ``t``."""
        action, self.state = self.controller.targets(self.prepared, self.state, observation, t, xp=torch)
        return action


class _WarpBody:
    """One robot on the device: its Warp model, and a batch of worlds sized to the last run."""

    def __init__(self, engine: WarpEngine, robot: RobotModel):
        wp, mjw = engine._wp, engine._mjw
        self.engine, self.robot = engine, robot
        model = robot.model
        if model.na or 1 + model.nq + model.nv != robot.initial_state().size:
            raise ValueError(f"{robot.body.name}: the warp engine expects a state of [time, qpos, qvel]")
        with wp.ScopedDevice(engine.device):
            self.model = mjw.put_model(model)
        self.model.opt.warn_overflow = 0  # overflows are read per world below, not printed
        determinism = mjw.DeterminismType.ALL if engine.deterministic else mjw.DeterminismType.NONE
        self.model.opt.deterministic = int(determinism)
        self.nconmax = CONTACTS_PER_GEOM * model.ngeom
        self.njmax = 4 * self.nconmax + model.njnt  # pyramidal friction: 4 rows per contact, + limits
        self.layout = hinge_layout(robot)
        self._rest_sensors = None  # readings at rest, for a world reset after diverging
        self._worlds = 0
        self._data = None
        self._graphs: dict[int, object] = {}

    def _batch(self, worlds: int):
        """The Warp data for ``worlds`` worlds (made again only when the count changes)."""
        if worlds != self._worlds:
            wp, mjw = self.engine._wp, self.engine._mjw
            with wp.ScopedDevice(self.engine.device):
                self._data = mjw.make_data(self.robot.model, nworld=worlds, nconmax=self.nconmax, njmax=self.njmax)
            self._worlds = worlds
            self._graphs = {}
        return self._data

    def _advance(self, data, nstep: int) -> None:
        """``nstep`` physics steps of every world, replayed from a graph captured once (a CUDA
        graph on a GPU; on the CPU device Warp's own replay, some 30 times faster than
        launching the few hundred kernels of each step from Python, and the same bits)."""
        wp, mjw = self.engine._wp, self.engine._mjw
        if nstep not in self._graphs:
            with wp.ScopedCapture(device=self.engine.device) as capture:
                for _ in range(nstep):
                    mjw.step(self.model, data)
            self._graphs[nstep] = capture.graph
        wp.capture_launch(self._graphs[nstep])

    def run(self, controller: Controller, params: np.ndarray, record_states: bool, start, noise) -> BodyEpisodes:
        wp, mjw = self.engine._wp, self.engine._mjw
        config, robot, model = self.engine.config, self.robot, self.robot.model
        hinges, period, controls = robot.num_hinges, config.control_period, config.num_controls
        device = self.engine._torch_device
        episodes = len(params)
        controller = _at_period(controller, config)
        policy = _policy(controller, params, self.layout, controls, device)
        data = self._batch(episodes)

        # Every world from rest, or from the given states, with the solver's warmstart at zero.
        mjw.reset_data(self.model, data)
        if start is None:
            start = np.tile(robot.initial_state(), (episodes, 1))
        start = np.asarray(start, dtype=np.float64)
        qpos, qvel = wp.to_torch(data.qpos), wp.to_torch(data.qvel)
        time, ctrl, sensordata = wp.to_torch(data.time), wp.to_torch(data.ctrl), wp.to_torch(data.sensordata)
        qpos.copy_(torch.as_tensor(start[:, 1 : 1 + model.nq], dtype=torch.float32))
        qvel.copy_(torch.as_tensor(start[:, 1 + model.nq :], dtype=torch.float32))
        time.copy_(torch.as_tensor(start[:, 0], dtype=torch.float32))
        mjw.forward(self.model, data)  # sensor readings at the start states
        if self._rest_sensors is None:
            self._rest_sensors = self._sensors_at_rest()
        core_start = qpos[:, 0:3].clone()
        noise = None if noise is None else torch.as_tensor(noise, dtype=torch.float32, device=device)

        targets = torch.empty((episodes, controls, hinges), dtype=torch.float32, device=device)
        diverged = torch.zeros(episodes, dtype=torch.bool, device=device)
        broken = torch.zeros(episodes, dtype=torch.bool, device=device)
        broken_wp = wp.from_torch(broken)
        states = [] if record_states else None
        sensors = sensordata
        done = 0
        for step in range(controls):
            nstep = min(period, config.steps - done)
            action = policy.targets(_observe(sensors, qpos, qvel, core_start, hinges), step)
            if noise is not None:
                action = (action + noise[:, step]).clamp(-HINGE_RANGE, HINGE_RANGE)
            bad = ~torch.isfinite(action).all(dim=1)
            diverged |= bad
            action = torch.where(bad[:, None], 0.0, action)
            targets[:, step] = action
            ctrl.copy_(action)
            if states is not None:
                states.append(torch.cat([time[:, None], qpos, qvel], dim=1).cpu())
            self._advance(data, nstep)
            done += nstep
            broken.copy_(self._broken(data, qpos, qvel))
            diverged |= broken
            # A broken world restarts at rest (qpos0, as MuJoCo resets) so it cannot poison the batch.
            mjw.reset_data(self.model, data, reset=broken_wp)
            sensors = torch.where(broken[:, None], self._rest_sensors, sensordata)
        if states is not None:
            states.append(torch.cat([time[:, None], qpos, qvel], dim=1).cpu())
        self._check_contact_slots(data)  # sticky flags: once per episode is enough
        diverged_host = diverged.cpu().numpy()
        core_start_host = start[:, 1:4].copy()
        core_end = qpos[:, 0:3].to(torch.float64).cpu().numpy()
        core_end[diverged_host] = core_start_host[diverged_host]
        heading_start = core_heading(start[:, 4:8])
        heading_end = core_heading(qpos[:, 3:7].to(torch.float64).cpu().numpy())
        heading_end[diverged_host] = heading_start[diverged_host]
        return BodyEpisodes(
            robot.body.name, targets.to(torch.float64).cpu().numpy(), core_start_host, core_end, diverged_host,
            None if states is None else torch.stack(states, dim=1).to(torch.float64).numpy(), heading_start,
            heading_end,
        )

    def _broken(self, data, qpos: torch.Tensor, qvel: torch.Tensor) -> torch.Tensor:
        """(worlds,) True where the state is non-finite or huge, or the constraint rows overflowed."""
        wp, mjw = self.engine._wp, self.engine._mjw
        state = torch.cat([qpos, qvel], dim=1)
        bad = ~(torch.isfinite(state) & (state.abs() < MAX_VALUE)).all(dim=1)
        overflow = wp.to_torch(data.overflow)
        return bad | ((overflow & int(mjw.OverflowType.NEFC)) != 0)

    def _check_contact_slots(self, data) -> None:
        """Contact slots are shared by all worlds: running out corrupts them all, so say so."""
        mjw = self.engine._mjw
        lost = int(mjw.OverflowType.BROADPHASE | mjw.OverflowType.NARROWPHASE)
        if ((self.engine._wp.to_torch(data.overflow) & lost) != 0).any():
            raise RuntimeError(f"{self.robot.body.name}: MuJoCo Warp ran out of contact slots "
                               f"({self.nconmax} per world); the engine sizes them too small")

    def _sensors_at_rest(self) -> torch.Tensor:
        """(nsensordata,) readings at rest, from a one-world forward pass."""
        wp, mjw = self.engine._wp, self.engine._mjw
        with wp.ScopedDevice(self.engine.device):
            rest = mjw.make_data(self.robot.model, nworld=1, nconmax=self.nconmax, njmax=self.njmax)
            mjw.forward(self.model, rest)
        return wp.to_torch(rest.sensordata)[0].clone()


def _observe(sensors: torch.Tensor, qpos: torch.Tensor, qvel: torch.Tensor, core_start: torch.Tensor,
             hinges: int) -> Observation:
    """The ``Observation`` of every world (engine.py's ``_observe``): each moved body's position
    relative to its episode's core start and its quaternion in [x, y, z, w] order, the core's
    the same way (position from its sensor, quaternion from qpos) and its free-joint velocity."""
    raw = sensors[:, CORE_SENSOR_SIZE:].reshape(len(sensors), hinges, HINGE_SENSOR_SIZE)
    position = raw[..., 0:3] - core_start[:, None, :]
    core = torch.cat([sensors[:, 0:3] - core_start, qpos[:, 4:7], qpos[:, 3:4]], dim=1)
    return Observation(torch.cat([position, raw[..., 4:7], raw[..., 3:4]], dim=2), core, qvel[:, 0:6])
