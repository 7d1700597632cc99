"""The paper's figures (docs/figures.md): fitness kinetics (Fig. 6), per-body fitness (Fig. 7a), training
vs test boxplots (Fig. 7b), ablation curves (Fig. 8), and every body's forward displacement.

Each function returns a matplotlib ``Figure`` drawn on an Agg canvas (no pyplot, no global
state, no display needed); ``save_figure`` writes it as PNG and PDF.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import MaxNLocator

from decloco.controllers import CONTROLLERS
from decloco.atomic import atomic_output
from decloco.reporting.evaluation import GROUP_TITLES, GROUPS, TRANSFER_THRESHOLDS_M, Report
from decloco.reporting.runs import running_best, running_worst

GROUP_COLOURS = {"train": "#1f77b4", "test": "#ff7f0e", "other": "#7f7f7f"}
SYMLOG_THRESHOLD = 1.0  # fitness terms are O(1): linear within ±1, logarithmic beyond


def kinetics_figure(generations: dict[str, np.ndarray], title: str) -> Figure:
    """Fig. 6: median fitness per generation; band from the worst to the best fitness seen so far;
    and where the run measured it, its search centre's perturbed fitness (not a lucky sample)."""
    figure, axes = _figure()
    x = generations["generation"]
    best, worst = running_best(generations), running_worst(generations)
    axes.fill_between(x, worst, best, color="#1f77b4", alpha=0.2, label="worst to best seen so far")
    axes.plot(x, generations["median"], color="#1f77b4", linewidth=1.8, label="median of the generation")
    axes.plot(x, best, color="#1f77b4", linewidth=0.8, linestyle="--", label="best so far")
    measured, centre = _centre(generations)
    if measured.any():
        axes.plot(x[measured], centre[measured], color="#d62728", marker="o", markersize=3, linewidth=1.4,
                  label="centre, perturbed episodes")
    axes.set(xlabel="generation", ylabel="fitness", title=title)
    axes.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations are whole numbers
    _fitness_scale(axes, np.concatenate([best, worst, centre[measured]]))
    axes.legend(loc="lower right")
    return figure


def ablation_figure(curves: Sequence[tuple[str, str, dict[str, np.ndarray]]]) -> Figure:
    """Fig. 8: several runs on one symlog axis. curves: (label, controller name, generations).

    The legend names each run once (its median's colour) and the line styles once; with many
    runs it stands beside the axes, not over the curves."""
    many = len(curves) > 4
    figure, axes = _figure(width=9.6 if many else 6.4)
    palette = iter(["#9467bd", "#8c564b", "#e377c2", "#17becf", "#bcbd22", "#ff7f0e"] * 8)
    used: set[str] = set()
    styles: dict[str, Line2D] = {}
    for label, controller, generations in curves:
        # Each controller keeps its registry colour; a second run of one gets a new colour.
        colour = CONTROLLERS[controller].colour if controller in CONTROLLERS and controller not in used else None
        colour = colour or next(palette)
        used.add(controller)
        x = generations["generation"]
        axes.fill_between(x, running_worst(generations), running_best(generations), color=colour, alpha=0.12)
        axes.plot(x, generations["median"], color=colour, linewidth=1.8, label=label)
        measured, centre = _centre(generations)
        if measured.any():  # the distribution's own progress, in place of the luckiest sample
            axes.plot(x[measured], centre[measured], color=colour, linewidth=1.0, linestyle=":", marker="o",
                      markersize=2.5, label=f"_{label}: centre, perturbed")
            styles["centre, perturbed"] = Line2D([], [], color="grey", linewidth=1.0, linestyle=":", marker="o",
                                                 markersize=2.5)
        else:
            axes.plot(x, running_best(generations), color=colour, linewidth=0.8, linestyle="--",
                      label=f"_{label}: best so far")
            styles["best so far"] = Line2D([], [], color="grey", linewidth=0.8, linestyle="--")
    axes.set_yscale("symlog", linthresh=SYMLOG_THRESHOLD)
    axes.xaxis.set_major_locator(MaxNLocator(integer=True))
    axes.set(xlabel="generation", ylabel="fitness (symlog)",
             title="Fitness kinetics by controller (band: worst to best seen so far)")
    handles, labels = axes.get_legend_handles_labels()
    handles += [Line2D([], [], color="grey", linewidth=1.8), *styles.values()]
    labels += ["(solid) median", *(f"({'dotted' if 'centre' in name else 'dashed'}) {name}" for name in styles)]
    if many:
        axes.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="x-small")
    else:
        axes.legend(handles, labels, loc="best", fontsize="small")
    return figure


