"""A body it has never seen, after N minutes: adaptation from a shared start against a search from scratch.

Reads a folder of run directories ``METHOD/BODY-sSEED`` (``studies/adaptation.py`` writes them)
and measures, per method, each body's median dx over the perturbed RK4 episodes the runs
themselves measured (docs/adaptation.md):

- at generation 0 of an adaptation, the start (zero-shot): best.json's ``start`` candidate;
- every ``[run] center_every`` generations, the search's centre (``center_displacement_x``);
- at the end, the selected model (best.json). It won among several candidates on the
  selection's own episodes, so its median there is biased upwards (a winner's curse): where a
  re-measure on fresh draws is given (``judged``), the end is that instead.

Each point is placed at the physics steps spent to reach it (the search's: popsize x repeats x
steps per generation). Intervals are percentile bootstrap intervals over bodies (and seeds)
computed by scipy.stats.bootstrap (10,000 resamples, seed 0).
"""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from decloco.errors import UserError
from decloco.reporting.statistics import BOOTSTRAP_RESAMPLES, percentile_interval
from decloco.reporting.runs import load_run

THRESHOLDS = (0.25, 0.5)  # m forward in 6 s: the shares reported at each budget


@dataclass(frozen=True)
class AdaptedRun:
    """One (body, seed) of one method: the median dx at each measured budget and at the end."""

    body: str
    seed: int
    curve: tuple[tuple[int, float], ...]  # (physics steps, median dx), the start at 0 where there is one
    final: float  # the selected model's median dx
    steps: int  # the search's physics steps in all
    seconds: float  # wall time of the generations
    source: str  # the [adapt] source, "" from scratch
    space: str
    controller: str = ""  # the run's controller kind (its colour in figures)
    remeasured: bool = False  # final: re-measured on fresh episodes (judged), not the selection's own


@dataclass
class Method:
    name: str
    runs: dict[tuple[str, int], AdaptedRun] = field(default_factory=dict)

    @property
    def adapted(self) -> bool:
        return any(run.source for run in self.runs.values())

    @property
    def controller(self) -> str:
        """The controller kind its runs train ("" before any run finished)."""
        return next((run.controller for run in self.runs.values()), "")

    def at(self, steps: int) -> dict[tuple[str, int], float]:
        """(body, seed) -> the median dx of the last point at or before ``steps``."""
        found = {}
        for key, run in self.runs.items():
            points = [dx for spent, dx in run.curve if spent <= steps]
            if points:
                found[key] = points[-1]
        return found


def read_judged(folder: str | Path) -> dict[str, float]:
    """``folder``/judged.json ("METHOD/BODY-sSEED" -> the selected model's median dx re-measured on
    fresh episodes; ``studies/adaptation.py`` writes it), or {} where there is none; UserError names a bad one."""
    path = Path(folder) / "judged.json"
    if not path.is_file():
        return {}
    try:
        judged = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise UserError(f"{path}: not readable as JSON ({type(error).__name__})") from None
    if not isinstance(judged, dict) or not all(isinstance(value, (int, float)) and not isinstance(value, bool)
                                               for value in judged.values()):
        raise UserError(f"{path}: must map METHOD/BODY-sSEED to a median dx")
    return judged


def read_adaptation(folder: str | Path, judged: dict[str, float] | None = None) -> dict[str, Method]:
    """Every finished run of ``folder``/METHOD/BODY-sSEED, by method (folder order). judged:
    "METHOD/BODY-sSEED" -> the selected model's median dx re-measured on fresh episodes."""
    folder = Path(folder)
    if not folder.is_dir():
        raise UserError(f"{folder}: no adaptation study there")
    methods: dict[str, Method] = {}
    for method_dir in sorted(path for path in folder.iterdir() if path.is_dir()):
        method = Method(method_dir.name)
        for run_dir in sorted(path for path in method_dir.iterdir() if path.is_dir()):
            adapted = _read_run(run_dir)
            key = f"{method_dir.name}/{run_dir.name}"
            if adapted is not None and judged is not None and key in judged:
                adapted = dataclasses.replace(adapted, final=judged[key], remeasured=True,
                                              curve=(*adapted.curve[:-1], (adapted.steps, judged[key])))
            if adapted is not None:
                method.runs[(adapted.body, adapted.seed)] = adapted
        if method.runs:
            methods[method.name] = method
    return methods


