"""``decloco compare RUN_DIR...``: runs side by side."""

from __future__ import annotations

import json
import math

import click
from rich.table import Table

from decloco.cli.evaluate import wide_console
from decloco.cli.options import every_core_if_zero, threads_option
from decloco.reporting.evaluation import evaluate_solutions, select_bodies
from decloco.reporting.runs import Run, convergence_generation, load_run


def register(cli: click.Group) -> None:
    cli.add_command(compare)


@click.command()
@click.argument("runs", nargs=-1, required=True, metavar="RUN_DIR...")
@click.option("--bodies", default="train,test", show_default=True, metavar="train|test|all|NAME,...",
              help="Bodies on which each run's best.json is re-run for the displacement rows.")
@threads_option()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of the table.")
def compare(runs, bodies, threads, as_json) -> None:
    """Final best and median fitness, generation of convergence (first whose best-ever is within
    1 % of the final best-ever) and the forward displacement of each run's best.json per body."""
    loaded = [load_run(path) for path in runs]  # every run checked before any is simulated
    for run in loaded:
        select_bodies(bodies, run.best.training_bodies)
    summaries = [summarise(run, bodies, every_core_if_zero(threads)) for run in loaded]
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
            f"displacement, {name} (m)",
            *(_displacement_cell(s, name) for s in summaries),
        )
    wide_console().print(table)


def summarise(run: Run, bodies: str, threads: int | None) -> dict:
    """One run's row of the comparison, with best.json re-run on ``bodies``."""
    generations, best = run.generations, run.best
    report = evaluate_solutions(
        best.controller, best.params[None], select_bodies(bodies, best.training_bodies),
        simulation=best.simulation, fitness=best.fitness, training=best.training_bodies, threads=threads,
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
        "displacement_x": {name: float(body.mean("displacement_x")[0]) for name, body in report.bodies.items()},
        "groups": {name: body.group for name, body in report.bodies.items()},
    }


def _displacement_cell(summary: dict, name: str) -> str:
    value = summary["displacement_x"].get(name)
    if value is None:
        return "—"
    marker = {"train": " (train)", "test": " (test)"}.get(summary["groups"][name], "")
    return f"{value:+.4f}{marker}"


def _finite(value) -> float | None:
    value = float(value)
    return value if math.isfinite(value) else None
