"""What a study's report is made of: each run re-measured, its groups, and the study.

Plain records that the pipeline (``study.py``) fills and that the verdicts (``claims.py``) and
the document (``markdown.py``) read, so those two import these and never the pipeline.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from decloco.fitness import solution_fitness
from decloco.reporting.episode_cache import EpisodeCache
from decloco.reporting.evaluation import Report
from decloco.reporting.runs import Run

if TYPE_CHECKING:
    from decloco.reporting.manifest import AdaptationEntry


@dataclass
class RunResult:
    """One run directory and its best solution re-run on every body.

    training: the names of the training bodies it was re-run on: the whole pool, or for a pool
    of more than MEASURED_BODIES the ones the run measured its candidates on.
    """

    run: Run
    report: Report
    training: tuple[str, ...] = ()
    transfer: Report | None = None  # on the manifest's held-out bodies (shipped and generalist groups)

    @property
    def seed(self) -> int:
        return self.run.seed

    @property
    def training_fitness(self) -> float:
        """On perturbed re-runs: the run's aggregate over its training bodies of each body's mean
        perturbed fitness; on deterministic ones: the best fitness the run logged."""
        if self.report.perturb is None:
            return float(self.run.generations["best_ever"][-1])
        training = [name for name in self.report.bodies if self.report.bodies[name].group == "train"]
        return float(solution_fitness([self.report.bodies[name].mean("fitness") for name in training],
                                      self.run.best.fitness)[0])

    def displacement(self, body: str) -> float:
        """The median dx over the re-run's episodes (the single episode's, unperturbed)."""
        return float(self.report.bodies[body].median("displacement_x")[0])

    def planar(self, body: str) -> float:
        """The median planar distance |xy| over the re-run's episodes (Revolve2's usual measure)."""
        return float(self.report.bodies[body].median("displacement_xy")[0])

    def fitness(self, body: str) -> float:
        return float(self.report.bodies[body].median("fitness")[0])

    @property
    def held_out_median(self) -> float:
        """The median over the held-out bodies of each body's median dx (needs ``transfer``)."""
        return float(self.transfer.transfer()["other"]["median_displacement_x"][0])

    @property
    def training_median(self) -> float:
        """The median over its (measured) training bodies of each body's median dx."""
        return float(np.median([self.displacement(body) for body in self.training]))

    def compute(self) -> tuple[int, int]:
        """Its training episodes (popsize × generations × bodies per generation × episodes per body)
        and its check episodes (the centre measures and the final selection's candidates, each on
        the measured training bodies with the selection's repeats)."""
        best, generations = self.run.best, self.run.generations
        run = best.metadata.get("config", {}).get("run", {})
        per_generation = int(run.get("bodies_per_generation", 0) or 0) or len(self.run.pool)
        episodes = int(run.get("popsize", 0)) * len(generations["generation"]) * per_generation * best.fitness.repeats
        centre = generations.get("center_fitness")
        measures = int(np.isfinite(centre).sum()) if centre is not None else 0
        measures += len(best.metadata.get("candidates", []))
        return episodes, measures * len(self.training) * int(run.get("select_repeats", 16))

    @property
    def physics_steps(self) -> int:
        """Training episodes on the training physics plus check episodes on the judge's."""
        best = self.run.best
        episodes, checks = self.compute()
        return episodes * (best.training_simulation or best.simulation).steps + checks * best.simulation.steps

    @property
    def physics(self) -> str:
        """The physics of its training and of its judge, in words ("rk4, 1 ms" when they agree)."""
        best = self.run.best
        trained = (best.training_simulation or best.simulation).physics
        judged = best.simulation.physics
        return trained if trained == judged else f"{trained} (judged on {judged})"


@dataclass
class Group:
    """Runs of one configuration (one per seed) and what the manifest says of them."""

    name: str
    role: str
    label: str
    note: str
    runs: list[RunResult] = field(default_factory=list)
    against: str | None = None  # physics groups: the shipped group compared with them seed by seed
    machine: str | None = None  # what its runs trained on, where not the study's machine

    @property
    def selected(self) -> RunResult:
        """The seed with the highest training fitness (perturbed, when the study re-runs perturbed
        episodes): chosen without looking at the test bodies."""
        return max(self.runs, key=lambda result: result.training_fitness)

    def mean_displacement(self, body: str) -> float:
        return float(np.mean([result.displacement(body) for result in self.runs]))


@dataclass
class Study:
    """Every group of the manifest with its runs re-run on ``bodies``; goal and paper name groups."""

    title: str
    machine: str
    goal: str
    groups: list[Group]
    bodies: list[str]
    paper: str | None = None
    repeats: int = 1
    perturb: float | None = None
    deterministic: dict[str, dict[str, float]] = field(default_factory=dict)  # shipped/previous group -> body -> dx
    transfer_set: str = ""  # the manifest's held-out body set
    transfer_repeats: int = 1
    cache: EpisodeCache | None = None  # where the re-runs' episodes were read from and stored
    paper_budget: tuple[str, ...] = ()  # groups trained with the paper's preset towards its budget
    adaptation: AdaptationEntry | None = None  # the manifest's [adaptation]: the section on new bodies

    def group(self, name: str) -> Group | None:
        return next((group for group in self.groups if group.name == name), None)

    def role(self, role: str) -> list[Group]:
        return [group for group in self.groups if group.role == role]

    @property
    def transfer_groups(self) -> list[Group]:
        """The groups whose every run was measured on the held-out bodies, in manifest order."""
        return [group for group in self.groups if group.runs and all(r.transfer is not None for r in group.runs)]

    @property
    def generalist(self) -> Group | None:
        """The group that transfers best: the highest mean over its seeds of the held-out median dx
        among the shipped and generalist groups of at least GENERALIST_MIN_SEEDS seeds (the first in
        manifest order on a tie); None without a transfer section or such a group. One seed among
        many is a draw: the best of many one-seed groups wins by its luck (the winner's curse)."""
        groups = [group for group in self.transfer_groups if group.role in ("shipped", "generalist")
                  and len(group.runs) >= GENERALIST_MIN_SEEDS]
        return max(groups, key=held_out_median) if groups else None


GENERALIST_MIN_SEEDS = 2  # models/generalist.json comes from a group of at least this many seeds


def held_out_median(group: Group) -> float:
    """The mean over the group's seeds of the median over held-out bodies of each body's median dx."""
    return float(np.mean([result.held_out_median for result in group.runs]))