def _read_run(path: Path) -> AdaptedRun | None:
    best_file = path / "best.json"
    if not best_file.is_file() or json.loads(best_file.read_text()).get("kind") != "selected":
        return None  # still running, or stopped before its selection
    run = load_run(path)
    document = json.loads(best_file.read_text())
    config = document["config"]
    (body,) = document["perturbed"]["bodies"]
    per_generation = config["run"]["popsize"] * config["fitness"]["repeats"] * round(
        config["simulation"]["seconds"] / config["simulation"]["timestep"])
    generations = run.generations
    curve = []
    start = next((c for c in document["candidates"] if c["candidate"] == "start"), None)
    if start is not None:
        curve.append((0, float(start["bodies"][body]["displacement_x"]["median"])))
    for generation, dx in zip(generations["generation"], generations["center_displacement_x"]):
        if math.isfinite(dx):
            curve.append((int(generation) * per_generation, float(dx)))
    final = float(document["perturbed"]["bodies"][body]["displacement_x"]["median"])
    total = int(generations["generation"][-1]) * per_generation
    curve.append((total, final))  # the end: the selected model, not the centre
    adapt = config.get("adapt", {})
    return AdaptedRun(body=body, seed=int(config["run"]["seed"]), curve=tuple(curve), final=final, steps=total,
                      seconds=float(np.sum(generations["wall_seconds"])), source=adapt.get("source", ""),
                      space=adapt.get("space", ""), controller=str(config["run"]["controller"]))


def interval(values, statistic=np.median) -> tuple[float, float, float]:
    """(statistic, low, high): the percentile bootstrap interval of ``statistic`` (np.median or a
    function of the same signature) over ``values`` (``statistics.percentile_interval``)."""
    values = np.asarray(values, dtype=np.float64)
    point = float(statistic(values))
    if len(values) < 2 or np.all(values == values[0]):
        return point, point, point
    return (point, *percentile_interval((values,), lambda sample, axis=-1: statistic(sample, axis=axis)))


@dataclass(frozen=True)
class Comparison:
    """An adapted method against its from-scratch search at the same steps, over the bodies both ran."""

    adapted: str
    scratch: str
    budgets: tuple[int, ...]
    adapted_medians: tuple[float, ...]
    scratch_medians: tuple[float, ...]
    differences: tuple[tuple[float, float, float], ...]  # median of (adapted - scratch) per body, with its interval
    bodies: int
    saves_steps: bool  # the adapted run reaches scratch's final median within a third of the steps

    @property
    def worth(self) -> tuple[bool, ...]:
        """At each budget: >= 2x the from-scratch median dx (where that is positive)."""
        return tuple(scratch > 0 and adapted >= 2 * scratch
                     for adapted, scratch in zip(self.adapted_medians, self.scratch_medians))


def compare(adapted: Method, scratch: Method) -> Comparison:
    keys = sorted(set(adapted.runs) & set(scratch.runs))
    if not keys:
        raise UserError(f"{adapted.name} and {scratch.name} share no (body, seed)")
    budgets = sorted({steps for key in keys for steps, _ in scratch.runs[key].curve if steps > 0})
    adapted_medians, scratch_medians, differences = [], [], []
    for budget in budgets:
        ours, theirs = adapted.at(budget), scratch.at(budget)
        both = [key for key in keys if key in ours and key in theirs]
        adapted_medians.append(float(np.median([ours[key] for key in both])))
        scratch_medians.append(float(np.median([theirs[key] for key in both])))
        differences.append(interval([ours[key] - theirs[key] for key in both]))
    final = float(np.median([scratch.runs[key].final for key in keys]))
    third = max(budgets) / 3
    early = adapted.at(int(third))
    saves = len(early) == len(keys) and float(np.median([early[key] for key in keys])) >= final
    return Comparison(adapted.name, scratch.name, tuple(budgets), tuple(adapted_medians), tuple(scratch_medians),
                      tuple(differences), len(keys), saves)


