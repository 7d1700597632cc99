"""A study: its run directories re-run on every body, written into docs/results.md, figures and models.

The manifest (``manifest.py``) lists groups of run directories, each group one configuration
trained with one or more seeds. Every shipped and baseline run's best solution is re-run on all
22 standard bodies and the bodies it trained on (the other groups' on the six goal bodies and
their own), with its own simulation and fitness settings and the same perturbation draws, so
the same runs always give the same document (``markdown.py``) and verdicts (``claims.py``).
Roles: ``shipped`` groups are the generalists whose best seed (highest training fitness) is
written to ``models/NAME.json`` with ``models/NAME.generations.csv``; ``baseline`` groups are
reported beside them; ``specialist`` groups train on a single body and are compared with the
generalists on that body; ``previous`` groups are the models an earlier study shipped, set beside
their perturbed medians in "How much was luck"; every group appears in the fitness study.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from decloco.atomic import atomic_write_bytes, atomic_write_text
from decloco.controllers import write_params
from decloco.evolution.rundir import CSV_FILE
from decloco.evolution.training import measured_bodies
from decloco.fitness import solution_fitness
from decloco.reporting import figures, markdown
from decloco.reporting.claims import SIX
from decloco.reporting.evaluation import Report, evaluate_solutions, select_bodies
from decloco.reporting.manifest import read_manifest
from decloco.reporting.runs import Run


@dataclass
class RunResult:
    """One run directory and its best solution re-run on every body.

    training: the names of the training bodies it was re-run on: the whole pool, or for a pool
    of more than MEASURED_BODIES the ones the run measured its candidates on.
    """

    run: Run
    report: Report
    training: tuple[str, ...] = ()

    @property
    def seed(self) -> int:
        return int(self.run.best.metadata.get("config", {}).get("run", {}).get("seed", -1))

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

    def fitness(self, body: str) -> float:
        return float(self.report.bodies[body].median("fitness")[0])


@dataclass
class Group:
    """Runs of one configuration (one per seed) and what the manifest says of them."""

    name: str
    role: str
    label: str
    note: str
    runs: list[RunResult] = field(default_factory=list)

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
    transfer: dict[str, Report] = field(default_factory=dict)  # shipped group -> its model on the held-out bodies

    def group(self, name: str) -> Group | None:
        return next((group for group in self.groups if group.name == name), None)

    def role(self, role: str) -> list[Group]:
        return [group for group in self.groups if group.role == role]


def load_study(manifest: str | Path, *, threads: int | None = None) -> Study:
    """Read the manifest (every run checked before any is simulated), then re-run each best."""
    entries = read_manifest(manifest)
    measured = {id(run): _measured_training(run) for entry in entries.groups for run in entry.runs}
    bodies = [body.name for body in select_bodies("all")]
    for entry in entries.groups:  # bodies of small pools join the table of every run
        bodies += [name for run in entry.runs if len(measured[id(run)]) == len(run.pool)
                   for name in measured[id(run)] if name not in bodies]
    every_body = select_bodies(",".join(bodies))
    groups = []
    for entry in entries.groups:
        group = Group(entry.name, entry.role, entry.label, entry.note)
        for run in entry.runs:
            best = run.best
            own = [body for body in run.pool_bodies if body.name in measured[id(run)] and body.name not in bodies]
            # Groups outside the all-body tables (specialists, calibrations, previous models) need
            # only the six goal bodies and their own training bodies.
            shown = every_body if entry.role in ("shipped", "baseline") else [
                body for body in every_body if body.name in SIX or body.name in measured[id(run)]]
            report = evaluate_solutions(best.controller, best.params[None], shown + own,
                                        simulation=best.simulation, fitness=best.fitness,
                                        training=best.training_bodies, repeats=entries.repeats,
                                        perturb=entries.perturb, threads=threads)
            group.runs.append(RunResult(run, report, tuple(measured[id(run)])))
        groups.append(group)
    study = Study(entries.title, entries.machine, entries.goal, groups, bodies, paper=entries.paper,
                  repeats=entries.repeats, perturb=entries.perturb, transfer_set=entries.transfer_set)
    for group in study.role("shipped") if entries.transfer else ():
        best = group.selected.run.best
        study.transfer[group.name] = evaluate_solutions(
            best.controller, best.params[None], list(entries.transfer), simulation=best.simulation,
            fitness=best.fitness, training=best.training_bodies, repeats=entries.repeats, perturb=entries.perturb,
            threads=threads)
    if study.perturb is not None:  # how much was luck: the single unperturbed episode of each shipped model
        six = [body for body in every_body if body.name in SIX]
        for group in study.role("shipped") + study.role("previous"):
            best = group.selected.run.best
            single = evaluate_solutions(best.controller, best.params[None], six, simulation=best.simulation,
                                        fitness=best.fitness, training=best.training_bodies, threads=threads)
            study.deterministic[group.name] = {name: float(body.mean("displacement_x")[0])
                                               for name, body in single.bodies.items()}
    return study


def _measured_training(run: Run) -> list[str]:
    """The training bodies a run is re-run on: all of a pool of at most MEASURED_BODIES, else the
    run's own measured draw of them (the bodies its model was selected on)."""
    return measured_bodies(run.pool, int(run.best.metadata.get("config", {}).get("run", {}).get("seed", 0)))


