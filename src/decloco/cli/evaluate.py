"""``decloco evaluate RUN_DIR|PARAMS_FILE`` and ``decloco evaluate --random N``."""

from __future__ import annotations

import json
import math

import click
import numpy as np
from rich.console import Console
from rich.table import Table

from decloco.api import evaluate as measure
from decloco.cli.options import (SEED, SECONDS, ControllerChoice, FloatRange, IntRange, backend_options, every_core_if_zero,
                                 threads_option, with_backend, with_seconds)
from decloco.controllers import make_controller, random_params
from decloco.errors import UserError
from decloco.limits import check_batch
from decloco.reporting.evaluation import GROUP_TITLES, GROUPS, Report, select_bodies
from decloco.reporting.runs import SavedSolution, load_solution
from decloco.simulation import SimulationConfig
from decloco.simulation.perturbation import DEFAULT_SIGMA

DEFAULT_REPEATS = 16


def register(cli: click.Group) -> None:
    cli.add_command(evaluate)


@click.command()
@click.argument("source", required=False, metavar="RUN_DIR|PARAMS_FILE")
@click.option("--random", "random_count", type=IntRange(min=1), metavar="N",
              help="Evaluate N random parameter vectors, uniform in (-1, 1), instead of a file.")
@click.option("--controller", type=ControllerChoice(),
              help="With --random: the controller to draw for (default decloco).")
@click.option("--bodies", metavar="train|test|all|NAME,...",
              help="Bodies to evaluate, comma-separated (default: train,test for a solution; train for --random).")
@click.option("--repeats", type=IntRange(min=1), default=None,
              help=f"Episodes per (solution, body), run as one batch (default {DEFAULT_REPEATS}; 1 with --deterministic).")
@click.option("--perturb", type=FloatRange(min=0.0), default=None, metavar="SIGMA",
              help=f"Micro-perturbation: N(0, SIGMA) rad on every joint target, fresh per repeat (default {DEFAULT_SIGMA:g}).")
@click.option("--deterministic", is_flag=True,
              help="The unperturbed episode (the paper's); with --repeats, its determinism check.")
@click.option("--noise", type=FloatRange(min=0.0), metavar="SIGMA",
              help="Instead of the perturbation: random initial yaw and N(0, SIGMA) joint-target noise per repeat.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of --random and of the repeats' draws.")
@click.option("--seconds", type=SECONDS, help="Episode length (default: the run's, or 6 s).")
@threads_option()
@backend_options
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of tables.")
def evaluate(source, random_count, controller, bodies, repeats, perturb, deterministic, noise, seed, seconds, threads,
             backend, warp_device, as_json) -> None:
    """Per body, the distribution of displacement and fitness over micro-perturbed episodes
    (median, p10-p90), the fitness terms, and training vs test effect sizes."""
    if (source is None) == (random_count is None):
        raise UserError("evaluate: give either RUN_DIR|PARAMS_FILE or --random N")
    if deterministic and (perturb is not None or noise is not None):
        raise UserError("--deterministic runs the unperturbed episode: it takes neither --perturb nor --noise")
    if noise is not None and perturb is not None:
        raise UserError("--noise and --perturb are two measures: choose one")
    if repeats is None:
        repeats = 1 if deterministic else DEFAULT_REPEATS
    if deterministic or noise is not None:
        perturb = None
    elif perturb is None:
        perturb = DEFAULT_SIGMA
    episodes = dict(repeats=repeats, perturb=perturb, noise=noise, seed=seed, threads=every_core_if_zero(threads))
    if source is not None:
        solution = load_solution(source)
        title = solution_title(solution)
        simulation = with_backend(with_seconds(solution.simulation, seconds), backend, warp_device)
        report = measure(solution, bodies, controller=controller, simulation=simulation, **episodes)
    else:
        chosen = make_controller(controller or "decloco")
        title = f"{random_count} random {chosen.name} solutions (seed {seed})"
        simulation = with_backend(with_seconds(SimulationConfig(), seconds), backend, warp_device)
        selected = select_bodies(bodies or "train")
        # the batch must fit in memory before its parameters are drawn
        check_batch(random_count * repeats, simulation.num_controls, [body.num_hinges for body in selected],
                    copies=1 if noise is None and perturb is None else 2)
        report = measure(random_params(chosen, random_count, seed), selected, controller=chosen, simulation=simulation,
                         **episodes)
    if as_json:
        click.echo(json.dumps(report.to_json()))
    else:
        print_report(report, title, wide_console())


