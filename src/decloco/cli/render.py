"""``decloco render RUN_DIR|PARAMS_FILE --body BODY -o FILE.mp4|FILE.gif``."""

from __future__ import annotations

import re
from pathlib import Path

import click

from decloco.atomic import output_target
from decloco.bodies import resolve_body
from decloco.cli.options import (
    SECONDS, FloatRange, IntRange, backend_options, threads_option, with_backend, with_seconds,
)
from decloco.errors import UserError
from decloco.limits import MAX_FPS, MAX_FRAME_SIDE, MAX_PERTURBATION, MAX_REPEATS, check_memory
from decloco.reporting.runs import load_solution
from decloco.simulation import default_threads
from decloco.simulation.perturbation import DEFAULT_SIGMA


def register(cli: click.Group) -> None:
    cli.add_command(render)


@click.command()
@click.argument("source", metavar="RUN_DIR|PARAMS_FILE")
@click.option("--body", required=True, help="The body to film: a standard name or a body file.")
@click.option("-o", "--output", "output", required=True, type=click.Path(dir_okay=False, path_type=Path),
              help="Video to write: .mp4 (H.264) or .gif.")
@click.option("--seconds", type=SECONDS, help="Episode length (default: the run's).")
@click.option("--size", default="640x480", show_default=True, metavar="WxH", help="Frame size in pixels.")
@click.option("--fps", type=FloatRange(min=1.0, max=MAX_FPS), default=30.0, show_default=True,
              help=f"Frames per second (1 to {MAX_FPS:g}).")
@click.option("--median-of", "median_of", type=IntRange(min=1, max=MAX_REPEATS), metavar="K",
              help="Film the micro-perturbed episode of median forward displacement among the K that "
                   "`decloco evaluate --repeats K` measures (default: the unperturbed episode).")
@click.option("--perturb", type=FloatRange(min=0.0, max=MAX_PERTURBATION, min_open=True),
              help=f"With --median-of: the perturbation's σ in rad (default {DEFAULT_SIGMA:g}).")
@threads_option(default=1)
@backend_options
def render(source, body, output, seconds, size, fps, median_of, perturb, threads, backend, warp_device) -> None:
    """Film a solution on BODY, headless, from a camera that follows the robot."""
    from decloco.reporting.video import render_video  # sets up headless OpenGL: only when filming

    if perturb is not None and median_of is None:
        raise UserError("--perturb needs --median-of K: the unperturbed episode has no σ")
    perturb = DEFAULT_SIGMA if perturb is None else perturb
    solution = load_solution(source)
    robot_body = resolve_body(body)
    simulation = with_backend(with_seconds(solution.simulation, seconds), backend, warp_device)
    width, height = parse_size(size)
    output_target(output)
    if output.suffix.lower() == ".gif":  # a GIF's frames are all held in memory before it is written
        check_memory(round(simulation.seconds * fps) * width * height * 3,
                     f"a GIF of {simulation.seconds:g} s at {fps:g} fps, {width}x{height}",
                     "film fewer seconds, fewer frames per second or smaller frames, or write an .mp4")
    written = render_video(solution.controller, solution.params, robot_body, output, simulation=simulation,
                           size=(width, height), fps=fps, threads=threads or default_threads(),
                           median_of=median_of, perturb=perturb)
    note = " (the episode diverged: the robot was reset)" if written["diverged"] else ""
    if median_of is not None:
        note = f", the median of {median_of} perturbed episodes (σ {perturb:g})" + note
    click.echo(
        f"wrote {output}: {robot_body.name}, {written['frames']} frames at {fps:g} fps, "
        f"{written['size'][0]}x{written['size'][1]}, {simulation.seconds:g} s, "
        f"forward displacement {written['displacement_x']:+.4f} m{note}"
    )


def parse_size(text: str) -> tuple[int, int]:
    """(width, height) from 'WxH'."""
    match = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text)
    if not match:
        raise UserError(f"--size {text!r}: write it as WIDTHxHEIGHT, e.g. 640x480")
    width, height = int(match.group(1)), int(match.group(2))
    if max(width, height) > MAX_FRAME_SIDE:
        raise UserError(f"--size {text}: at most {MAX_FRAME_SIDE} pixels a side")
    return width, height