def shares(method: Method, budget: int) -> dict[float, float]:
    """Threshold -> the share of (body, seed) at or above it at ``budget`` steps."""
    values = list(method.at(budget).values())
    return {threshold: float(np.mean([value >= threshold for value in values])) if values else math.nan
            for threshold in THRESHOLDS}


def goal(method: Method, ceiling: Method | None, held_out: list[str], test: list[str]) -> tuple[float, bool, int]:
    """(share of the held-out bodies at the goal, both test bodies there, bodies counted): a run
    is there at a median >= 0.5 m, or >= 80 % of its specialist's where that is below 0.5 m (the
    specialist of its body and seed); a body, when at least half of its seeds' runs are."""

    def there(key) -> bool:
        dx = method.runs[key].final
        if dx >= 0.5:
            return True
        if ceiling is not None and key in ceiling.runs and ceiling.runs[key].final < 0.5:
            return dx >= 0.8 * ceiling.runs[key].final and ceiling.runs[key].final > 0
        return False

    def body_there(body: str) -> bool:
        return float(np.mean([there(key) for key in method.runs if key[0] == body])) >= 0.5

    held = sorted({key[0] for key in method.runs if key[0] in held_out})
    share = float(np.mean([body_there(body) for body in held])) if held else math.nan
    tests = {key[0] for key in method.runs if key[0] in test}
    return share, tests == set(test) and all(body_there(body) for body in tests), len(held)


def section(methods: dict[str, Method], pairs: list[tuple[str, str]], ceiling: str | None,
            held_out: list[str], test: list[str], minutes: float, figure: str | None = None) -> list[str]:
    """The report's section "A body it has never seen, after N minutes", as markdown lines."""
    lines = [f"## A body it has never seen, after {minutes:g} minutes", ""]
    runs = [run for method in methods.values() for run in method.runs.values()]
    unjudged = sum(not run.remeasured for run in runs)
    lines += ["Each body's median forward displacement dx (m, 6 s) over 16 micro-perturbed RK4 episodes: the start "
              "(zero-shot) at 0 steps and the search's centre every few generations, as the runs measured them; at "
              "the end the selected model (best.json), re-measured on 16 fresh episodes (`decloco evaluate`'s "
              "draws, not the ones it was selected on, where it won among its candidates: the final centre, the "
              "best samples and, adapting, the start)"
              + (f"; {unjudged} of the {len(runs)} runs not re-measured yet: their selection's own number" if unjudged
                 else "") + ". Steps are the search's physics steps "
              "(implicitfast, 1 ms). Intervals: 95 % percentile bootstrap over bodies (scipy.stats.bootstrap, "
              f"{BOOTSTRAP_RESAMPLES:,} resamples).", ""]
    if figure:
        lines += [f"![Median dx over bodies against physics steps, adapted and from scratch]({figure})", ""]
    lines += ["| method | bodies | zero-shot median dx | final median dx [95 %] | ≥ 0.25 m | ≥ 0.5 m | "
              "wall time per body (median, this study's lanes) |", "|---|---:|---:|---:|---:|---:|---:|"]
    for name, method in methods.items():
        runs = list(method.runs.values())
        zero = [run.curve[0][1] for run in runs if run.source]
        final = interval([run.final for run in runs])
        end = max(run.steps for run in runs)
        share = shares(method, end)
        zero_text = f"{np.median(zero):+.3f}" if zero else "—"
        lines.append(f"| {name} | {len(runs)} | {zero_text} | {final[0]:+.3f} [{final[1]:+.3f}, {final[2]:+.3f}] | "
                     f"{share[0.25]:.0%} | {share[0.5]:.0%} | {np.median([run.seconds for run in runs]):.0f} s |")
    lines.append("")
    for adapted_name, scratch_name in pairs:
        if adapted_name not in methods or scratch_name not in methods:
            continue
        comparison = compare(methods[adapted_name], methods[scratch_name])
        lines += [f"**{adapted_name} against {scratch_name}** ({comparison.bodies} bodies, equal steps): "
                  "the median over bodies of each one's dx, the median of the per-body difference, and the "
                  "share of the bodies at 0.25 m and at 0.5 m or more, adapted / from scratch.", "",
                  "| steps | adapted | from scratch | difference [95 %] | ≥ 2× from scratch | ≥ 0.25 m | ≥ 0.5 m |",
                  "|---:|---:|---:|---:|---|---:|---:|"]
        for budget, ours, theirs, difference, worth in zip(comparison.budgets, comparison.adapted_medians,
                                                          comparison.scratch_medians, comparison.differences,
                                                          comparison.worth):
            mine, their = shares(methods[adapted_name], budget), shares(methods[scratch_name], budget)
            lines.append(f"| {budget / 1e6:.2f} M | {ours:+.3f} | {theirs:+.3f} | {difference[0]:+.3f} "
                         f"[{difference[1]:+.3f}, {difference[2]:+.3f}] | {'yes' if worth else 'no'} | "
                         + " | ".join(f"{mine[threshold]:.0%} / {their[threshold]:.0%}" for threshold in THRESHOLDS)
                         + " |")
        verdict = "met" if all(comparison.worth) or comparison.saves_steps else "not met"
        lines += ["", f"The start is worth something (≥ 2× the from-scratch median at every budget, or the "
                      f"from-scratch final distance within a third of the steps): **{verdict}** "
                      f"(within a third: {'yes' if comparison.saves_steps else 'no'}).", ""]
        share, tests, counted = goal(methods[adapted_name], methods.get(ceiling) if ceiling else None, held_out, test)
        if counted:
            lines += [f"Goal (≥ 90 % of the held-out bodies and both test bodies at ≥ 0.5 m, or ≥ 80 % of their "
                      f"specialist's distance where that is below 0.5 m): {share:.0%} of {counted} held-out bodies, "
                      f"test bodies {'both' if tests else 'not both'}: "
                      f"**{'met' if share >= 0.9 and tests else 'not met'}**.", ""]
    return lines


