"""A reproduction study: its run directories, read into ``docs/results.md``, figures and shipped models.

A study is a TOML manifest listing groups of run directories (paths relative to the
manifest), each group one configuration trained with one or more seeds::

    title = "DecLoco reproduction study"
    machine = "2 cores (Intel Xeon, shared), MuJoCo 4.0.1"
    goal = "decloco"                # the shipped group whose model the issue's goal is checked on

    [[group]]
    name = "decloco"                # shipped: models/decloco.json from its best seed
    role = "shipped"                # shipped | baseline | specialist | calibration
    label = "DecLoco, walking formulation"
    runs = ["walk-decloco-s0", "walk-decloco-s1"]
    note = "optional: one sentence for the fitness-study table"

Every run's best solution is re-run on all 22 standard bodies (plus any body it trained on)
with its own simulation and fitness settings, deterministically, so the same runs always give
the same document. Roles: ``shipped`` groups are the generalists whose best seed (highest
training fitness) is written to ``models/NAME.json`` with ``models/NAME.generations.csv``;
``baseline`` groups are reported beside them; ``specialist`` groups train on a single body and
are compared with the generalists on that body; every group appears in the fitness study.
"""

from __future__ import annotations

import math
import re
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from decloco.atomic import atomic_write_bytes, atomic_write_text
from decloco.bodies import TEST_BODIES, TRAIN_BODIES
from decloco.controllers import write_params
from decloco.errors import UserError
from decloco.reporting import figures
from decloco.reporting.evaluation import Report, evaluate_solutions, select_bodies
from decloco.reporting.runs import GENERATIONS_FILE, Run, load_run
from decloco.reporting.statistics import cliffs_delta, cohens_d, generalisation_ratio
from decloco.userfiles import read_user_text

ROLES = ("shipped", "baseline", "specialist", "calibration")
PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")
GOAL_DISTANCE_M = 0.25  # the issue's goal: every one of the six bodies moves this far along x
GOAL_RATIO = 0.70  # ... and the test bodies' mean is at least this share of the training bodies'
SIX = (*TRAIN_BODIES, *TEST_BODIES)


@dataclass
class RunResult:
    """One run directory and its best solution re-run on every body."""

    run: Run
    report: Report

    @property
    def seed(self) -> int:
        return int(self.run.best.metadata.get("config", {}).get("run", {}).get("seed", -1))

    @property
    def training_fitness(self) -> float:
        return float(self.run.generations["best_ever"][-1])

    def displacement(self, body: str) -> float:
        return float(self.report.bodies[body].mean("displacement_x")[0])

    def fitness(self, body: str) -> float:
        return float(self.report.bodies[body].mean("fitness")[0])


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
        """The seed with the highest training fitness: chosen without looking at the test bodies."""
        return max(self.runs, key=lambda result: result.training_fitness)

    def mean_displacement(self, body: str) -> float:
        return float(np.mean([result.displacement(body) for result in self.runs]))


@dataclass
class Study:
    title: str
    machine: str
    goal: str
    groups: list[Group]
    bodies: list[str]

    def group(self, name: str) -> Group | None:
        return next((group for group in self.groups if group.name == name), None)

    def role(self, role: str) -> list[Group]:
        return [group for group in self.groups if group.role == role]