def ship_models(study: Study, models: Path) -> list[Path]:
    """``models/NAME.json`` (the best seed's best.json plus where it came from) and its generations.csv."""
    written = []
    for group in study.role("shipped"):
        selected = group.selected
        best = selected.run.best
        target, csv = models / f"{group.name}.json", models / f"{group.name}.generations.csv"
        write_params(target, best.controller, best.params, **best.metadata, study={
            "group": group.name, "label": group.label, "run": selected.run.name,
            "seeds": [result.seed for result in group.runs],
            "selected_by": ("highest training fitness among the group's seeds" + (
                f", the mean over {study.repeats} micro-perturbed re-runs per training body"
                if study.perturb is not None else " (best_ever)")),
        })
        atomic_write_bytes(csv, (selected.run.path / CSV_FILE).read_bytes())
        written += [target, csv]
    return written


def write_results(study: Study, output: Path, *, manifest_name: str) -> list[Path]:
    """``output`` (markdown) and its PNG figures in ``output``'s folder under ``results/``."""
    folder = output.parent / "results"
    written = _figures(study, folder)
    lines = markdown.document(study, [path.relative_to(output.parent) for path in written], manifest_name)
    output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(output, "\n".join(lines) + "\n")
    return [output, *written]


def _figures(study: Study, folder: Path) -> list[Path]:
    written: list[Path] = []
    curves = [(f"{group.name} s{result.seed}", result.run.controller_name, result.run.generations)
              for group in study.groups if group.role in ("shipped", "baseline") for result in group.runs]
    if curves:
        written += figures.save_figure(figures.ablation_figure(curves), folder / "fig8_ablation", formats=("png",), dpi=80)
    goal = study.group(study.goal)
    selected = goal.selected
    written += figures.save_figure(figures.kinetics_figure(selected.run.generations, f"Fitness kinetics: {goal.name}"),
                                   folder / f"fig6_kinetics_{goal.name}", formats=("png",), dpi=80)
    six = selected.report.only([body for body in SIX if body in selected.report.bodies])
    written += figures.save_figure(figures.per_body_figure(six, f"Fitness per body: {goal.name}"),
                                   folder / f"fig7a_per_body_{goal.name}", formats=("png",), dpi=80)
    written += figures.save_figure(figures.groups_figure(selected.report, f"Training vs test bodies: {goal.name}"),
                                   folder / f"fig7b_train_test_{goal.name}", formats=("png",), dpi=80)
    for group in study.role("shipped") + study.role("baseline"):
        written += figures.save_figure(
            figures.displacement_figure(group.selected.report, f"Forward displacement: {group.label}"),
            folder / f"displacement_{group.name}", formats=("png",), dpi=80)
    if study.transfer:
        held_out = {name: (report.controller.name, [body.median("displacement_x")[0] for body in report.group("other")])
                    for name, report in study.transfer.items()}
        written += figures.save_figure(figures.transfer_histogram(held_out, study.transfer_set),
                                       folder / "transfer_held_out", formats=("png",), dpi=80)
    return written