def _bars(report: Report, term: str) -> tuple[list[float], object, str]:
    """(bar heights, error bars, what they are) per body: with perturbed repeats the median and
    p10 to p90, otherwise the mean and one standard deviation over the repeats."""
    bodies = list(report.bodies.values())
    if report.perturb is not None:
        medians = np.array([body.median(term).mean() for body in bodies])
        low = np.array([body.quantile(term, 0.1).mean() for body in bodies])
        high = np.array([body.quantile(term, 0.9).mean() for body in bodies])
        return list(medians), np.vstack([medians - low, high - medians]), f"median, p10 to p90 over {report.repeats} perturbed episodes"
    return ([body.mean(term).mean() for body in bodies], [body.spread(term).mean() for body in bodies],
            f"mean ± sd over {report.repeats} repeats")


def per_body_figure(report: Report, title: str) -> Figure:
    """Fig. 7a: fitness per body, error bars over the repeats (see ``_bars``)."""
    bodies = list(report.bodies.values())
    figure, axes = _figure(width=max(6.4, 0.5 * len(bodies) + 2))
    heights, errors, what = _bars(report, "fitness")
    axes.bar(range(len(bodies)), heights, yerr=errors, capsize=4,
             color=[GROUP_COLOURS[body.group] for body in bodies], edgecolor="black", linewidth=0.5)
    axes.axhline(0.0, color="black", linewidth=0.6)
    axes.set_xticks(range(len(bodies)), [body.name for body in bodies], rotation=45 if len(bodies) > 8 else 0,
                    ha="right" if len(bodies) > 8 else "center")
    axes.set(xlabel="body", ylabel=f"fitness ({what})", title=title)
    _group_legend(axes, {body.group for body in bodies})
    return figure


def groups_figure(report: Report, title: str) -> Figure:
    """Fig. 7b: boxplots of per-body fitness, training vs test (and the other bodies, if evaluated)."""
    figure, axes = _figure()
    groups = [group for group in GROUPS if report.group(group)]
    samples = [np.concatenate([body.mean("fitness") for body in report.group(group)]) for group in groups]
    boxes = axes.boxplot(samples, patch_artist=True, widths=0.5, medianprops={"color": "black"})
    axes.set_xticks(range(1, len(groups) + 1),
                    [f"{GROUP_TITLES[g]} bodies (n = {len(report.group(g))})" for g in groups])
    for patch, group in zip(boxes["boxes"], groups):
        patch.set_facecolor(GROUP_COLOURS[group])
        patch.set_alpha(0.5)
    for index, (group, values) in enumerate(zip(groups, samples), start=1):
        jitter = np.linspace(-0.08, 0.08, len(values)) if len(values) > 1 else np.zeros(1)
        axes.scatter(index + jitter, values, color=GROUP_COLOURS[group], edgecolor="black", zorder=3, s=24,
                     label=f"one {GROUP_TITLES[group]} body")
    comparison = report.effect_sizes.get("fitness")
    if comparison is not None:
        title += f"\ntest vs training: Cohen's d {comparison.cohens_d:+.2f}, Cliff's δ {comparison.cliffs_delta:+.2f}"
    axes.set(xlabel="body set", ylabel="fitness (per body, mean over repeats)", title=title)
    axes.legend(loc="best", fontsize="small")
    return figure


def displacement_figure(report: Report, title: str) -> Figure:
    """Forward (x) displacement of every evaluated body, error bars over repeats (see ``_bars``), coloured by set."""
    bodies = list(report.bodies.values())
    figure, axes = _figure(width=max(6.4, 0.45 * len(bodies) + 2))
    heights, errors, what = _bars(report, "displacement_x")
    axes.bar(range(len(bodies)), heights, yerr=errors, capsize=3,
             color=[GROUP_COLOURS[body.group] for body in bodies], edgecolor="black", linewidth=0.5)
    axes.axhline(0.0, color="black", linewidth=0.6)
    axes.set_xticks(range(len(bodies)), [body.name for body in bodies], rotation=60, ha="right")
    ylabel = f"forward displacement in {report.simulation.seconds:g} s (m)"
    if report.perturb is not None:
        ylabel += f"\n{what}"
    axes.set(xlabel="body", ylabel=ylabel, title=title)
    _group_legend(axes, {body.group for body in bodies})
    return figure


