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
class PerturbedMeasure:
    """Solutions measured on micro-perturbed episodes (docs/measurement.md).

    fitness: (solutions,) the run's aggregate over its bodies of each body's mean fitness;
    bodies: body name -> {"displacement_x": (median, p10, p90) per solution as lists,
    "fitness": the same}; repeats and perturbation: the episodes per body and their σ; physics:
    the simulation that measured them in words (``SimulationConfig.physics``: the run's judge).
    """

    fitness: np.ndarray
    bodies: dict[str, dict[str, list[list[float]]]]
    repeats: int
    perturbation: float
    physics: str = ""

    def summary(self, index: int) -> dict:
        """Solution ``index``'s numbers as plain JSON values."""
        return {
            "fitness": float(self.fitness[index]),
            "repeats": self.repeats,
            "perturbation": self.perturbation,
            "physics": self.physics,
            "bodies": {name: {term: {"median": values[0][index], "p10": values[1][index], "p90": values[2][index]}
                              for term, values in terms.items()} for name, terms in self.bodies.items()},
        }

    def mean_median_displacement(self, index: int) -> float:
        return float(np.mean([terms["displacement_x"][0][index] for terms in self.bodies.values()]))


@dataclass
class Selection:
    """The end of a run: every candidate (the centre first, then the best samples) measured on
    perturbed episodes, and the one with the best perturbed training fitness."""

    generation: int
    candidates: list[Solution]
    labels: list[str]  # "centre", "sample of generation g", or an adaptation's "start"
    measure: PerturbedMeasure
    best_sample: Solution

    @property
    def chosen(self) -> int:
        return int(np.argmax(self.measure.fitness))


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
    bodies: tuple[str, ...] = ()  # the bodies the generation ran on (its plan)
    center: np.ndarray | None = None  # the search distribution's centre that sampled the generation
    center_measure: PerturbedMeasure | None = None  # its perturbed measure, every [run] center_every generations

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
    resume_told: bool = False  # set when the run stopped with a RunStopped that says how to resume


class Observer:
    """Hears of a run's progress; override what you need."""

    def started(self, info: RunInfo) -> None:
        pass

    def generation(self, stats: GenerationStats) -> None:
        pass

    def selected(self, selection: Selection) -> None:
        pass

    def finished(self, info: RunInfo, completed: bool) -> None:
        pass
