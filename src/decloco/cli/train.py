"""``decloco train``: learn one controller for the training bodies with PGPE + ClipUp.

    decloco train [--preset paper|demo|quick|smoke|study] [--config FILE] [--controller decloco|scn0|mlp4]
                  [--bodies a,b,...] [--generations N] [--popsize N] [--seed S] [--threads N]
                  [--out RUN_DIR] [--resume RUN_DIR] [--ray-address ADDR] [--actors N]
                  [--log tensorboard|mlflow|wandb ...]   (experiment trackers, docs/trackers.md)
"""

from __future__ import annotations

import datetime
import math
import time
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn

from decloco.cli.options import ControllerChoice, backend_options
from decloco.errors import UserError
from decloco.evolution import PRESETS, GenerationStats, Observer, RunInfo, load_config
from decloco.evolution.config import Config
from decloco.evolution.records import Selection
from decloco.evolution.schedule import measured_bodies

# Flags that set a [run] key, and the key.
RUN_FLAGS = {"controller": "controller", "bodies": "bodies", "generations": "generations", "popsize": "popsize",
             "seed": "seed", "threads": "threads", "actors": "actors"}
RESUME_FLAGS = ("generations", "threads", "actors", "ray_address")  # what a resumed run may change

SHOWN_BODIES = 8  # a longer pool is named by its sets in the first line of a run


def register(cli: click.Group) -> None:
    cli.add_command(train_command)


@click.command("train")
@click.option("--preset", type=click.Choice(PRESETS), default=None,
              help=f"Settings to start from: {', '.join(PRESETS)} (paper: 254 x 400, the paper's). Default: paper.")
@click.option("--config", "config_file", type=click.Path(dir_okay=False, path_type=Path), default=None,
              help="Your own TOML file: its values override the preset's, key by key within each section.")
