"""The one place an engine is made: ``make_engine(robots, config, threads, backend=...)``.

Training, evaluation, video and the benchmark ask for an engine here, never construct one, so
a backend plugs in by adding a name to ``BACKENDS`` and a branch to ``make_engine``. Every
backend follows the ``EpisodeEngine`` protocol (``robots``, ``run``, ``close``, context manager).
"""

from __future__ import annotations

from collections.abc import Sequence

from decloco.bodies.mjcf import RobotModel
from decloco.errors import UserError
from decloco.simulation.engine import Engine, EpisodeEngine, SimulationConfig

BACKENDS = ("mujoco",)  # mujoco: MuJoCo's C rollout on the CPU (engine.py)


def make_engine(robots: Sequence[RobotModel], config: SimulationConfig = SimulationConfig(),
                threads: int | None = None, *, backend: str = "mujoco") -> EpisodeEngine:
    """An engine for ``robots``; threads None or 0: every core this process may use."""
    if backend not in BACKENDS:
        raise UserError(f"unknown simulation backend {backend!r} (known: {', '.join(BACKENDS)})")
    return Engine(robots, config=config, threads=None if threads in (None, 0) else threads)
