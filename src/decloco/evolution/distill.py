"""Distillation: one shared controller fitted to the hinge trajectories of per-body specialists.

A specialist (any kind) walks its own body; ``record`` keeps what its controller saw and sent at
every control step of one episode. ``imitation_loss`` replays those observations to a batch of
parameter vectors of the shared kind, through the kind's own ``prepare`` and ``targets`` (so any
registered kind can be the student, stateful kinds included: their state is carried along the
replay), and measures the squared difference to the specialist's targets, each body weighted
alike. ``distil`` minimises that loss by SNES from a start (no physics: each generation is a
replay). The result is fine-tuned by ES on the bodies afterwards (``decloco adapt`` on all of
them); the study is studies/distill.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from decloco.bodies import RobotModel, hinge_layout
from decloco.bodies.layout import HingeLayout
from decloco.controllers import Controller, Observation
from decloco.errors import UserError
from decloco.simulation import Engine, SimulationConfig


@dataclass(frozen=True)
class Trajectory:
    """One specialist episode on one body: at each control step t, what its controller observed
    (hinges (T x H x 7), core (T x 7), core velocity (T x 6)) and the targets it sent (T x H);
    control_seconds, the real time between two control steps (what a kind that integrates over
    it is replayed at)."""

    body: str
    layout: HingeLayout
    control_seconds: float
    hinges: np.ndarray
    core: np.ndarray
    core_velocity: np.ndarray
    targets: np.ndarray

    @property
    def num_controls(self) -> int:
        return len(self.targets)


@dataclass(frozen=True)
class _Recording(Controller):
    """A controller that is ``inner`` and keeps a copy of every observation it is shown."""

    inner: Controller | None = None
    seen: list = field(default_factory=list, compare=False, repr=False)

    @property
    def num_params(self) -> int:
        return self.inner.num_params

    def prepare(self, params, layout, num_controls):
        return self.inner.prepare(params, layout, num_controls)

    def targets(self, prepared, state, observation, t, xp=np):
        self.seen.append((observation.hinges.copy(), observation.core.copy(), np.array(observation.core_velocity)))
        return self.inner.targets(prepared, state, observation, t, xp)


def record(controller: Controller, params: np.ndarray, robot: RobotModel,
           simulation: SimulationConfig = SimulationConfig()) -> Trajectory:
    """The specialist ``controller`` with ``params`` (num_params,) on ``robot``: one unperturbed
    episode of ``simulation``, what it saw and sent at every control step."""
    inner = controller.at_period(simulation.control_seconds)
    recording = _Recording(inner.name, inner.neighbours, inner.sinusoids, inner.hidden, inner=inner)
    with Engine([robot], config=simulation, threads=1) as engine:
        (episodes,) = engine.run(recording, np.asarray(params, dtype=np.float64)[None])
    if episodes.diverged[0]:
        raise UserError(f"the specialist's episode on {robot.body.name} diverged: nothing to imitate")
    hinges, core, velocity = (np.stack([seen[k][0] for seen in recording.seen]) for k in range(3))
    return Trajectory(robot.body.name, hinge_layout(robot), simulation.control_seconds, hinges, core, velocity, episodes.targets[0])


def imitation_loss(controller: Controller, params: np.ndarray, trajectories: Sequence[Trajectory]) -> np.ndarray:
    """(E,) for each row of ``params`` (E x num_params): the mean over ``trajectories`` of the
    mean squared difference between its targets and the specialist's, replaying the specialist's
    observations step by step."""
    if not trajectories:
        raise UserError("no trajectories to imitate: record at least one specialist's episode")
    params = np.atleast_2d(np.asarray(params, dtype=np.float64))
    rows = len(params)
    loss = np.zeros(rows)
    for trajectory in trajectories:
        student = controller.at_period(trajectory.control_seconds)
        prepared, state = student.prepare(params, trajectory.layout, trajectory.num_controls)
        squared = np.zeros(rows)
        for t in range(trajectory.num_controls):
            seen = Observation(np.broadcast_to(trajectory.hinges[t], (rows, *trajectory.hinges.shape[1:])),
                               np.broadcast_to(trajectory.core[t], (rows, trajectory.core.shape[1])),
                               np.broadcast_to(trajectory.core_velocity[t], (rows, trajectory.core_velocity.shape[1])))
            sent, state = student.targets(prepared, state, seen, t)
            squared += np.mean((np.asarray(sent) - trajectory.targets[t]) ** 2, axis=1)
        loss += squared / trajectory.num_controls
    return loss / len(trajectories)


def distil(controller: Controller, start: np.ndarray, trajectories: Sequence[Trajectory], *, generations: int = 300,
           popsize: int = 64, radius: float = 0.5, seed: int = 0) -> tuple[np.ndarray, list[float]]:
    """(params, the loss of the centre at the start and after each generation): SNES (EvoTorch)
    from ``start`` on ``imitation_loss``; the centre with the lowest loss is returned (the start
    itself when nothing is lower)."""
    import torch
    from decloco.evolution.evotorch_import import import_evotorch

    evotorch = import_evotorch()
    from evotorch.algorithms import SNES

    if not trajectories:
        raise UserError("distillation needs at least one specialist trajectory")
    start = np.asarray(start, dtype=np.float64).ravel()
    if start.size != controller.num_params:
        raise UserError(f"{controller.name} takes {controller.num_params} parameters, the start has {start.size}")

    class Imitation(evotorch.Problem):
        def __init__(self):
            super().__init__("min", solution_length=start.size, dtype=torch.float64, seed=seed,
                             initial_bounds=(-1.0, 1.0))

        def _evaluate_batch(self, batch):
            values = batch.values.detach().cpu().numpy()
            batch.set_evals(torch.as_tensor(imitation_loss(controller, values, trajectories)))

    searcher = SNES(Imitation(), popsize=popsize, stdev_init=radius / np.sqrt(start.size),
                    center_init=torch.as_tensor(start))
    best, best_loss = start, float(imitation_loss(controller, start, trajectories)[0])
    curve = [best_loss]
    for _ in range(generations):
        searcher.step()
        centre = searcher.status["center"].detach().cpu().numpy().astype(np.float64)
        loss = float(imitation_loss(controller, centre, trajectories)[0])
        curve.append(loss)
        if loss < best_loss:
            best, best_loss = centre, loss
    return best, curve
