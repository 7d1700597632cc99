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
BACKENDS = ("mujoco", "warp")  # mujoco: MuJoCo's C rollout on the CPU (engine.py); warp: MuJoCo Warp (warp_engine.py)


def make_engine(robots: Sequence[RobotModel], config: SimulationConfig = SimulationConfig(),
                threads: int | None = None, *, backend: str | None = None) -> EpisodeEngine:
    """An engine for ``robots``; threads None or 0: every core this process may use.

    backend: None takes ``config.backend``; ``warp`` runs on ``config.warp_device`` (a GPU, or
    Warp's CPU device for tests)."""
    backend = config.backend if backend is None else backend
    if backend not in BACKENDS:
        raise UserError(f"unknown simulation backend {backend!r} (known: {', '.join(BACKENDS)})")
    if backend == "warp":
        from decloco.simulation.warp_engine import WarpEngine

        return WarpEngine(robots, config=config, threads=threads, device=config.warp_device)
    return Engine(robots, config=config, threads=None if threads in (None, 0) else threads)