@click.option("--controller", type=ControllerChoice(), default=None, help="The controller to train.")
@click.option("--bodies", default=None, metavar="A,B,...", help="Training bodies: standard names or body files.")
@click.option("--generations", type=int, default=None, help="Generations (with --resume: the total to reach).")
@click.option("--popsize", type=int, default=None, help="Population size (even: symmetric sampling).")
@click.option("--seed", type=int, default=None, help="Seed of everything random in the run.")
@click.option("--threads", type=int, default=None, help="Simulation threads (0: every core; per actor: cores // actors).")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Run directory to create (default: runs/<preset>-<controller>-<time>).")
@click.option("--resume", "resume_dir", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Continue the run in this directory exactly where its checkpoint left it.")
@click.option("--ray-address", default=None, metavar="ADDR",
              help="Join this Ray cluster (default: $RAY_ADDRESS, else a private local one). Needs --actors.")
@click.option("--actors", type=int, default=None, help="Ray actors evaluating the population (0: none).")
@click.option("--log", "log", multiple=True, metavar="TRACKER[,TRACKER]",
              help="Also log to these experiment trackers: tensorboard, mlflow, wandb (repeatable; "
                   "sets [run] log; files in the run directory: docs/trackers.md).")
@backend_options
def train_command(preset, config_file, controller, bodies, generations, popsize, seed, threads, out, resume_dir,
                  ray_address, actors, log, backend, warp_device) -> None:
    """Train one controller, shared by every hinge, on the training bodies; write a run directory."""
    given = {"preset": preset, "config": config_file, "controller": controller, "bodies": bodies,
             "generations": generations, "popsize": popsize, "seed": seed, "threads": threads, "out": out,
             "ray_address": ray_address, "actors": actors, "backend": backend, "warp_device": warp_device}
    from decloco.evolution.runner import resume, train  # loads torch and EvoTorch: only when training
    from decloco.trackers import make_trackers

    display = ProgressDisplay(Console())
    logs = [name.strip() for value in log for name in value.split(",") if name.strip()]
    if resume_dir is not None:
        fixed = [name for name, value in given.items() if value is not None and name not in RESUME_FLAGS]
        if fixed:
            flags = ", ".join("--" + name.replace("_", "-") for name in fixed)
            raise UserError(f"--resume continues {resume_dir} with its own settings: {flags} cannot change them "
                            "(only --generations, --threads, --actors, --ray-address can)")
        changes = {key: value for key, value in (("generations", generations), ("threads", threads),
                                                 ("actors", actors)) if value is not None}
        trackers = make_trackers(_resumed_trackers(resume_dir, logs))
        try:
            resume(resume_dir, generations=generations, threads=threads, actors=actors, ray_address=ray_address,
                   observers=(display, *trackers))
        except UserError as error:
            raise _named_after_flag(error, changes) from None
        return

    overrides = {key: given[flag] for flag, key in RUN_FLAGS.items() if given[flag] is not None}
    if logs:
        overrides["log"] = logs
    if "bodies" in overrides:
        overrides["bodies"] = [name.strip() for name in overrides["bodies"].split(",") if name.strip()]
    sections = {"run": overrides} if overrides else {}
    placement = {key: value for key, value in (("backend", backend), ("warp_device", warp_device)) if value is not None}
    if placement:
        sections["simulation"] = placement
    try:
        config = load_config(preset=preset or "paper", config_file=config_file, overrides=sections or None)
    except UserError as error:
        raise _named_after_flag(error, overrides) from None
    try:
        trackers = make_trackers(config.run.log)  # each library imports, before anything is written
    except UserError as error:
        raise _named_after_flag(error, overrides) from None
    if out is None:
        out = default_run_directory(preset or "paper", config_file, config.run.controller)
    train(config, out, ray_address=ray_address, observers=(display, *trackers))


def _resumed_trackers(run: Path, logs: list[str]) -> tuple[str, ...]:
    """The trackers of the run to resume (its checkpoint's [run] log); --log may name them again,
    never another. A run that cannot be read is left to ``resume`` to refuse in its own words."""
    from decloco.trackers import recorded_trackers

    names = recorded_trackers(run)
    added = [name for name in dict.fromkeys(logs) if name not in names]
    if added:
        kept = ", ".join(names) or "none"
        raise UserError(f"--log: --resume keeps the trackers {run} was started with ({kept}); "
                        f"it cannot add {', '.join(added)}")
    return names


def default_run_directory(preset: str, config_file: Path | None, controller: str) -> Path:
    """runs/<preset or config file>-<controller>-<time>, made unique if that name is taken."""
    stem = config_file.stem if config_file is not None else preset
    return unique_run_directory(f"{stem}-{controller}")


def unique_run_directory(name: str) -> Path:
    """runs/<name>-<time>, with -2, -3, ... where that is taken."""
    base = Path("runs") / f"{name}-{datetime.datetime.now():%Y%m%d-%H%M%S}"
    path, count = base, 1
    while path.exists():
        count += 1
        path = base.with_name(f"{base.name}-{count}")
    return path


def _named_after_flag(error: UserError, overrides: dict) -> UserError:
    """A config error about a key set by a flag names the flag too."""
    message = str(error)
    for key in overrides:
        if message.startswith(f"[run] {key} ") or message.startswith(f"[run] {key}:"):
            return UserError(f"--{key}: {message}")
    return error


def _clock(seconds: float) -> str:
    if not math.isfinite(seconds) or seconds > 1e12:  # beyond what timedelta holds: ~30000 years
        return "?"
    return str(datetime.timedelta(seconds=round(seconds)))


# Relative cost of one physics step by integrator (benchmarks/RESULTS.md, section 6: implicitfast
# about 3x cheaper than RK4): the judge's share of the time left, until a centre check measures it.
STEP_COST = {"rk4": 3.0, "implicitfast": 1.0, "euler": 1.0}


class TimeLeft:
    """The time a run has left, from its first generation on: the generations still to run at the
    pace measured so far, plus the centre checks still due and the final selection, which run on
    the judge's physics ([judge]). Their pace is measured from the checks already made (the time
    between two generations beyond the generation itself and beyond what a generation without a
    check takes besides its own time: the run directory's and the trackers' writes), or, before
    any, is the training's pace scaled by ``STEP_COST``."""

    def __init__(self, config: Config):
        run, judge, training = config.run, config.judge_simulation, config.simulation
        measured = measured_bodies([body.name for body in config.bodies()], run.seed)
        self.total, self.every = run.generations, run.center_every
        self.candidates = run.candidates + (1 if config.adapt.adapting else 0)  # an adaptation measures its start too
        self.check_steps = len(measured) * run.select_repeats * judge.steps  # one solution's measure
        self.cost_ratio = STEP_COST.get(judge.integrator, 1.0) / STEP_COST.get(training.integrator, 1.0)
        self.generations = 0
        self.train_seconds = self.train_steps = 0.0
        self.judge_steps = 0
        self.checks_beyond: list[float] = []  # each check's time beyond its generation, writes included
        self.writes_seconds, self.writes_count = 0.0, 0  # time beyond generations without a check

    def add(self, stats: GenerationStats, interval: float) -> None:
        """``stats`` of a generation shown ``interval`` seconds after the one before (or the start)."""
        self.generations += 1
        self.train_seconds += stats.wall_seconds
        self.train_steps += stats.physics_steps
        beyond = max(0.0, interval - stats.wall_seconds)
        if stats.center_measure is not None:
            self.checks_beyond.append(beyond)
            self.judge_steps += self.check_steps
        elif self.generations > 1:  # the first one's time beyond it is the start of the run
            self.writes_seconds += beyond
            self.writes_count += 1

    def seconds(self, generation: int) -> float:
        if not self.generations or not self.train_steps:
            return math.nan
        writes = self.writes_seconds / self.writes_count if self.writes_count else 0.0
        per_step = self.train_seconds / self.train_steps
        judged_seconds = sum(max(0.0, beyond - writes) for beyond in self.checks_beyond)
        judge_per_step = judged_seconds / self.judge_steps if self.judge_steps else per_step * self.cost_ratio
        checks = (self.total // self.every - generation // self.every) if self.every else 0
        judged = (checks + self.candidates) * self.check_steps
        per_generation = self.train_seconds / self.generations + writes
        return (self.total - generation) * per_generation + judged * judge_per_step


class ProgressDisplay(Observer):
    """A rich progress bar per generation on a terminal; one plain line per generation otherwise."""

    def __init__(self, console: Console):
        self.console = console
        self.progress: Progress | None = None
        self.task = None
        self.session_generations = 0
        self.started_at = 0.0
        self.shown_at = 0.0
        self.time_left: TimeLeft | None = None

    def started(self, info: RunInfo) -> None:
        run = info.config.run
        self.info = info
        self.started_at = self.shown_at = time.perf_counter()
        self.time_left = TimeLeft(info.config)
        if info.done >= info.total:
            return
        threads = f"{info.engine_threads} threads in {info.where}" if info.engine_threads else info.where
        action = f"resuming at generation {info.done + 1}" if info.done else "training"
        bodies = [body.name for body in info.config.bodies()]
        if len(bodies) > SHOWN_BODIES:  # a pool: what it was named by, not every body
            drawn = f", {run.bodies_per_generation} per generation" if run.bodies_per_generation else ""
            bodies = [f"{len(bodies)} bodies ({', '.join(run.bodies)}{drawn})"]
        self.console.print(
            f"{action} {run.controller} on {', '.join(bodies)}: popsize {run.popsize}, "
            f"{info.total} generations, seed {run.seed}, {threads} -> {info.path}",
            highlight=False, soft_wrap=True,
        )
        if self.console.is_terminal:
            self.progress = Progress(
                TextColumn("generation"), MofNCompleteColumn(), BarColumn(),
                TextColumn("best {task.fields[best]}  median {task.fields[median]}  "
                           "{task.fields[speed]} steps/s  left {task.fields[left]}"),
                console=self.console, transient=False,
            )
            self.progress.start()
            self.task = self.progress.add_task("train", total=info.total, completed=info.done,
                                               best="-", median="-", speed="-", left="?")

    def generation(self, stats: GenerationStats) -> None:
        now = time.perf_counter()
        self.session_generations += 1
        self.time_left.add(stats, now - self.shown_at)
        self.shown_at = now
        left = self.time_left.seconds(stats.generation)
        fields = dict(best=f"{stats.best:.4g}", median=f"{stats.median:.4g}",
                      speed=f"{stats.steps_per_second:,.0f}", left=_clock(left))
        if self.progress is not None:
            self.progress.update(self.task, completed=stats.generation, **fields)
        else:
            floor = f"  floor episodes {stats.floor_episodes}" if stats.floor_episodes else ""
            self.console.print(
                f"generation {stats.generation}/{self.info.total}  best {fields['best']}  median {fields['median']}  "
                f"best ever {stats.best_ever:.4g}  {fields['speed']} steps/s  {stats.wall_seconds:.1f} s  "
                f"left {fields['left']}{floor}", highlight=False, soft_wrap=True,
            )

    def selected(self, selection: Selection) -> None:
        if self.progress is not None:
            self.progress.stop()
            self.progress = None
        measure, chosen = selection.measure, selection.chosen
        scores = ", ".join(f"{label} {fitness:.4g}" for label, fitness in zip(selection.labels, measure.fitness))
        self.console.print(
            f"selection on {measure.repeats} perturbed episodes per body (σ {measure.perturbation:g}): {scores}; "
            f"best.json is the {selection.labels[chosen]} (mean of per-body median dx "
            f"{measure.mean_median_displacement(chosen):+.3f} m)", highlight=False, soft_wrap=True)

    def finished(self, info: RunInfo, completed: bool) -> None:
        if self.progress is not None:
            self.progress.stop()
        if completed:
            if self.session_generations == 0:
                self.console.print(f"nothing to do: {info.path} already has its {info.total} generations "
                                   "(pass --generations to go further)", highlight=False, soft_wrap=True)
                return
            self.console.print(f"done in {_clock(time.perf_counter() - self.started_at)}: best solution in "
                               f"{info.path / 'best.json'}", highlight=False, soft_wrap=True)
        elif not info.resume_told:  # a RunStopped's one line already says it
            Console(stderr=True).print(f"stopped; continue with: decloco train --resume {info.path}",
                                       highlight=False, soft_wrap=True)
