"""``decloco demo``: the tool's main job end to end, in a coffee break on a laptop.

Trains the demo preset (SNES on implicitfast physics, judged on RK4: 9 min 13 s in all, measured on
a fresh clone of a 2-core machine), then writes into the run directory what a researcher looks at: the evaluation on
every standard body, the paper's figures, and a video of the gait on a body the controller never
saw; at the end, one line sets the new controller beside the shipped ``models/decloco.json`` on
the same six bodies. Each step is the command of the same name.
"""

from __future__ import annotations

import json
import os
from datetime import datetime
from pathlib import Path

import click

from decloco.atomic import atomic_write_text
from decloco.api import evaluate as measure
from decloco.cli.evaluate import print_report, solution_title, wide_console
from decloco.cli.options import every_core_if_zero, threads_option
from decloco.cli.plot import plot
from decloco.cli.render import render
from decloco.cli.train import train_command
from decloco.errors import UserError
from decloco.evolution.config import PRESETS
from decloco.models import shipped_path
from decloco.reporting.runs import load_solution

UNSEEN_BODY = "gecko"  # a test body: the demo, quick, study and paper presets never train on it
SIX = ("babya", "insect", "spider", "ant", "babyb", "gecko")  # the paper's training and test bodies
WALKS_M = 0.25  # a body "walks" in the closing line when its median dx reaches this
SHIPPED = shipped_path("decloco")  # in the package: an installed decloco has it too


def register(cli: click.Group) -> None:
    cli.add_command(demo)


@click.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Run directory (default: runs/demo-<timestamp>).")
@click.option("--preset", type=click.Choice(PRESETS), default="demo", show_default=True,
              help="Training preset (smoke: under a minute, to try the pipeline).")
@threads_option()
@click.pass_context
def demo(ctx: click.Context, out: Path | None, preset: str, threads: int | None) -> None:
    """Train the demo preset, evaluate it, plot the figures, film the gait on an unseen body and set
    it beside the shipped model."""
    from decloco.evolution.rundir import check_new_run_directory

    out = out or Path("runs") / f"demo-{datetime.now():%Y%m%d-%H%M%S}"
    # Everything a later step needs is checked before minutes of training (the options are, by their types).
    check_new_run_directory(out)
    gl = os.environ.get("MUJOCO_GL", "").strip().lower()
    if gl and gl not in ("egl", "osmesa", "glfw", "glx"):  # the backends decloco.reporting.video opens
        raise UserError(f"MUJOCO_GL={gl!r}: use egl or osmesa, or unset it, to film the gait without a display")
    ctx.invoke(train_command, preset=preset, out=out, threads=threads)
    threads = every_core_if_zero(threads)
    click.echo("\nEvaluating the best solution on every standard body ...")
    solution = load_solution(out)
    report = measure(solution, "all", threads=threads)  # decloco evaluate's defaults: 16 perturbed episodes
    atomic_write_text(out / "evaluation.json", json.dumps(report.to_json()))
    print_report(report.only([name for name in report.bodies if report.bodies[name].group in ("train", "test")]),
                 solution_title(solution), wide_console())
    click.echo("Plotting the figures ...")
    ctx.invoke(plot, runs=(str(out),), out=out / "figures", threads=threads)
    click.echo(f"Filming the gait on {UNSEEN_BODY}, one of the paper's test bodies ...")
    ctx.invoke(render, source=str(out), body=UNSEEN_BODY, output=out / f"{UNSEEN_BODY}.mp4")
    click.echo(
        f"\nDone. In {out}/:\n"
        f"  best.json           the trained controller (decloco evaluate / render read it)\n"
        f"  generations.csv     one row per generation\n"
        f"  evaluation.json     every body's fitness terms and displacement\n"
        f"  figures/            the paper's Figures 6, 7a, 7b and 8 (PNG and PDF)\n"
        f"  {UNSEEN_BODY}.mp4           the gait on {UNSEEN_BODY} (unseen in training with the {preset} preset)"
    )
    click.echo(beside_the_shipped_model(report, threads))


def beside_the_shipped_model(report, threads: int | None) -> str:
    """One line: this run's median dx on the paper's six bodies beside the shipped model's, measured
    the same way (the same episodes: decloco evaluate's defaults, on RK4)."""
    six = [name for name in SIX if name in report.bodies]
    ours = [float(report.bodies[name].median("displacement_x")[0]) for name in six]
    line = (f"\nBeside the shipped model, median dx over {report.repeats} micro-perturbed episodes on "
            f"{report.simulation.physics}: this run " + ", ".join(f"{name} {dx:+.2f}" for name, dx in zip(six, ours))
            + f" m ({sum(dx >= WALKS_M for dx in ours)} of {len(six)} at {WALKS_M:g} m)")
    shipped = measure(SHIPPED, ",".join(six), repeats=report.repeats, seed=report.seed, threads=threads,
                      simulation=report.simulation)
    theirs = [float(shipped.bodies[name].median("displacement_x")[0]) for name in six]
    return (line + "; models/decloco.json " + ", ".join(f"{dx:+.2f}" for dx in theirs)
            + f" m ({sum(dx >= WALKS_M for dx in theirs)} of {len(six)})")