def load_study(manifest: str | Path, *, threads: int | None = None) -> Study:
    """Read the manifest, load every run (all checked before any is simulated), re-run each best."""
    manifest = Path(manifest)
    if not manifest.exists():
        raise UserError(f"{manifest}: no such study manifest")
    text = read_user_text(manifest, "study manifest")
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"{manifest}: not valid TOML ({error})") from None
    unknown = set(document) - {"title", "machine", "goal", "group"}
    if unknown:
        raise UserError(f"{manifest}: unknown key {sorted(unknown)[0]!r} (known: title, machine, goal, group)")
    entries = document.get("group")
    if not isinstance(entries, list) or not entries:
        raise UserError(f"{manifest}: no [[group]] of runs")
    pending: list[tuple[Group, list[Run]]] = []
    names: set[str] = set()
    for index, entry in enumerate(entries, start=1):
        where = f"{manifest}: group {index}"
        if not isinstance(entry, dict):
            raise UserError(f"{where}: must be a table")
        unknown = set(entry) - {"name", "role", "label", "runs", "note"}
        if unknown:
            raise UserError(f"{where}: unknown key {sorted(unknown)[0]!r}")
        name, role = entry.get("name"), entry.get("role", "calibration")
        if not isinstance(name, str) or not name or name in names:
            raise UserError(f"{where}: needs a unique name, got {name!r}")
        if not PLAIN_NAME.fullmatch(name):  # it names files: models/NAME.json, results/displacement_NAME.png
            raise UserError(f"{where}: name {name!r} must be a plain file name (letters, digits, '.', '_', '-', "
                            "not starting with '.')")
        names.add(name)
        if role not in ROLES:
            raise UserError(f"{where} ({name}): role must be one of {', '.join(ROLES)}, got {role!r}")
        runs = entry.get("runs")
        if not isinstance(runs, list) or not runs or not all(isinstance(run, str) for run in runs):
            raise UserError(f"{where} ({name}): runs must be a non-empty list of run directories")
        places = [(manifest.parent / run).resolve() for run in runs]
        twice = next((run for index, run in enumerate(runs) if places[index] in places[:index]), None)
        if twice is not None:
            raise UserError(f"{where} ({name}): lists the run {twice!r} twice")
        loaded = [load_run(manifest.parent / run) for run in runs]
        controllers = {run.controller_name for run in loaded}
        if len(controllers) > 1:
            raise UserError(f"{where} ({name}): its runs train different controllers ({', '.join(sorted(controllers))})")
        group = Group(name, role, str(entry.get("label", name)), str(entry.get("note", "")))
        pending.append((group, loaded))
    goal = document.get("goal", "decloco")
    if "goal" not in document and goal not in names:
        raise UserError(f"{manifest}: no goal = \"GROUP\": name the shipped group the goal is checked on")
    if goal not in names:
        raise UserError(f"{manifest}: goal {goal!r} is not the name of a group")

    bodies = [body.name for body in select_bodies("all")]
    for _, loaded in pending:
        bodies += [name for run in loaded for name in run.best.training_bodies if name not in bodies]
    every_body = select_bodies(",".join(bodies))
    groups = []
    for group, loaded in pending:
        for run in loaded:
            best = run.best
            report = evaluate_solutions(best.controller, best.params[None], every_body,
                                        simulation=best.simulation, fitness=best.fitness,
                                        training=best.training_bodies, threads=threads)
            group.runs.append(RunResult(run, report))
        groups.append(group)
    return Study(str(document.get("title", "Reproduction study")), str(document.get("machine", "not recorded")),
                 goal, groups, bodies)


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
            "selected_by": "highest training fitness (best_ever) among the group's seeds",
        })
        atomic_write_bytes(csv, (selected.run.path / GENERATIONS_FILE).read_bytes())
        written += [target, csv]
    return written


def write_results(study: Study, output: Path, *, manifest_name: str) -> list[Path]:
    """``output`` (markdown) and its PNG figures in ``output``'s folder under ``results/``."""
    folder = output.parent / "results"
    written = _figures(study, folder)
    lines = _document(study, [path.relative_to(output.parent) for path in written], manifest_name)
    output.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(output, "\n".join(lines) + "\n")
    return [output, *written]


def goal_check(group: Group) -> dict:
    """The issue's goal on a group's selected model: per-body dx on the six bodies, ratio, verdict."""
    result = group.selected
    dx = {body: result.displacement(body) for body in SIX if body in result.report.bodies}
    train = [dx[body] for body in TRAIN_BODIES if body in dx]
    test = [dx[body] for body in TEST_BODIES if body in dx]
    ratio = generalisation_ratio(train, test)
    short = {body: value for body, value in dx.items() if value < GOAL_DISTANCE_M}
    met = len(dx) == len(SIX) and not short and ratio >= GOAL_RATIO
    return {"displacement_x": dx, "ratio": ratio, "short": short, "met": met}


