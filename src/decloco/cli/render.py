"""``decloco render RUN_DIR|PARAMS_FILE --body BODY -o FILE.mp4|FILE.gif``."""

from __future__ import annotations

import dataclasses
import math
import re
from pathlib import Path

import click

from decloco.bodies import resolve_body
from decloco.errors import UserError
from decloco.reporting.runs import load_solution


def register(cli: click.Group) -> None:
    cli.add_command(render)


@click.command()
@click.argument("source", metavar="RUN_DIR|PARAMS_FILE")
@click.option("--body", required=True, help="The body to film: a standard name or a body file.")
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Video to write: .mp4 (H.264) or .gif.")
@click.option("--seconds", type=float, help="Episode length (default: the run's).")
@click.option("--size", default="640x480", show_default=True, metavar="WxH", help="Frame size in pixels.")
@click.option("--fps", type=float, default=30.0, show_default=True, help="Frames per second.")
@click.option("--threads", type=int, default=1, show_default=True, help="Simulation threads.")
def render(source, body, output, seconds, size, fps, threads) -> None:
    """Film a solution on BODY, headless, from a camera that follows the robot."""
    from decloco.reporting.video import render_video  # sets up headless OpenGL: only when filming

    solution = load_solution(source)
    robot_body = resolve_body(body)
    simulation = solution.simulation
    if seconds is not None:
        if not (seconds > 0 and math.isfinite(seconds)):
            raise UserError(f"--seconds must be a positive number, got {seconds}")
        simulation = dataclasses.replace(simulation, seconds=seconds)
    if threads < 1:
        raise UserError(f"--threads must be at least 1, got {threads}")
    written = render_video(solution.controller, solution.params, robot_body, output, simulation=simulation,
                           size=parse_size(size), fps=fps, threads=threads)
    note = " (the episode diverged: the robot was reset)" if written["diverged"] else ""
    click.echo(
        f"wrote {output}: {robot_body.name}, {written['frames']} frames at {fps:g} fps, "
        f"{written['size'][0]}x{written['size'][1]}, {simulation.seconds:g} s, "
        f"forward displacement {written['displacement_x']:+.3f} m{note}"
    )


def parse_size(text: str) -> tuple[int, int]:
    """(width, height) from 'WxH'."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise UserError(f"--size {text!r}: write it as WIDTHxHEIGHT, e.g. 640x480")
    return int(match.group(1)), int(match.group(2))
