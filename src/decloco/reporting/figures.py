"""The paper's figures (docs/figures.md): fitness kinetics (Fig. 6), per-body fitness (Fig. 7a), training
vs test boxplots (Fig. 7b), ablation curves (Fig. 8), every body's forward displacement, and the
held-out bodies' performance profiles.

Each function returns a matplotlib ``Figure`` drawn on an Agg canvas (no pyplot, no global
state, no display needed); ``save_figure`` writes it as PNG and PDF.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from itertools import chain, count
from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import hsv_to_rgb, to_hex, to_rgb
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch
from matplotlib.ticker import FixedLocator, FuncFormatter, MaxNLocator

from decloco.controllers import CONTROLLERS
from decloco.atomic import atomic_output
from decloco.reporting.evaluation import GROUP_TITLES, GROUPS, TRANSFER_THRESHOLDS_M, Report
from decloco.reporting.runs import running_best, running_worst
from decloco.reporting.statistics import percentile_bands, performance_profile, trim_mean

# The Okabe–Ito palette (colour-blind safe), as the registry's kinds use it.
GROUP_COLOURS = {"train": "#0072B2", "test": "#E69F00", "other": "#999999"}
SPARE_COLOURS = ("#999999", "#F0E442", "#7F3C8D", "#11A579", "#3969AC", "#E73F74")  # kinds outside the registry
KINETICS_COLOUR, CENTRE_COLOUR = "#0072B2", "#D55E00"
SYMLOG_THRESHOLD = 1.0  # fitness terms are O(1): linear within ±1, logarithmic beyond


def kinetics_figure(generations: dict[str, np.ndarray], title: str) -> Figure:
    """Fig. 6: median fitness per generation; band from the worst to the best fitness seen so far;
    and where the run measured it, its search centre's perturbed fitness (not a lucky sample)."""
    figure, axes = new_axes()
    x = generations["generation"]
    best, worst = running_best(generations), running_worst(generations)
    axes.fill_between(x, worst, best, color=KINETICS_COLOUR, alpha=0.2, label="worst to best seen so far")
    axes.plot(x, generations["median"], color=KINETICS_COLOUR, linewidth=1.8, label="median of the generation")
    axes.plot(x, best, color=KINETICS_COLOUR, linewidth=0.8, linestyle="--", label="best so far")
    measured, centre = _centre(generations)
    if measured.any():
        axes.plot(x[measured], centre[measured], color=CENTRE_COLOUR, marker="o", markersize=3, linewidth=1.4,
                  label="centre, perturbed episodes")
    axes.set(xlabel="generation", ylabel="fitness", title=title)
    axes.xaxis.set_major_locator(MaxNLocator(integer=True))  # generations are whole numbers
    _fitness_scale(axes, np.concatenate([best, worst, centre[measured]]))
    axes.legend(loc="lower right")
    return figure


@dataclass(frozen=True)
class Series:
    """One group of runs in a figure: its label, its controller kind (the colour) and each seed's
    generations (column name -> (generations,) array)."""

    label: str
    controller: str
    runs: Sequence[dict[str, np.ndarray]]


def budget_panels(series: Sequence[tuple[tuple[int, int], Series]]) -> list[tuple[str, list[Series]]]:
    """Figure 8's panels: the series grouped by their budget (population size, generations), the
    smallest budget first, each titled by it; a series is never drawn beside another budget's."""
    panels: dict[tuple[int, int], list[Series]] = {}
    for budget, one in series:
        panels.setdefault(budget, []).append(one)
    return [(f"population {popsize or '?'}, {generations} generations", members)
            for (popsize, generations), members in sorted(panels.items(), key=lambda item: (item[0][0] * item[0][1], item[0]))]