# --- figures -------------------------------------------------------------------------------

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
    return written


# --- the document --------------------------------------------------------------------------

def _document(study: Study, figure_paths: list[Path], manifest_name: str) -> list[str]:
    lines = [f"# {study.title}", "",
             f"Generated by `decloco report {manifest_name}` from the run directories it lists; "
             "do not edit by hand, run the command again. Every number is a deterministic re-run "
             "(6 s unless a run trained otherwise, RK4 at 1 ms, torque-limited servos) of each run's "
             "best solution.", ""]
    lines += _goal_section(study)
    lines += ["## Figures", ""] + [f"![{path.stem}]({path.as_posix()})" for path in figure_paths] + [""]
    lines += _bodies_section(study)
    lines += _train_test_section(study)
    lines += _specialist_section(study)
    lines += _ablation_section(study)
    lines += _fitness_study_section(study)
    lines += _compute_section(study)
    lines += _discussion(study)
    return lines


def _goal_section(study: Study) -> list[str]:
    group = study.group(study.goal)
    check = goal_check(group)
    dx = check["displacement_x"]
    lines = ["## The goal", "",
             f"`decloco evaluate models/{group.name}.json --bodies {','.join(SIX)}`: each of the six bodies "
             f"moves at least {GOAL_DISTANCE_M} m along x in 6 s, and the test bodies' mean displacement is "
             f"at least {GOAL_RATIO:.0%} of the training bodies'. Model: `{group.selected.run.name}` "
             f"({group.label}).", "",
             _row(*dx, "test / train"), "|" + "---:|" * (len(dx) + 1),
             _row(*(f"{value:+.3f}" for value in dx.values()), _ratio(check["ratio"])), ""]
    if check["met"]:
        lines += ["**Met.**", ""]
    else:
        missing = [f"{body} by {GOAL_DISTANCE_M - value:.3f} m" for body, value in check["short"].items()]
        ratio_gap = "" if not check["ratio"] < GOAL_RATIO else (
            f"; the test/train ratio is {_ratio(check['ratio'])}, {GOAL_RATIO - check['ratio']:.2f} short")
        lines += [f"**Not met**: short of {GOAL_DISTANCE_M} m: {', '.join(missing) or 'none'}{ratio_gap}. "
                  "What was tried is in the fitness study below.", ""]
    return lines


def _bodies_section(study: Study) -> list[str]:
    shown = study.role("shipped") + study.role("baseline")
    lines = ["## All bodies", "",
             "Forward displacement dx (m, 6 s) of each group's selected model (the seed with the highest "
             "training fitness), and in brackets the mean over the group's seeds. Fitness is each body's "
             "F under the group's own training formulation. Sets: train = trained on, test = the paper's "
             "unseen test bodies, other = the remaining standard bodies.", ""]
    lines += [_row("body", "set", *(f"{g.name} dx" for g in shown), *(f"{g.name} F" for g in shown)),
              "|---|---|" + "---:|" * (2 * len(shown))]
    goal_training = study.group(study.goal).selected.run.best.training_bodies
    for body in study.bodies:
        present = [group for group in shown if body in group.selected.report.bodies]
        dx = [f"{g.selected.displacement(body):+.3f} ({g.mean_displacement(body):+.3f})" if g in present else ""
              for g in shown]
        fitness = [f"{g.selected.fitness(body):+.3f}" if g in present else "" for g in shown]
        lines.append(_row(body, _set(body, goal_training), *dx, *fitness))
    lines.append("")
    return lines


