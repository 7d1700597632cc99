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
groups train on a single body and are compared with the generalists on that body; ``physics``
groups train a shipped group's controller and pool on other physics, judged on its physics, and
are compared with it seed by seed; ``previous``
groups are the models an earlier study shipped, set beside their perturbed medians in "How much
was luck"; every group appears in the fitness study. Episodes already simulated are read from
an ``EpisodeCache``, so adding a group re-runs only that group.
"""

from __future__ import annotations

from pathlib import Path

from decloco.atomic import atomic_write_bytes, atomic_write_text
from decloco.controllers import write_params
from decloco.evolution.rundir import CSV_FILE
from decloco.evolution.schedule import measured_bodies
from decloco.reporting import figures, markdown
from decloco.reporting.adaptation import adaptation_curves
from decloco.reporting.budget import budget_groups, kinetics
from decloco.reporting.claims import GENERALIST, SIX, held_out_scores, knows_its_body
from decloco.reporting.episode_cache import EpisodeCache
from decloco.reporting.evaluation import Report, evaluate_solutions, select_bodies
from decloco.reporting.manifest import TRANSFER_ROLES, read_manifest
from decloco.reporting.results import GENERALIST_MIN_SEEDS, Group, RunResult, Study, held_out_median
from decloco.reporting.runs import Run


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

    def rerun(best, shown, repeats=entries.repeats, perturb=entries.perturb, require=()) -> Report:
        return evaluate_solutions(best.controller, best.params[None], shown, simulation=best.simulation,
                                  fitness=best.fitness, training=best.training_bodies, repeats=repeats,
                                  perturb=perturb, threads=threads, cache=cache, require=require)

    groups = []
    for entry in entries.groups:
        group = Group(entry.name, entry.role, entry.label, entry.note, against=entry.against, machine=entry.machine)
        for run in entry.runs:
            own = [body for body in run.pool_bodies if body.name in measured[id(run)] and body.name not in bodies]
            # Groups outside the all-body tables (generalists of other pools, specialists,
            # calibrations, previous models) need only the six goal bodies and their own training bodies.
            shown = every_body if entry.role in ("shipped", "baseline") else [
                body for body in every_body if body.name in SIX or body.name in measured[id(run)]]
            # the rows of "Which inputs ..." show how far each held-out body turns (net_turn)
            transfer = (rerun(run.best, list(entries.transfer), repeats=entries.transfer_repeats,
                              require=("net_turn",) if knows_its_body(run.controller_name) else ())
                        if entries.transfer and entry.role in TRANSFER_ROLES else None)
            group.runs.append(RunResult(run, rerun(run.best, shown + own), tuple(measured[id(run)]), transfer))
        groups.append(group)
    study = Study(entries.title, entries.machine, entries.goal, groups, bodies, paper=entries.paper,
                  repeats=entries.repeats, perturb=entries.perturb, transfer_set=entries.transfer_set,
                  transfer_repeats=entries.transfer_repeats, cache=cache, paper_budget=entries.paper_budget,
                  adaptation=entries.adaptation)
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
                                       f"(held-out bodies) among the study's shipped and generalist groups of at least "
                                       f"{GENERALIST_MIN_SEEDS} seeds")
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
    written, budget = _figures(study, folder), _budget_figures(study, folder)
    adapted = []
    if study.adaptation is not None:  # the adaptation study's curves (reporting.adaptation)
        adapted = figures.save_figure(adaptation_curves(study.adaptation.methods), folder / "adaptation_curves",
                                      formats=("png",), dpi=80)
    lines = markdown.document(study, [path.relative_to(output.parent) for path in written], manifest_name,
                              budget_figures={name: [path.relative_to(output.parent) for path in paths]
                                              for name, paths in budget.items()},
                              adaptation_figure=adapted[0].relative_to(output.parent) if adapted else None)
    output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(output, "\n".join(lines) + "\n")
    return [output, *written, *(path for paths in budget.values() for path in paths), *adapted]


def _budget_figures(study: Study, folder: Path) -> dict[str, list[Path]]:
    """The paper's Figures 6, 7a and 7b for each paper-budget group's selected seed, and Figure 8
    of those groups together when there are several: group name ("" for Figure 8) -> PNGs."""
    written: dict[str, list[Path]] = {}
    groups = budget_groups(study)
    for group in groups:
        selected = group.selected
        at = kinetics(selected)
        name = f"{group.name} s{selected.seed}"
        written[group.name] = _paper_figures(
            selected, name, f"{name}, generation {at.done} of {at.planned}",
            [folder / f"paper_budget_fig{figure}_{group.name}" for figure in ("6", "7a", "7b")])
    if len(groups) > 1:  # one panel: these groups share the paper's budget
        panels = [(f"the paper's budget: population {groups[0].runs[0].run.budget[0]}, "
                   f"{groups[0].runs[0].run.budget[1]} generations planned", [_series(group) for group in groups])]
        written[""] = figures.save_figure(figures.ablation_figure(panels), folder / "paper_budget_fig8",
                                          formats=("png",), dpi=80)
    return written


def _paper_figures(selected: RunResult, name: str, kinetics_name: str, stems: list[Path]) -> list[Path]:
    """The paper's Figures 6, 7a and 7b of one run, at ``stems``: its fitness kinetics, its best's
    fitness on the six bodies, and its training vs test bodies."""
    six = selected.report.only([body for body in SIX if body in selected.report.bodies])
    drawn = (figures.kinetics_figure(selected.run.generations, f"Fitness kinetics: {kinetics_name}"),
             figures.per_body_figure(six, f"Fitness per body: {name}"),
             figures.groups_figure(selected.report, f"Training vs test bodies: {name}"))
    return [path for figure, stem in zip(drawn, stems) for path in figures.save_figure(figure, stem, formats=("png",), dpi=80)]


def _figures(study: Study, folder: Path) -> list[Path]:
    written: list[Path] = []
    ablation = [(group.runs[0].run.budget, _series(group)) for group in study.groups
                if group.role in ("shipped", "baseline") and group.name not in study.paper_budget]  # those have their own
    if ablation:
        written += figures.save_figure(figures.ablation_figure(figures.budget_panels(ablation)),
                                       folder / "fig8_ablation", formats=("png",), dpi=80)
    goal = study.group(study.goal)
    selected = goal.selected
    written += _paper_figures(selected, goal.name, goal.name, [
        folder / f"{figure}_{goal.name}" for figure in ("fig6_kinetics", "fig7a_per_body", "fig7b_train_test")])
    for group in study.role("shipped") + study.role("baseline"):
        written += figures.save_figure(
            figures.displacement_figure(group.selected.report, f"Forward displacement: {group.label}"),
            folder / f"displacement_{group.name}", formats=("png",), dpi=80)
    if study.transfer_groups:
        pools: dict[str, dict] = {}
        for group in study.transfer_groups:
            first = group.runs[0].run
            pools.setdefault(f"{', '.join(first.best.training_bodies)} ({len(first.pool)})", {})[group.name] = (
                first.controller_name, held_out_scores(group))
        written += figures.save_figure(figures.transfer_figure(pools, study.transfer_set),
                                       folder / "transfer_held_out", formats=("png",), dpi=80)
        by_kind: dict[str, list[Group]] = {}
        for group in study.transfer_groups:
            by_kind.setdefault(group.runs[0].run.controller_name, []).append(group)
        best = {kind: max(groups, key=held_out_median) for kind, groups in by_kind.items()}  # the first on a tie
        kinds = {kind: (group.name, held_out_scores(group)) for kind, group in best.items()}
        written += figures.save_figure(figures.summary_figure(kinds, study.transfer_set),
                                       folder / "summary_held_out", formats=("png",), dpi=100)
    return written


def _series(group: Group) -> figures.Series:
    return figures.Series(group.name, group.runs[0].run.controller_name, [result.run.generations for result in group.runs])