def series_colours(kinds: Sequence[str]) -> list[str]:
    """A colour per series, never one twice: the first series of a kind takes the registry's
    colour, later ones shades of it (mixed with white, then with black, further each time);
    a kind outside the registry takes the next of ``SPARE_COLOURS``."""
    colours: list[str] = []
    seen: dict[str, int] = {}
    spare = (to_hex(colour) for colour in SPARE_COLOURS)
    hues = (to_hex(hsv_to_rgb((0.618034 * step % 1.0, 0.65, 0.75))) for step in count(1))  # the last resort
    for kind in kinds:
        index = seen.get(kind, 0)
        seen[kind] = index + 1
        base = CONTROLLERS[kind].colour if kind in CONTROLLERS else None
        shades = (_shade(base, shade) for shade in range(index, 9)) if base is not None else ()
        colours.append(next(colour for colour in chain(shades, spare, hues) if colour not in colours))
    return colours


def _shade(colour: str, index: int) -> str:
    """``colour`` itself (index 0), then mixed with 50 % white, 50 % black, 75 % white, 75 % black, ..."""
    if index == 0:
        return to_hex(colour)
    rgb = np.array(to_rgb(colour))
    amount = min(0.5 + 0.25 * ((index - 1) // 2), 0.9)
    target = 1.0 if index % 2 else 0.0
    return to_hex(np.clip(rgb + (target - rgb) * amount, 0, 1))


def _seed_band(matrix: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(IQM over seeds, 95 % band low, high) per generation of a (seeds, generations) matrix:
    whole curves resampled by seed (NaN bands with one seed)."""
    iqm = trim_mean(matrix, 0.25, axis=0)
    if matrix.shape[0] < 2:
        return iqm, np.full_like(iqm, np.nan), np.full_like(iqm, np.nan)
    low, high = percentile_bands(matrix.T, lambda seeds, axis=-1: trim_mean(seeds, 0.25, axis=axis))
    return iqm, low, high


def ablation_figure(panels: Sequence[tuple[str, Sequence[Series]]]) -> Figure:
    """Fig. 8: fitness kinetics by controller, one symlog panel per budget (``panels``: title,
    series). Each seed's median fitness per generation is a thin line; the series' IQM over its
    seeds (over the generations every seed reached) is bold, with its 95 % bootstrap band over
    seeds. Colours from the registry, never reused (``series_colours``); the legend stands below
    the panels, outside every axes."""
    panels = [(title, list(series)) for title, series in panels if series]
    width = max(6.4, 4.8 * len(panels))
    figure = Figure(figsize=(width, 4.8), layout="constrained")
    FigureCanvasAgg(figure)
    grid = figure.subplots(1, len(panels), squeeze=False)[0]
    colours = iter(series_colours([one.controller for _, series in panels for one in series]))
    handles = []
    for axes, (title, series) in zip(grid, panels):
        axes.grid(True, alpha=0.3)
        for one in series:
            colour = next(colours)
            for generations in one.runs:
                axes.plot(generations["generation"], generations["median"], color=colour, linewidth=0.7, alpha=0.55)
            reached = min(len(generations["generation"]) for generations in one.runs)
            x = one.runs[0]["generation"][:reached]
            matrix = np.array([np.asarray(generations["median"], dtype=float)[:reached] for generations in one.runs])
            iqm, low, high = _seed_band(matrix)
            if np.isfinite(low).any():
                axes.fill_between(x, low, high, color=colour, alpha=0.2, linewidth=0)
            seeds = len(one.runs)
            handles.append(axes.plot(x, iqm, color=colour, linewidth=2.2,
                                     label=f"{one.label} ({seeds} seed{'s' * (seeds > 1)})")[0])
        axes.set_yscale("symlog", linthresh=SYMLOG_THRESHOLD)
        _symlog_ticks(axes)
        axes.xaxis.set_major_locator(MaxNLocator(integer=True))
        axes.set(xlabel="generation", ylabel="median fitness of the generation (symlog)", title=title)
    handles += [Line2D([], [], color="grey", linewidth=0.7, alpha=0.55),
                Patch(facecolor="grey", alpha=0.2)]
    labels = [handle.get_label() for handle in handles[:-2]] + [
        "thin: one seed; bold: IQM over seeds", "band: 95 % bootstrap over seeds"]
    figure.legend(handles, labels, loc="outside lower center", ncol=_legend_columns(width, len(labels)),
                  fontsize="small")
    figure.suptitle("Fitness kinetics by controller (Figure 8)")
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
    figure, axes = new_axes(width=max(6.4, 0.5 * len(bodies) + 2))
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
    figure, axes = new_axes()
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
    figure, axes = new_axes(width=max(6.4, 0.45 * len(bodies) + 2))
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


def _profile_range(scores) -> tuple[np.ndarray, float, float]:
    """(thresholds, low, high) for profiles of these (seeds, bodies) matrices: 121 distances from
    below the 1st percentile of every score (and -0.1 m) to above the 99th (and 0.5 m)."""
    low, high = np.nanquantile(np.concatenate([np.ravel(matrix) for matrix in scores]), [0.01, 0.99])
    low, high = min(low, -0.1), max(high, 0.5)
    return np.linspace(low, high, 121), low, high


def _draw_profile(axes, scores: np.ndarray, thresholds: np.ndarray, colour: str, **line) -> None:
    """One performance profile (``statistics.performance_profile``) with its band, where it has one."""
    profile = performance_profile(scores, thresholds)
    if np.isfinite(profile.low).any():
        axes.fill_between(thresholds, profile.low, profile.high, color=colour, alpha=0.18, linewidth=0)
    axes.plot(thresholds, profile.share, color=colour, **line)


def _transfer_thresholds(axes) -> None:
    for threshold in TRANSFER_THRESHOLDS_M:
        axes.axvline(threshold, color="#7f7f7f", linestyle=":", linewidth=1)


def transfer_figure(pools: dict[str, dict[str, tuple[str, np.ndarray]]], body_set: str) -> Figure:
    """The held-out bodies, model by model: per training pool, a panel of performance profiles
    (the share of (seed, body) pairs whose median dx reaches at least each distance, with its
    95 % bootstrap band over bodies), and below them every group's (seed, body) scores as a
    horizontal box plot sorted by median. pools: pool title -> group name -> (controller,
    (seeds, bodies) median dx). Each group has one colour in every panel, never another's."""
    pools = {title: groups for title, groups in pools.items() if groups}
    names = [name for groups in pools.values() for name in groups]
    kinds = [controller for groups in pools.values() for controller, _ in groups.values()]
    colour = dict(zip(names, series_colours(kinds)))
    scores = {name: np.atleast_2d(np.asarray(dx, dtype=float)) for groups in pools.values()
              for name, (_, dx) in groups.items()}
    thresholds, low, high = _profile_range(scores.values())
    columns = len(pools)
    figure = Figure(figsize=(max(11.0, 4.2 * columns), 4.0 + 0.32 * len(names) + 3.2), layout="constrained")
    FigureCanvasAgg(figure)
    mosaic = [[f"pool {index}" for index in range(columns)], ["box"] * columns]
    axes = figure.subplot_mosaic(mosaic, height_ratios=[3.2, max(2.4, 0.32 * len(names))])
    bodies = next(iter(scores.values())).shape[1]
    for index, (title, groups) in enumerate(pools.items()):
        panel = axes[f"pool {index}"]
        panel.grid(True, alpha=0.3)
        for name in groups:
            _draw_profile(panel, scores[name], thresholds, colour[name], linewidth=1.8, label=name)
        _transfer_thresholds(panel)
        panel.set(xlabel="median dx in 6 s (m)", ylabel="share of (seed, body) reaching it", ylim=(0, 1.02),
                  title=f"trained on {title}")
    box = axes["box"]
    order = sorted(names, key=lambda name: float(np.median(scores[name])))
    drawn = box.boxplot([scores[name].ravel() for name in order], orientation="horizontal", patch_artist=True,
                        widths=0.6, medianprops={"color": "black"},
                        flierprops={"marker": ".", "markersize": 3, "alpha": 0.5})
    for patch, name in zip(drawn["boxes"], order):
        patch.set_facecolor(colour[name])
    box.set_yticks(range(1, len(order) + 1),
                   [f"{name} ({scores[name].shape[0]} × {scores[name].shape[1]})" for name in order])
    _transfer_thresholds(box)
    box.axvline(0.0, color="black", linewidth=0.6)
    box.grid(True, axis="x", alpha=0.3)
    box.set(xlabel="median dx in 6 s (m) of each (seed, body), sorted by the median over them",
            xlim=(low - 0.05, high + 0.05))
    figure.legend([Line2D([], [], color=colour[name], linewidth=2.2) for name in names], names,
                  loc="outside lower center", ncol=min(6, len(names)), fontsize="small")
    figure.suptitle(f"Held-out bodies ({body_set}, {bodies} bodies): bands are 95 % bootstrap intervals over bodies; "
                    f"dotted: {', '.join(f'{t:g}' for t in TRANSFER_THRESHOLDS_M)} m")
    return figure


def summary_figure(kinds: dict[str, tuple[str, np.ndarray]], body_set: str) -> Figure:
    """README's front-page figure: per controller kind, the held-out performance profile of its
    group that transfers best (zero-shot: no search on these bodies), with its 95 % bootstrap
    band over bodies. kinds: controller -> (group name, (seeds, bodies) median dx)."""
    figure, axes = new_axes(width=9.0, height=4.0)
    scores = {kind: np.atleast_2d(np.asarray(dx, dtype=float)) for kind, (_, dx) in kinds.items()}
    thresholds, _, _ = _profile_range(scores.values())
    walk = TRANSFER_THRESHOLDS_M[0]
    for colour, (kind, (group, _)) in zip(series_colours(list(kinds)), kinds.items()):
        reached, seeds = float(np.mean(scores[kind] >= walk)), scores[kind].shape[0]  # the profile at walk
        _draw_profile(axes, scores[kind], thresholds, colour, linewidth=2.0,
                      label=f"{kind}: {reached:.0%}\n({group}, {seeds} seed{'s' * (seeds > 1)})")
    _transfer_thresholds(axes)
    bodies = next(iter(scores.values())).shape[1]
    axes.set(xlabel="median forward displacement dx in 6 s (m)", ylabel="share of (seed, body) reaching it",
             ylim=(0, 1.02))
    figure.suptitle(f"Zero-shot on {bodies} bodies nobody trained on ({body_set}), each kind's best group\n"
                    f"band: 95 % bootstrap over bodies; in the legend, the share reaching {walk:g} m", fontsize="medium")
    figure.legend(loc="outside right lower", fontsize="small")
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


def new_axes(width: float = 6.4, height: float = 4.4):
    """(figure, axes): one gridded axes, laid out to fit (the figures here, and studies' own)."""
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


def _legend_columns(width: float, entries: int, per_column: float = 2.6) -> int:
    """As many legend columns as fit across a figure ``width`` inches wide, at most ``entries``."""
    return max(1, min(entries, int(width // per_column)))


def _symlog_ticks(axes) -> None:
    """Labelled ticks on a symlog axis at 0, ±0.5 and ±1, 2, 5 × 10^k inside its limits
    (matplotlib's own symlog locator labels only the powers of ten: two ticks on a fitness axis
    from −1.5 to 0.5); the 2s, then the 5s, then the halves drop out until at most 9 remain."""
    low, high = axes.get_ylim()
    for kept, halves in (((1, 2, 5), True), ((1, 5), True), ((1,), True), ((1,), False)):
        magnitudes = [m * 10.0 ** k for k in range(0, 7) for m in kept] + [0.5] * halves
        ticks = sorted({0.0, *magnitudes, *(-m for m in magnitudes)})
        ticks = [t for t in ticks if low <= t <= high]
        if len(ticks) <= 9:
            break
    axes.yaxis.set_major_locator(FixedLocator(ticks))
    axes.yaxis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))


def _fitness_scale(axes, values: np.ndarray) -> None:
    """Symlog when the range spans orders of magnitude (e.g. a −1000 floor episode), else linear."""
    finite = values[np.isfinite(values)]
    if finite.size and np.abs(finite).max() > 100 * SYMLOG_THRESHOLD:
        axes.set_yscale("symlog", linthresh=SYMLOG_THRESHOLD)
        axes.set_ylabel("fitness (symlog)")


def _group_legend(axes, present: set[str]) -> None:
    axes.legend(handles=[Patch(facecolor=GROUP_COLOURS[g], edgecolor="black", label=f"{GROUP_TITLES[g]} bodies")
                         for g in GROUPS if g in present], loc="best")
