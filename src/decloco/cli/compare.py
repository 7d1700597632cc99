"""``decloco compare RUN_DIR...``: runs side by side."""

from __future__ import annotations

import json
import math

import click
from rich.table import Table

from decloco.cli.evaluate import DEFAULT_REPEATS, wide_console
from decloco.cli.options import SEED, FloatRange, IntRange, every_core_if_zero, threads_option
from decloco.errors import UserError
from decloco.reporting.evaluation import evaluate_solutions, select_bodies
from decloco.reporting.runs import Run, convergence_generation, load_run
from decloco.simulation.perturbation import DEFAULT_SIGMA


def register(cli: click.Group) -> None:
    cli.add_command(compare)


@click.command()
@click.argument("runs", nargs=-1, required=True, metavar="RUN_DIR...")
@click.option("--bodies", default="train,test", show_default=True, metavar="train|test|all|NAME,...",
              help="Bodies on which each run's best.json is re-run for the displacement rows.")
@click.option("--repeats", type=IntRange(min=1), default=None,
              help=f"Perturbed episodes per body (default {DEFAULT_REPEATS}; 1 with --deterministic).")
@click.option("--perturb", type=FloatRange(min=0.0), default=None, metavar="SIGMA",
              help=f"σ of the micro-perturbation (default {DEFAULT_SIGMA:g} rad).")
@click.option("--deterministic", is_flag=True, help="The single unperturbed episode instead.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the perturbation's draws.")
@threads_option()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of the table.")
def compare(runs, bodies, repeats, perturb, deterministic, seed, threads, as_json) -> None:
    """Final best and median fitness, generation of convergence (first whose best-ever is within
    1 % of the final best-ever) and the forward displacement of each run's best.json per body:
    its median over micro-perturbed episodes, with p10 and p90."""
    if deterministic and perturb is not None:
        raise UserError("--deterministic runs the unperturbed episode: it takes no --perturb")
    repeats = repeats or (1 if deterministic else DEFAULT_REPEATS)
    perturb = None if deterministic else (DEFAULT_SIGMA if perturb is None else perturb)
    loaded = [load_run(path) for path in runs]  # every run checked before any is simulated
    for run in loaded:
        select_bodies(bodies, run.best.training_bodies)
    summaries = [summarise(run, bodies, every_core_if_zero(threads), repeats=repeats, perturb=perturb, seed=seed)
                 for run in loaded]
    if as_json:
        click.echo(json.dumps({"runs": summaries}, allow_nan=False, default=str))
        return
    names: list[str] = []
    for summary in summaries:
        names += [name for name in summary["displacement_x"] if name not in names]
    table = Table(title="Runs side by side")
    table.add_column("")
    for summary in summaries:
        table.add_column(f"{summary['name']}\n({summary['controller']})", justify="right")
    rows = [
        ("generations", lambda s: str(s["generations"])),
        ("final best (best ever)", lambda s: f"{s['final_best']:.4f}"),
        ("final median", lambda s: f"{s['final_median']:.4f}"),
        ("generation of convergence", lambda s: str(s["convergence_generation"])),
        ("best.json generation", lambda s: "—" if s["best_generation"] is None else str(s["best_generation"])),
        ("episode (s)", lambda s: f"{s['seconds']:g}"),
    ]
    for label, cell in rows:
        table.add_row(label, *(cell(s) for s in summaries))
    table.add_section()
    for name in names:
        table.add_row(
            f"displacement, {name} (m{', median, p10 to p90' if summaries[0]['repeats'] > 1 else ''})",
            *(_displacement_cell(s, name) for s in summaries),
        )
    wide_console().print(table)


def summarise(run: Run, bodies: str, threads: int | None, *, repeats: int = 1, perturb: float | None = None,
              seed: int = 0) -> dict:
    """One run's row of the comparison, with best.json re-run on ``bodies`` (``repeats`` episodes,
    micro-perturbed with σ ``perturb``; one unperturbed episode by default)."""
    generations, best = run.generations, run.best
    report = evaluate_solutions(
        best.controller, best.params[None], select_bodies(bodies, best.training_bodies),
        simulation=best.simulation, fitness=best.fitness, training=best.training_bodies, threads=threads,
        repeats=repeats, perturb=perturb, seed=seed,
    )
    return {
        "name": run.name,
        "path": str(run.path),
        "controller": run.controller_name,
        "generations": int(len(generations["generation"])),
        "final_best": _finite(generations["best_ever"][-1]),
        "final_median": _finite(generations["median"][-1]),
        "convergence_generation": convergence_generation(generations),
        "best_generation": best.generation,
        "seconds": best.simulation.seconds,
        "repeats": repeats,
        "perturb": perturb,
        "displacement_x": {name: float(body.median("displacement_x")[0]) for name, body in report.bodies.items()},
        "displacement_x_p10": {name: float(body.quantile("displacement_x", 0.1)[0]) for name, body in report.bodies.items()},
        "displacement_x_p90": {name: float(body.quantile("displacement_x", 0.9)[0]) for name, body in report.bodies.items()},
        "groups": {name: body.group for name, body in report.bodies.items()},
    }


def _displacement_cell(summary: dict, name: str) -> str:
    value = summary["displacement_x"].get(name)
    if value is None:
        return "—"
    marker = {"train": " (train)", "test": " (test)"}.get(summary["groups"][name], "")
    if summary["repeats"] == 1:
        return f"{value:+.4f}{marker}"
    return f"{value:+.3f} [{summary['displacement_x_p10'][name]:+.2f}, {summary['displacement_x_p90'][name]:+.2f}]{marker}"


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