def _train_test_section(study: Study) -> list[str]:
    lines = ["## Training vs test bodies", "",
             "Per group, pooled over its seeds: mean dx on the training and on the test bodies, their "
             "ratio, and the effect sizes of test against training (Cohen's d, Cliff's δ; positive means "
             "the unseen bodies do better) for dx and for fitness.", "",
             "| group | seeds | train dx | test dx | test / train | d (dx) | δ (dx) | d (F) | δ (F) |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for group in study.role("shipped") + study.role("baseline"):
        stats = _train_test(group)
        ratio = _ratio(stats["ratio"]) if stats["train_dx"] > 0 else "n/a (train dx ≤ 0)"
        lines.append(f"| {group.name} | {len(group.runs)} | {stats['train_dx']:+.3f} | {stats['test_dx']:+.3f} | "
                     f"{ratio} | {_num(stats['d_dx'])} | {_num(stats['delta_dx'])} | "
                     f"{_num(stats['d_f'])} | {_num(stats['delta_f'])} |")
    lines.append("")
    return lines


def _train_test(group: Group) -> dict:
    train_dx, test_dx, train_f, test_f = [], [], [], []
    for result in group.runs:
        training = result.run.best.training_bodies
        for body in training:
            train_dx.append(result.displacement(body))
            train_f.append(result.fitness(body))
        for body in TEST_BODIES:
            if body not in training:
                test_dx.append(result.displacement(body))
                test_f.append(result.fitness(body))
    return {"train_dx": float(np.mean(train_dx)), "test_dx": float(np.mean(test_dx)),
            "ratio": generalisation_ratio(train_dx, test_dx),
            "d_dx": cohens_d(train_dx, test_dx), "delta_dx": cliffs_delta(train_dx, test_dx),
            "d_f": cohens_d(train_f, test_f), "delta_f": cliffs_delta(train_f, test_f)}


def _specialist_section(study: Study) -> list[str]:
    specialists = study.role("specialist")
    if not specialists:
        return []
    generalists = study.role("shipped")
    lines = ["## Generalist vs specialist", "",
             "A specialist is the same controller trained on one test body alone with the same budget. "
             "Gap = specialist dx − generalist dx on that body (means over seeds).", "",
             _row("body", "specialist", "specialist dx", *(f"{g.name} dx | gap" for g in generalists)),
             "|---|---|---:|" + "---:|---:|" * len(generalists)]
    for group in specialists:
        for body in group.runs[0].run.best.training_bodies:
            own = group.mean_displacement(body)
            theirs = [generalist.mean_displacement(body) for generalist in generalists]
            lines.append(_row(body, group.name, f"{own:+.3f}",
                              *(f"{value:+.3f} | {own - value:+.3f}" for value in theirs)))
    lines.append("")
    return lines


def _ablation_section(study: Study) -> list[str]:
    lines = ["## Ablation: the three controllers", "",
             "Mean ± standard deviation over seeds. Training fitness is the best found in the run under "
             "the group's own formulation; dx counts are over all bodies listed above.", "",
             "| group | controller | parameters | seeds | training fitness | train dx | test dx | "
             f"all-body dx | bodies ≥ {GOAL_DISTANCE_M} m |",
             "|---|---|---:|---:|---:|---:|---:|---:|---:|"]
    for group in study.role("shipped") + study.role("baseline"):
        fitness = [result.training_fitness for result in group.runs]
        train = [np.mean([r.displacement(b) for b in r.run.best.training_bodies]) for r in group.runs]
        test = [np.mean([r.displacement(b) for b in TEST_BODIES]) for r in group.runs]
        everything = _seed_means(group, study)
        walking = [sum(r.displacement(b) >= GOAL_DISTANCE_M for b in study.bodies) for r in group.runs]
        controller = group.runs[0].run.best.controller
        lines.append(f"| {group.name} | {controller.name} | {controller.num_params} | {len(group.runs)} | "
                     f"{_mean_sd(fitness)} | {_mean_sd(train)} | {_mean_sd(test)} | {_mean_sd(everything)} | "
                     f"{_mean_sd(walking, 1)} of {len(study.bodies)} |")
    lines.append("")
    return lines


def _fitness_study_section(study: Study) -> list[str]:
    lines = ["## Fitness study: every configuration tried", "",
             "Each row is one group of runs (docs/fitness-study.md tells the story). F: D = w_d·dx² "
             "(squared) or w_d·dx (forward); F = D − w_m·M − w_a·σ_A; aggregated over the training bodies "
             "by min or mean. Init: the interval the initial centre is drawn from; radius σ0 and ClipUp's v_max as trained. Outcome: the selected "
             "seed's dx on its training bodies and the mean over the test bodies.", "",
             "| group | role | formulation | init | radius | ClipUp v_max | popsize × generations | seeds | "
             "training dx (min … max) | test dx | note |",
             "|---|---|---|---|---:|---:|---|---:|---|---:|---|"]
    for group in study.groups:
        selected = group.selected
        best = selected.run.best
        config = best.metadata.get("config", {})
        optimizer, run = config.get("optimizer", {}), config.get("run", {})
        f = best.fitness
        formulation = (f"{f.distance} w_d {f.distance_weight:g}, w_m {f.movement_weight:g}, "
                       f"w_a {f.asymmetry_weight:g}, {f.aggregate}"
                       + (f", warm-up {f.movement_warmup}" if f.movement_warmup else ""))
        train = [selected.displacement(body) for body in best.training_bodies]
        test = [selected.displacement(body) for body in TEST_BODIES if body not in best.training_bodies]
        generations = len(selected.run.generations["generation"])
        lines.append(
            f"| {group.name} | {group.role} | {formulation} | ({optimizer.get('init_low', '?')}, "
            f"{optimizer.get('init_high', '?')}) | {optimizer.get('radius_init', '?')} | "
            f"{_num(optimizer.get('max_speed', math.nan), '.3f')} | "
            f"{run.get('popsize', '?')} × {generations} | {len(group.runs)} | "
            f"{min(train):+.3f} … {max(train):+.3f} | {np.mean(test) if test else math.nan:+.3f} | {group.note} |")
    lines.append("")
    return lines


def _compute_section(study: Study) -> list[str]:
    lines = ["## Compute", "", f"Machine: {study.machine}. Episodes = popsize × generations × training "
             "bodies; wall time is the training's own (generations.csv), not counting this report.", "",
             "| run | generations | episodes | physics steps | wall time |", "|---|---:|---:|---:|---:|"]
    totals = np.zeros(3)
    for group in study.groups:
        for result in group.runs:
            best = result.run.best
            generations = len(result.run.generations["generation"])
            popsize = int(best.metadata.get("config", {}).get("run", {}).get("popsize", 0))
            episodes = popsize * generations * len(best.training_bodies)
            steps = episodes * best.simulation.steps
            wall = float(np.nansum(result.run.generations.get("wall_seconds", np.zeros(1))))
            totals += (episodes, steps, wall)
            lines.append(f"| {result.run.name} | {generations} | {episodes:,} | {steps:,} | {_hours(wall)} |")
    lines += [f"| **total** | | {int(totals[0]):,} | {int(totals[1]):,} | {_hours(totals[2])} |", ""]
    return lines


def _discussion(study: Study) -> list[str]:
    """The paper's claims, each answered from the numbers above by a fixed rule stated with it."""
    goal = study.group(study.goal)
    check = goal_check(goal)
    stats = _train_test(goal)
    lines = ["## Which of the paper's claims hold", "",
             "Each verdict follows from the tables by the rule stated with it.", ""]
    train_dx = [goal.selected.displacement(body) for body in goal.selected.run.best.training_bodies]
    verdict = "holds" if min(train_dx) >= GOAL_DISTANCE_M else "does not hold"
    lines.append(f"- *One shared per-joint controller walks on every training body* (rule: each training body "
                 f"≥ {GOAL_DISTANCE_M} m): **{verdict}** for {goal.name}; the training bodies moved "
                 f"{min(train_dx):+.3f} to {max(train_dx):+.3f} m.")
    ratio = stats["ratio"]
    verdict = "holds" if ratio >= GOAL_RATIO and all(
        check["displacement_x"][b] >= GOAL_DISTANCE_M for b in TEST_BODIES) else "does not hold"
    lines.append(f"- *It transfers zero-shot to unseen bodies* (rule: both test bodies ≥ {GOAL_DISTANCE_M} m and "
                 f"test/train ≥ {GOAL_RATIO:.0%}): **{verdict}**; over {len(goal.runs)} seed(s) the test bodies "
                 f"reach {_ratio(ratio)} of the training bodies' mean dx (Cohen's d {_num(stats['d_dx'])}, "
                 f"Cliff's δ {_num(stats['delta_dx'])}).")
    scn0 = next((g for g in study.role("shipped") + study.role("baseline")
                 if g.runs[0].run.controller_name == "scn0"), None)
    if scn0 is not None:
        ours, theirs = _seed_means(goal, study), _seed_means(scn0, study)
        spread = max(np.std(ours), np.std(theirs), 1e-9)
        difference = float(np.mean(ours) - np.mean(theirs))
        verdict = "holds" if abs(difference) <= 2 * spread else "does not hold"
        lines.append(f"- *Neighbour inputs barely matter* (rule: the mean all-body dx of {goal.name} and "
                     f"{scn0.name} differ by at most twice the larger seed standard deviation): **{verdict}**; "
                     f"difference {difference:+.3f} m, seed sd {spread:.3f} m.")
    mlp = next((g for g in study.role("shipped") + study.role("baseline")
                if g.runs[0].run.controller_name == "mlp4"), None)
    if mlp is not None:
        ours, theirs = _seed_means(goal, study), _seed_means(mlp, study)
        verdict = "holds" if np.mean(ours) > np.mean(theirs) else "does not hold"
        lines.append(f"- *The SCN beats the MLP* (rule: higher mean all-body dx over seeds): **{verdict}**; "
                     f"{goal.name} {np.mean(ours):+.3f} m, {mlp.name} {np.mean(theirs):+.3f} m.")
    paper = next((g for g in study.role("baseline") if g.runs[0].run.best.fitness.distance == "squared"
                  and g.runs[0].run.best.fitness.movement_weight == 1.0), None)
    if paper is not None:
        moved = [paper.selected.displacement(b) for b in SIX]
        verdict = "walks" if min(abs(v) for v in moved) >= GOAL_DISTANCE_M else "does not walk"
        lines.append(f"- *The paper's exact fitness* (3·dx² − M − σ_A, min) at this budget **{verdict}** "
                     f"(rule: |dx| ≥ {GOAL_DISTANCE_M} m on all six bodies): |dx| from "
                     f"{min(abs(v) for v in moved):.3f} to {max(abs(v) for v in moved):.3f} m.")
    for group in study.role("specialist"):
        for body in group.runs[0].run.best.training_bodies:
            gap = group.mean_displacement(body) - goal.mean_displacement(body)
            lines.append(f"- On {body} the specialist {group.name} moves {gap:+.3f} m more than the generalist "
                         f"{goal.name} (means over seeds).")
    lines.append("")
    return lines


def _seed_means(group: Group, study: Study) -> list[float]:
    return [float(np.mean([r.displacement(b) for b in study.bodies])) for r in group.runs]


def _row(*cells: str) -> str:
    """One markdown table row."""
    return "| " + " | ".join(cells) + " |"


def _set(body: str, training: Sequence[str]) -> str:
    return "train" if body in training else "test" if body in TEST_BODIES else "other"


def _mean_sd(values, digits: int = 3) -> str:
    values = np.asarray(values, dtype=float)
    if values.size < 2:
        return f"{values.mean():.{digits}f}"
    return f"{values.mean():.{digits}f} ± {values.std(ddof=1):.{digits}f}"


def _num(value: float, form: str = "+.2f") -> str:
    return "n/a" if not math.isfinite(value) else f"{value:{form}}"


def _ratio(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.0%}"


def _hours(seconds: float) -> str:
    return f"{seconds / 3600:.2f} h" if seconds >= 3600 else f"{seconds / 60:.1f} min"
