"""One episode stepped a control period at a time, for a viewer that shows it as it runs.

The engine runs batches through MuJoCo's C rollout; a person watching needs one episode on one
``MjData`` that a window can draw between control steps. ``LiveEpisode`` steps it with
``mj_step`` in the engine's arithmetic (the same observations, warm start, target noise and
clipping, divergence rule), so what the viewer shows is the episode the engine measures: its
targets and final displacement equal the engine's bit for bit (tests/test_engine.py).
"""

from __future__ import annotations

import mujoco
import numpy as np

from decloco.bodies.geometry import HINGE_RANGE
from decloco.bodies.layout import hinge_layout
from decloco.bodies.mjcf import RobotModel
from decloco.controllers.networks import STATE_SIZE, Controller, Observation
from decloco.simulation.engine import SimulationConfig, _at_period, _observe
from decloco.simulation.perturbation import target_perturbations

FULLPHYSICS = mujoco.mjtState.mjSTATE_FULLPHYSICS


class LiveEpisode:
    """``params`` (num_params,) of ``controller`` on ``robot``, one control period per ``step()``.

    ``data`` is the one ``MjData`` it steps (a viewer draws it); ``reset(noise)`` starts again
    from rest, with ``noise`` (num_controls x hinges) added to the targets before clipping, as
    the engine's ``target_noise`` (``perturbed(repeat)`` gives the measure's draws).
    """

    def __init__(self, robot: RobotModel, controller: Controller, params: np.ndarray,
                 config: SimulationConfig = SimulationConfig()):
        self.robot, self.controller, self.config = robot, controller, config
        self.params = np.asarray(params, dtype=np.float64).reshape(1, controller.num_params)
        self.model = robot.model
        self.data = mujoco.MjData(self.model)
        self._rest = robot.initial_state()
        self._layout = hinge_layout(robot)
        self.reset()

    def perturbed(self, repeat: int, sigma: float, seed: int = 0) -> np.ndarray:
        """The target noise of episode ``repeat`` of ``decloco evaluate --seed SEED --perturb SIGMA``."""
        hinges, controls = self.robot.num_hinges, self.config.num_controls
        return target_perturbations(self.robot.body.name, hinges, controls, sigma, (seed,), repeat + 1)[repeat]

    def reset(self, noise: np.ndarray | None = None) -> None:
        """Back to rest at time 0, the controller's state as ``prepare`` makes it."""
        expected = (self.config.num_controls, self.robot.num_hinges)
        if noise is not None and np.shape(noise) != expected:
            raise ValueError(f"noise must be {expected}, got {np.shape(noise)}")
        self.noise = noise
        mujoco.mj_resetData(self.model, self.data)  # the warm start too, which the state does not hold
        mujoco.mj_setState(self.model, self.data, self._rest, FULLPHYSICS)
        mujoco.mj_forward(self.model, self.data)
        self.start = self.data.qpos[:3].copy()
        self.controller = _at_period(self.controller, self.config)
        self.prepared, self.memory = self.controller.prepare(self.params, self._layout, self.config.num_controls)
        self.step_index = 0
        self._steps = 0  # physics steps done
        self.diverged = False
        self.targets = np.zeros((self.config.num_controls, self.robot.num_hinges))

    @property
    def done(self) -> bool:
        return self.step_index >= self.config.num_controls

    @property
    def time(self) -> float:
        """Simulated seconds so far (the episode's clock: MuJoCo's restarts when it resets a blow-up)."""
        return self._steps * self.model.opt.timestep

    @property
    def displacement_x(self) -> float:
        """The core's forward displacement so far, metres along x (0 once diverged, as the engine counts it)."""
        return 0.0 if self.diverged else float(self.data.qpos[0] - self.start[0])

    def observation(self) -> Observation:
        """What the controller sees now, decoded by the engine's own ``_observe``."""
        state = np.empty((1, self._rest.size))
        mujoco.mj_getState(self.model, self.data, state[0], FULLPHYSICS)
        out = Observation(np.empty((1, self.robot.num_hinges, STATE_SIZE)), np.empty((1, STATE_SIZE)),
                          self.data.qvel[None, :6].copy())
        _observe(self.data.sensordata[None], state, self.start[None], out)
        return out

    def step(self) -> bool:
        """One control period: the controller's targets, then its physics steps. False once done."""
        if self.done:
            return False
        config, step = self.config, self.step_index
        action, self.memory = self.controller.targets(self.prepared, self.memory, self.observation(), step)
        action = action[0]
        if self.noise is not None:
            action = np.clip(action + self.noise[step], -HINGE_RANGE, HINGE_RANGE)
        if not np.isfinite(action).all():
            self.diverged = True
            action = np.zeros_like(action)
        self.targets[step] = action
        self.data.ctrl[:] = action
        dt = self.model.opt.timestep
        previous_qvel = self.data.qvel.copy()
        for _ in range(min(config.control_period, config.steps - self._steps)):
            previous_qvel = self.data.qvel.copy()
            mujoco.mj_step(self.model, self.data)
            self._steps += 1
        self.data.qacc_warmstart[:] = (self.data.qvel - previous_qvel) / dt
        # As the engine does: MuJoCo resets an episode whose acceleration blew up (its clock restarts
        # at 0); such an episode, or one gone non-finite, counts as diverged and goes back to rest.
        finite = all(np.isfinite(array).all() for array in (self.data.qpos, self.data.qvel, self.data.act))
        if not finite or abs(self.data.time - self._steps * dt) > dt / 2:
            self.diverged = True
            mujoco.mj_setState(self.model, self.data, self._rest, FULLPHYSICS)
            mujoco.mj_forward(self.model, self.data)
            self.data.qacc_warmstart[:] = 0.0
        self.step_index += 1
        return True
