"""``decloco plot RUN_DIR... [--out DIR]``: the paper's Figures 6, 7a, 7b and 8, PNG and PDF."""

from __future__ import annotations

from pathlib import Path

import click

from decloco.atomic import output_target
from decloco.cli.evaluate import DEFAULT_REPEATS
from decloco.cli.options import SEED, FloatRange, IntRange, every_core_if_zero, threads_option
from decloco.errors import UserError
from decloco.limits import check_batch
from decloco.reporting import figures
from decloco.reporting.evaluation import evaluate_solutions, select_bodies
from decloco.reporting.runs import load_run
from decloco.simulation.perturbation import DEFAULT_SIGMA


def register(cli: click.Group) -> None:
    cli.add_command(plot)


@click.command()
@click.argument("runs", nargs=-1, required=True, metavar="RUN_DIR...")
@click.option("--out", "out", type=click.Path(file_okay=False, path_type=Path), default=Path("figures"),
              show_default=True, help="Folder for the figures: one subfolder per run, Fig. 8 at the top.")
@click.option("--repeats", type=IntRange(min=1), default=None,
              help=f"Perturbed episodes per body behind Figs. 7a, 7b and the displacements (default {DEFAULT_REPEATS}).")
@click.option("--perturb", type=FloatRange(min=0.0), default=None, metavar="SIGMA",
              help=f"σ of the micro-perturbation (default {DEFAULT_SIGMA:g} rad).")
@click.option("--deterministic", is_flag=True, help="The single unperturbed episode instead (bars: mean ± sd).")
@click.option("--noise", type=FloatRange(min=0.0), metavar="SIGMA",
              help="Instead of the perturbation: random yaw and N(0, SIGMA) target noise.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the perturbation's or the noise's draws.")
@click.option("--bodies", default="all", show_default=True, metavar="train|test|all|NAME,...",
              help="Bodies that best.json is re-run on (Fig. 7a keeps the training and test ones).")
@threads_option()
def plot(runs, out, repeats, perturb, deterministic, noise, seed, bodies, threads) -> None:
    """The paper's figures: fitness kinetics, per-body fitness, training vs test, ablations.

    Per run: fitness kinetics (Figure 6), per-body fitness (7a), training vs test boxplots (7b)
    and every body's displacement; then all runs on one symlog axis by controller (Figure 8).

    Figures 7a, 7b and the displacement chart re-run each run's best.json on every body.
    """
    threads = every_core_if_zero(threads)
    if (deterministic or noise is not None) and perturb is not None:
        raise UserError("--perturb is the default measure: it goes with neither --deterministic nor --noise")
    repeats = repeats or (1 if deterministic else DEFAULT_REPEATS)
    perturb = None if deterministic or noise is not None else (DEFAULT_SIGMA if perturb is None else perturb)
    # Everything is checked before the first figure is written: runs, bodies, the output folder.
    loaded = [load_run(path) for path in runs]
    chosen = [select_bodies(bodies, run.best.training_bodies) for run in loaded]
    for run, selected in zip(loaded, chosen):
        check_batch(repeats, run.best.simulation.num_controls, [body.num_hinges for body in selected],
                    copies=1 if noise is None and perturb is None else 2)
    folders = _unique_names([run.name for run in loaded])
    _check_folder(out)
    for folder in folders:
        _check_folder(out / folder)
    written: list[Path] = []
    for run, folder, selected in zip(loaded, folders, chosen):
        best = run.best
        label = f"{run.name} ({run.controller_name})"
        report = evaluate_solutions(
            best.controller, best.params[None], selected,
            simulation=best.simulation, fitness=best.fitness, training=best.training_bodies,
            repeats=repeats, noise=noise, perturb=perturb, seed=seed, threads=threads,
        )
        written += figures.save_figure(figures.kinetics_figure(run.generations, f"Fitness kinetics: {label}"),
                                       out / folder / "fig6_kinetics")
        paper = report.only([b.name for b in report.bodies.values() if b.group in ("train", "test")])
        written += figures.save_figure(figures.per_body_figure(paper, f"Fitness per body: {label}"),
                                       out / folder / "fig7a_per_body")
        written += figures.save_figure(figures.groups_figure(report, f"Training vs test bodies: {label}"),
                                       out / folder / "fig7b_train_test")
        written += figures.save_figure(figures.displacement_figure(report, f"Forward displacement: {label}"),
                                       out / folder / "displacement_per_body")
    # Figure 8: the runs of one controller and budget are one series (its seeds), each budget a panel.
    series: dict[tuple, list] = {}
    for run in loaded:
        series.setdefault((run.budget, run.controller_name), []).append(run.generations)
    panels = figures.budget_panels([(budget, figures.Series(controller, controller, runs))
                                    for (budget, controller), runs in series.items()])
    written += figures.save_figure(figures.ablation_figure(panels), out / "fig8_ablation")
    for path in written:
        click.echo(f"wrote {path}")


def _check_folder(folder: Path) -> None:
    """Refuse an output folder that is not a folder, or a figure's place (any of them) that is not a
    regular file, before any figure is drawn."""
    if folder.exists() and not folder.is_dir():
        raise UserError(f"{folder}: exists and is not a folder, so the figures cannot go there")
    for stem in ("fig6_kinetics", "fig7a_per_body", "fig7b_train_test", "displacement_per_body", "fig8_ablation"):
        for suffix in (".png", ".pdf"):
            output_target(folder / f"{stem}{suffix}")


def _unique_names(names: list[str]) -> list[str]:
    """Folder names, with -2, -3... on runs whose directories share a name."""
    seen: dict[str, int] = {}
    unique = []
    for name in names:
        seen[name] = seen.get(name, 0) + 1
        unique.append(name if seen[name] == 1 else f"{name}-{seen[name]}")
    return unique

