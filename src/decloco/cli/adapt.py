"""``decloco adapt``: a trained controller searched on a new body for a short budget.

    decloco adapt SOURCE --body B[,B...] [--out RUN_DIR] [--space body|all] [--radius R]
                  [--generations N] [--popsize N] [--seed S] [--threads N] [--log TRACKER]

SOURCE is a run directory, a params file, or a shipped model's name (``generalist``, ``wave``,
...). The run directory is an ordinary run's: ``decloco evaluate``, ``render``, ``view``,
``plot`` and ``train --resume`` read it (docs/adaptation.md).
"""

from __future__ import annotations

import re
from pathlib import Path

import click
from rich.console import Console

from decloco.cli.options import FloatRange, IntRange
from decloco.controllers.adaptation import DEFAULT_RADIUS, DEFAULT_SPACE, SPACES
from decloco.errors import UserError


def register(cli: click.Group) -> None:
    cli.add_command(adapt_command)


@click.command("adapt")
@click.argument("source")
@click.option("--body", "bodies", required=True, metavar="B[,B...]",
              help="The new body or bodies: standard names, body files, gen-S-IIII, a folder, any body set.")
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Run directory to create (default: runs/adapt-<source>-<body>-<time>).")
@click.option("--space", type=click.Choice(sorted(SPACES, key=lambda name: name != DEFAULT_SPACE)), default=None,
              help=f"What is searched around the start: body (a turn of the frame it reads poses in, in rad; a phase "
                   f"offset per sinusoid, in rad; the log of an amplitude scale: 18 numbers for the SCN, a turn "
                   f"alone for MLP-4, none for cpg) or all (every parameter). Default: {DEFAULT_SPACE}.")
@click.option("--radius", type=FloatRange(min=0, min_open=True), default=None,
              help="The search's initial spread around the start: the norm of its standard deviations over the "
                   f"searched numbers. Default: {', '.join(f'{space} {radius:g}' for space, radius in DEFAULT_RADIUS.items())}.")
@click.option("--generations", type=IntRange(min=1), default=None,
              help="Generations of the search (default: the adapt preset's 16, under 2 minutes on 2 cores "
                   "for a 10-hinge body).")
@click.option("--popsize", type=IntRange(min=2), default=None, help="Solutions per generation (default 32).")
@click.option("--seed", type=IntRange(min=0), default=None, help="Seed of everything random in the search (default 0).")
@click.option("--threads", type=IntRange(min=0), default=None, help="Simulation threads (default 0: every core).")
@click.option("--log", "log", multiple=True, metavar="TRACKER[,TRACKER]",
              help="Also log to these experiment trackers: tensorboard, mlflow, wandb (docs/trackers.md).")
def adapt_command(source, bodies, out, space, radius, generations, popsize, seed, threads, log) -> None:
    """Adapt a trained controller to a new body: a short search on it, starting from SOURCE.

    SOURCE: a run directory, a params file, or a shipped model (generalist, wave, decloco, scn0,
    mlp4). The search is SNES on implicitfast physics, paid for walking forward (+x, the walking
    formulation, mean over the bodies), with the source's own control period and servos; RK4
    judges: best.json is the best of the final centre, the best samples of the search and the
    start itself, on the same 16 perturbed RK4 episodes per body (so never worse than the start
    there). Continue a stopped adaptation with decloco train --resume RUN_DIR.
    """
    from decloco.api import adaptation_config
    from decloco.cli.train import ProgressDisplay
    from decloco.evolution.rundir import check_new_run_directory
    from decloco.evolution.runner import train
    from decloco.trackers import make_trackers

    logs = [name.strip() for value in log for name in value.split(",") if name.strip()]
    if out is not None:
        check_new_run_directory(out, resume="or continue a stopped adaptation with decloco train")
    try:
        config = adaptation_config(source, bodies, space=space, radius=radius, generations=generations,
                                   popsize=popsize, seed=seed, threads=threads, log=logs)
        trackers = make_trackers(config.run.log)
    except UserError as error:
        raise _named_after_flag(error) from None
    if out is None:
        out = default_adapt_directory(source, [body.name for body in config.bodies()])
    searched = config.search_space()
    console = Console()
    console.print(f"adapting {source} ({config.run.controller}) in the {config.adapt.space} space: "
                  f"{searched.size} parameters around its own, radius {config.optimizer.radius_init:g}; "
                  f"search on {config.simulation.physics}, judged on {config.judge_simulation.physics}",
                  highlight=False, soft_wrap=True)
    train(config, out, observers=(ProgressDisplay(console), *trackers))


# The settings adapt's flags set, and the flag that names each in an error.
FLAGS = {"[run] bodies": "--body", "[run] log": "--log", "[run] threads": "--threads", "[run] popsize": "--popsize",
         "[run] seed": "--seed", "[run] generations": "--generations", "[adapt] space": "--space",
         "[optimizer] radius_init": "--radius"}


def _named_after_flag(error: UserError) -> UserError:
    """A config error about a setting a flag sets names the flag instead of the setting."""
    message = str(error)
    for key, flag in FLAGS.items():
        if message.startswith(key):
            return UserError(f"{flag}{message[len(key):]}")
    return error


def default_adapt_directory(source: str, bodies: list[str]) -> Path:
    """runs/adapt-<source>-<first body>-<time>, made unique if that name is taken."""
    from decloco.cli.train import unique_run_directory

    path = Path(source.rstrip("/"))
    if path.suffix == ".json" and path.stem == "best":  # a run's best.json: the run's name
        path = path.parent
    stem, body = (re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip(".") or fallback  # a file name: no "/", no ".."
                  for name, fallback in ((path.stem, "source"), (bodies[0], "body")))
    return unique_run_directory(f"adapt-{stem}-{body}")