def transfer_histogram(models: dict[str, tuple[str, Sequence[float]]], body_set: str) -> Figure:
    """Each model's median dx on every held-out body: an outlined histogram per model on shared
    bins (left) and the share of bodies reaching at least each dx (right), the transfer
    thresholds marked. models: name -> (controller name, per-body dx). A lone model of its
    controller keeps the registry colour; several of one controller get distinct colours."""
    figure = Figure(figsize=(11.0, 4.4), layout="constrained")
    FigureCanvasAgg(figure)
    counts, shares = figure.subplots(1, 2)
    values = np.concatenate([np.asarray(dx, dtype=float) for _, dx in models.values()])
    bins = np.linspace(min(values.min(), -0.1), max(values.max(), 0.3), 25)
    controllers = [controller for controller, _ in models.values()]
    palette = iter(["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
                    "#bcbd22", "#17becf"] * 4)
    for name, (controller, dx) in models.items():
        lone = controllers.count(controller) == 1 and controller in CONTROLLERS
        colour = CONTROLLERS[controller].colour if lone else next(palette)
        dx = np.sort(np.asarray(dx, dtype=float))
        counts.hist(dx, bins=bins, histtype="step", linewidth=1.6, color=colour)
        shares.step(dx, 1.0 - np.arange(len(dx)) / len(dx), where="pre", linewidth=1.6, color=colour,
                    label=f"{name}: median {np.median(dx):+.2f} m")
    for axes in (counts, shares):
        axes.grid(True, alpha=0.3)
        for threshold in TRANSFER_THRESHOLDS_M:
            axes.axvline(threshold, color="#7f7f7f", linestyle=":", linewidth=1)
    per_model = len(values) // max(len(models), 1)
    counts.set(xlabel="median forward displacement dx in 6 s (m), per body", ylabel="bodies",
               title=f"Held-out bodies ({body_set}, {per_model} per model)")
    shares.set(xlabel="dx (m)", ylabel="share of held-out bodies reaching at least dx", ylim=(0, 1.02),
               title="Share of bodies that walk at least this far")
    shares.legend(loc="upper right", fontsize="x-small")
    return figure


def save_figure(figure: Figure, stem: str | Path, *, formats: Sequence[str] = ("png", "pdf"),
                dpi: int = 150) -> list[Path]:
    """Write ``stem``.png and ``stem``.pdf (or the given ``formats``), each atomically; returns the paths."""
    stem = Path(stem)
    paths = [stem.with_suffix(f".{suffix}") for suffix in formats]
    for path in paths:
        with atomic_output(path) as temporary:
            figure.savefig(temporary, dpi=dpi, format=path.suffix[1:])
    return paths


def _figure(width: float = 6.4, height: float = 4.4):
    figure = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(figure)
    axes = figure.subplots()
    axes.grid(True, alpha=0.3)
    return figure, axes


def _centre(generations: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """(generations where the centre was measured, its perturbed fitness): none in older logs."""
    centre = generations.get("center_fitness")
    if centre is None:
        centre = np.full(len(generations["generation"]), np.nan)
    return np.isfinite(centre), centre


def _fitness_scale(axes, values: np.ndarray) -> None:
    """Symlog when the range spans orders of magnitude (e.g. a −1000 floor episode), else linear."""
    finite = values[np.isfinite(values)]
    if finite.size and np.abs(finite).max() > 100 * SYMLOG_THRESHOLD:
        axes.set_yscale("symlog", linthresh=SYMLOG_THRESHOLD)
        axes.set_ylabel("fitness (symlog)")


def _group_legend(axes, present: set[str]) -> None:
    axes.legend(handles=[Patch(facecolor=GROUP_COLOURS[g], edgecolor="black", label=f"{GROUP_TITLES[g]} bodies")
                         for g in GROUPS if g in present], loc="best")
