"""What a training run reports as it goes: plain records, free of EvoTorch and torch.

Observers (the run directory, a progress display) receive these; they are importable without
loading the optimiser, so a command line can describe a run before it starts one.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from decloco.evolution.config import Config

LOGGED_TERMS = ("fitness", "distance", "movement", "asymmetry", "displacement_x")  # per body, in the CSV


@dataclass
class Solution:
    """One solution of one generation: its parameters, fitness and per-body terms."""

    generation: int
    fitness: float
    params: np.ndarray
    terms: dict[str, dict[str, float]]  # body name -> term (LOGGED_TERMS) -> value


@dataclass
class GenerationStats:
    """What one generation produced; ``new_best`` is set when it improved the best ever."""

    generation: int
    best: float
    median: float
    mean: float
    worst: float
    best_ever: float
    stdev_norm: float
    best_solution: Solution
    new_best: Solution | None
    wall_seconds: float
    floor_episodes: int
    physics_steps: int

    @property
    def steps_per_second(self) -> float:
        return self.physics_steps / self.wall_seconds if self.wall_seconds > 0 else float("nan")


@dataclass
class RunInfo:
    """What an observer is told when the first generation is about to start."""

    path: Path
    config: Config
    done: int  # generations already in the run directory (resumed), 0 for a new run
    total: int
    where: str  # where the episodes run, in words
    engine_threads: int | None  # threads per engine (None when actors pick their own)


class Observer:
    """Hears of a run's progress; override what you need."""

    def started(self, info: RunInfo) -> None:
        pass

    def generation(self, stats: GenerationStats) -> None:
        pass

    def finished(self, info: RunInfo, completed: bool) -> None:
        pass