def adaptation_curves(methods: dict[str, Method]):
    """Median dx over bodies against physics steps, one line per method in its controller's
    registry colour (an adapted method the colour itself, a search from scratch of the same kind a
    shade of it, ``figures.series_colours``),
    adapted methods solid and searches from scratch dashed, each with its 95 % band shaded; the
    last point (a star) is the selected model, the best of several candidates, the others the
    centre. The legend sits beside the axes, outside the data."""
    from decloco.reporting.figures import new_axes, series_colours

    figure, axes = new_axes(7.5, 4.2)
    adapted_first = sorted(methods, key=lambda name: not methods[name].adapted)  # they take the kind's own colour
    colours = dict(zip(adapted_first, series_colours([methods[name].controller for name in adapted_first])))
    for name, method in methods.items():
        colour = colours[name]
        budgets = sorted({steps for run in method.runs.values() for steps, _ in run.curve})
        points = [interval(list(method.at(budget).values())) for budget in budgets]
        x = np.array(budgets) / 1e6
        style = "-" if method.adapted else "--"
        axes.plot(x, [p[0] for p in points], marker="o", color=colour, linestyle=style, label=name)
        axes.plot(x[-1:], [points[-1][0]], marker="*", markersize=14, color=colour, linestyle="")
        axes.fill_between(x, [p[1] for p in points], [p[2] for p in points], color=colour, alpha=0.15)
    axes.axhline(0.5, color="0.5", linestyle=":", linewidth=1)
    axes.set_xlabel("physics steps of the search (millions); ● the centre, ★ the selected model")
    axes.set_ylabel("median dx over bodies (m, 6 s)")
    axes.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize="small")
    return figure


def curves_figure(methods: dict[str, Method], path: str | Path) -> None:
    """``adaptation_curves`` written to ``path`` (PNG, atomically: ``figures.save_figure``)."""
    from decloco.reporting.figures import save_figure

    save_figure(adaptation_curves(methods), path, formats=("png",), dpi=120)
