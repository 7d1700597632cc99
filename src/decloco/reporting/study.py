"""A study: its run directories re-run on every body, written into docs/results.md, figures and models.

The manifest (``manifest.py``) lists groups of run directories, each group one configuration
trained with one or more seeds. Every shipped and baseline run's best solution is re-run on all
22 standard bodies and the bodies it trained on (the other groups' on the six goal bodies and
their own), with its own simulation and fitness settings and the same perturbation draws, so
the same runs always give the same document (``markdown.py``) and verdicts (``claims.py``).
Roles: ``shipped`` groups are the generalists whose best seed (highest training fitness) is
written to ``models/NAME.json`` with ``models/NAME.generations.csv``; ``generalist`` groups train
on other body pools and are compared with the shipped ones on the held-out bodies; of both, the
group that transfers best (highest seed-mean held-out median dx) ships its best seed as
``models/generalist.json`` too; ``baseline`` groups are reported beside them; ``specialist``
groups train on a single body and are compared with the generalists on that body; ``previous``
groups are the models an earlier study shipped, set beside their perturbed medians in "How much
was luck"; every group appears in the fitness study. Episodes already simulated are read from
an ``EpisodeCache``, so adding a group re-runs only that group.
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
from decloco.reporting.claims import GENERALIST, SIX
from decloco.reporting.episode_cache import EpisodeCache
from decloco.reporting.evaluation import Report, evaluate_solutions, select_bodies
from decloco.reporting.manifest import TRANSFER_ROLES, read_manifest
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
    transfer: Report | None = None  # on the manifest's held-out bodies (shipped and generalist groups)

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
        return sum(self.compute()) * self.run.best.simulation.steps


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
    transfer_repeats: int = 1
    cache: EpisodeCache | None = None  # where the re-runs' episodes were read from and stored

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
        (the first in manifest order on a tie); None without a transfer section."""
        groups = self.transfer_groups
        return max(groups, key=held_out_median) if groups else None


def held_out_median(group: Group) -> float:
    """The mean over the group's seeds of the median over held-out bodies of each body's median dx."""
    return float(np.mean([result.held_out_median for result in group.runs]))


def load_study(manifest: str | Path, *, threads: int | None = None, cache: EpisodeCache | None = None) -> Study:
    """Read the manifest (every run checked before any is simulated), then re-run each best;
    bodies ``cache`` already holds for the same settings are read from it."""
    entries = read_manifest(manifest)
    measured = {id(run): _measured_training(run) for entry in entries.groups for run in entry.runs}
    bodies = [body.name for body in select_bodies("all")]
    for entry in entries.groups:  # bodies of small pools join the table of every run
        bodies += [name for run in entry.runs if len(measured[id(run)]) == len(run.pool)
                   for name in measured[id(run)] if name not in bodies]
    every_body = select_bodies(",".join(bodies))

    def rerun(best, shown, repeats=entries.repeats, perturb=entries.perturb) -> Report:
        return evaluate_solutions(best.controller, best.params[None], shown, simulation=best.simulation,
                                  fitness=best.fitness, training=best.training_bodies, repeats=repeats,
                                  perturb=perturb, threads=threads, cache=cache)

    groups = []
    for entry in entries.groups:
        group = Group(entry.name, entry.role, entry.label, entry.note)
        for run in entry.runs:
            own = [body for body in run.pool_bodies if body.name in measured[id(run)] and body.name not in bodies]
            # Groups outside the all-body tables (generalists of other pools, specialists,
            # calibrations, previous models) need only the six goal bodies and their own training bodies.
            shown = every_body if entry.role in ("shipped", "baseline") else [
                body for body in every_body if body.name in SIX or body.name in measured[id(run)]]
            transfer = (rerun(run.best, list(entries.transfer), repeats=entries.transfer_repeats)
                        if entries.transfer and entry.role in TRANSFER_ROLES else None)
            group.runs.append(RunResult(run, rerun(run.best, shown + own), tuple(measured[id(run)]), transfer))
        groups.append(group)
    study = Study(entries.title, entries.machine, entries.goal, groups, bodies, paper=entries.paper,
                  repeats=entries.repeats, perturb=entries.perturb, transfer_set=entries.transfer_set,
                  transfer_repeats=entries.transfer_repeats, cache=cache)
    if study.perturb is not None:  # how much was luck: the single unperturbed episode of each shipped model
        six = [body for body in every_body if body.name in SIX]
        for group in study.role("shipped") + study.role("previous"):
            single = rerun(group.selected.run.best, six, repeats=1, perturb=None)
            study.deterministic[group.name] = {name: float(body.mean("displacement_x")[0])
                                               for name, body in single.bodies.items()}
    return study


def _measured_training(run: Run) -> list[str]:
    """The training bodies a run is re-run on: all of a pool of at most MEASURED_BODIES, else the
    run's own measured draw of them (the bodies its model was selected on)."""
    return measured_bodies(run.pool, int(run.best.metadata.get("config", {}).get("run", {}).get("seed", 0)))


def shipped_files(study: Study) -> list[tuple[str, Group]]:
    """(file name, group) of every model the report ships: each shipped group, and the generalist."""
    files = [(group.name, group) for group in study.role("shipped")]
    if study.generalist is not None:
        files.append((GENERALIST, study.generalist))
    return files


def ship_models(study: Study, models: Path) -> list[Path]:
    """``models/NAME.json`` (the best seed's best.json plus where it came from) and its generations.csv."""
    written = []
    for name, group in shipped_files(study):
        selected = group.selected
        best = selected.run.best
        run = best.metadata.get("config", {}).get("run", {})
        provenance = {
            "group": group.name, "label": group.label, "run": selected.run.name,
            "seeds": [result.seed for result in group.runs],
            "selected_by": ("highest training fitness among the group's seeds" + (
                f", the mean over {study.repeats} micro-perturbed re-runs per training body"
                if study.perturb is not None else " (best_ever)")),
            "pool": list(best.training_bodies), "pool_size": len(selected.run.pool),
            "bodies_per_generation": int(run.get("bodies_per_generation", 0) or 0) or len(selected.run.pool),
            "physics_steps": selected.physics_steps,
        }
        if name == GENERALIST:
            provenance["chosen_by"] = (f"the highest mean over seeds of the median dx over {study.transfer_set} "
                                       "(held-out bodies) among the study's shipped and generalist groups")
        if selected.transfer is not None:
            provenance["transfer"] = {"body_set": study.transfer_set, "repeats": study.transfer_repeats,
                                      **selected.transfer.transfer()["other"]}
        target, csv = models / f"{name}.json", models / f"{name}.generations.csv"
        write_params(target, best.controller, best.params, **best.metadata, study=provenance)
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
    if study.transfer_groups:
        held_out = {group.name: (group.selected.run.controller_name,
                                 [body.median("displacement_x")[0] for body in group.selected.transfer.group("other")])
                    for group in study.transfer_groups}
        written += figures.save_figure(figures.transfer_histogram(held_out, study.transfer_set),
                                       folder / "transfer_held_out", formats=("png",), dpi=80)
    return written


