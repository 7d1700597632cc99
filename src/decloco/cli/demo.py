"""``decloco demo``: the tool's main job end to end, in minutes on a laptop.

Trains the quick preset, then writes into the run directory what a researcher looks at:
the evaluation on the training and test bodies, the paper's figures, and a video of the gait
on a body the controller never saw. Each step is the command of the same name.
"""

from __future__ import annotations

import contextlib
import io
import os
from datetime import datetime
from pathlib import Path

import click

from decloco.atomic import atomic_write_text
from decloco.cli.evaluate import evaluate
from decloco.cli.options import every_core_if_zero, threads_option
from decloco.cli.plot import plot
from decloco.cli.render import render
from decloco.cli.train import train_command
from decloco.errors import UserError
from decloco.evolution.config import PRESETS

UNSEEN_BODY = "gecko"  # a test body: the quick and paper presets never train on it


def register(cli: click.Group) -> None:
    cli.add_command(demo)


@click.command()
@click.option("--out", type=click.Path(file_okay=False, path_type=Path), default=None,
              help="Run directory (default: runs/demo-<timestamp>).")
@click.option("--preset", type=click.Choice(PRESETS), default="quick", show_default=True,
              help="Training preset (smoke: under a minute, to try the pipeline).")
@threads_option()
@click.pass_context
def demo(ctx: click.Context, out: Path | None, preset: str, threads: int | None) -> None:
    """Train the quick preset, evaluate it, plot the figures and film the gait on an unseen body."""
    from decloco.evolution.runner import check_new_run_directory

    out = out or Path("runs") / f"demo-{datetime.now():%Y%m%d-%H%M%S}"
    # Everything a later step needs is checked before minutes of training (the options are, by their types).
    check_new_run_directory(out)
    gl = os.environ.get("MUJOCO_GL", "").strip().lower()
    if gl and gl not in ("egl", "osmesa", "glfw", "glx"):  # the backends decloco.reporting.video opens
        raise UserError(f"MUJOCO_GL={gl!r}: use egl or osmesa, or unset it, to film the gait without a display")
    ctx.invoke(train_command, preset=preset, out=out, threads=threads)
    threads = every_core_if_zero(threads)
    click.echo("\nEvaluating the best solution on the training and test bodies ...")
    ctx.invoke(evaluate, source=str(out), bodies="train,test", threads=threads)
    report = io.StringIO()
    with contextlib.redirect_stdout(report):
        ctx.invoke(evaluate, source=str(out), bodies="all", threads=threads, as_json=True)
    atomic_write_text(out / "evaluation.json", report.getvalue())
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
        f"  {UNSEEN_BODY}.mp4           the gait on {UNSEEN_BODY} (unseen in training with the quick preset)"
    )