def solution_title(solution: SavedSolution) -> str:
    """What an evaluation of a saved solution is titled: the file, the kind, which solution, the physics."""
    title = f"{solution.path} ({solution.controller.name}" + (f", {solution.origin})" if solution.origin else ")")
    trained = solution.training_simulation
    if trained is not None and trained.physics != solution.simulation.physics:
        title += f"\ntrained on {trained.physics}, judged on {solution.simulation.physics}"
    return title


def print_report(report: Report, title: str, console: Console) -> None:
    """One table per evaluation, bodies grouped training / test / other, then the group statistics.

    dx and F are medians over the repeats with [p10, p90] (means over solutions when there
    are several); the terms are means over the repeats."""
    many = report.solutions > 1
    episode = (f"{report.simulation.seconds:g} s episodes on {report.simulation.physics}, "
               f"{report.repeats} repeat{'s' * (report.repeats > 1)}")
    if report.noise is not None:
        episode += f", noise σ {report.noise:g} and random yaw (seed {report.seed})"
    elif report.perturb is not None:
        episode += f", micro-perturbed: N(0, {report.perturb:g}) rad on every target (seed {report.seed})"
    else:
        episode += ", unperturbed"
    table = Table(title=f"{title}\n{episode}" + (f"\nmean over {report.solutions} solutions" if many else ""))
    for column in ("body", "hinges", "displacement (m)", "p10, p90", "fitness", "p10, p90 ", "distance",
                   "movement", "asymmetry", "speed (m/s)", "diverged"):
        table.add_column(column, justify="left" if column == "body" else "right")
    first = True
    for group in GROUPS:
        members = report.group(group)
        if not members:
            continue
        if not first:
            table.add_section()
        first = False
        table.add_row(f"[bold]{GROUP_TITLES[group]}[/bold]")
        for body in members:
            diverged = int(body.terms["diverged"].sum())
            table.add_row(
                body.name, str(body.num_hinges),
                f"{body.median('displacement_x').mean():+.4f}",
                f"{body.quantile('displacement_x', 0.1).mean():+.3f}, {body.quantile('displacement_x', 0.9).mean():+.3f}",
                f"{body.median('fitness').mean():.4f}",
                f"{body.quantile('fitness', 0.1).mean():.3f}, {body.quantile('fitness', 0.9).mean():.3f}",
                *(f"{body.mean(term).mean():.4f}" for term in ("distance", "movement", "asymmetry")),
                f"{body.median('speed').mean():+.4f}",
                f"{diverged}/{body.terms['diverged'].size}" if diverged else "0",
            )
    console.print(table)
    aggregate = f"{report.fitness_config.aggregate} over these {len(report.bodies)} bodies of each body's mean fitness"
    if many:
        f = report.fitness
        console.print(f"fitness ({aggregate}): best {f.max():.4f}, median {np.median(f):.4f}, "
                      f"mean {f.mean():.4f}, worst {f.min():.4f}")
    else:
        console.print(f"fitness ({aggregate}): {report.fitness[0]:.4f}")
    if report.effect_sizes:
        for term, label in (("fitness", "fitness"), ("displacement_x", "displacement")):
            c = report.effect_sizes[term]
            console.print(f"effect size of {label}, test vs training (n = {c.n_test} vs {c.n_train}): "
                          f"Cohen's d {_number(c.cohens_d)}, Cliff's δ {_number(c.cliffs_delta)}")
        console.print(f"generalisation ratio (test / training mean displacement): {_number(report.generalisation)}")
    else:
        console.print("effect size: needs both training and test bodies (e.g. --bodies train,test)")
    largest = max(float(body.spread("fitness").max()) for body in report.bodies.values())
    if report.repeats > 1:
        verdict = " (deterministic)" if largest == 0.0 else ""
        console.print(f"largest fitness spread over {report.repeats} repeats: {largest:.3g}{verdict}")


def wide_console() -> Console:
    """A console for tables: the terminal's width, or 160 columns when writing to a file or pipe
    (rich's 80 would cut the numbers)."""
    console = Console()
    return console if console.is_terminal else Console(width=160)


def _number(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:+.3f}"
