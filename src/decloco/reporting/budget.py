"""The paper's experiment at its own budget: its Figures 6 to 8 read the paper's way, and what the
paper says of them checked by rules stated before the numbers.

The manifest's ``paper_budget`` names the groups trained with ``--preset paper`` (popsize 254,
four bodies, 6 s, RK4) towards the paper's reading generation (``[run] read_best_at``, 150).
A run still training is reported as far as it has gone: its curve so far, its best so far, and
every claim about the reading generation "not reached". The paper ran one seed per controller,
and so can the compute here: a rule over seeds gives one seed no verdict, "untested (one
seed)", its numbers beside it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from decloco.bodies import TEST_BODIES
from decloco.controllers import CONTROLLERS
from decloco.reporting.claims import GOAL_DISTANCE_M, SIX
from decloco.reporting.results import Group, RunResult, Study
from decloco.reporting.runs import running_best, running_worst
from decloco.reporting.statistics import ONE_SEED, bootstrap_mean, decide

PAPER_GENERATIONS = 400  # the paper's hyperparameter table
PAPER_POPSIZE = 254
PAPER_CONVERGED_BY = 100  # "the fitness tends to converge rather quickly after 100 generations"
LATE_GAIN_SHARE = 0.05  # converged by then: at most this share of the best-so-far's gain comes later
STABLE_SPREAD_M = 0.05  # "stable": on every body, dx's p10 to p90 over the perturbed episodes within this
ALIKE_SHARE = 0.10  # two kinds "perform equally well": training fitness within this share of DecLoco's
SLOWER_BODIES = ("insect", "spider")  # "both the test bodies seem to perform better than Insect and Spider"


def paper_steps(generations: int, seconds: float = 6.0, timestep: float = 0.001, bodies: int = 4) -> int:
    """The physics steps of the paper's search to ``generations`` (its popsize, four bodies, 6 s at 1 ms)."""
    return PAPER_POPSIZE * generations * bodies * round(seconds / timestep)


@dataclass(frozen=True)
class Kinetics:
    """One run's fitness curve read the paper's way (Figure 6), at the reading generation or as far
    as the run has gone.

    at: the generation read (the reading one, or the last logged); best, worst: the best and worst
    fitness seen up to it; median: that generation's median; gain: best at ``at`` minus best at
    generation 1; late_share: the share of the gain after PAPER_CONVERGED_BY (nan before then);
    settled: the first generation whose best so far is within LATE_GAIN_SHARE of the gain of the
    best at ``at``.
    """

    done: int
    planned: int
    reading: int
    at: int
    best: float
    worst: float
    median: float
    gain: float
    late_share: float
    settled: int

    @property
    def complete(self) -> bool:
        return self.done >= self.reading

    @property
    def range(self) -> float:
        """The extension of the fitnesses seen so far (the paper's "range"), best minus worst."""
        return self.best - self.worst


def kinetics(result: RunResult) -> Kinetics:
    generations = result.run.generations
    config = result.run.best.metadata.get("config", {}).get("run", {})
    numbers = generations["generation"].astype(int)
    planned = int(config.get("generations", numbers[-1]))
    reading = int(config.get("read_best_at", 150))
    index = int(np.searchsorted(numbers, min(reading, numbers[-1]), side="right")) - 1
    best, worst = running_best(generations)[: index + 1], running_worst(generations)[: index + 1]
    gain = float(best[-1] - best[0])
    late = np.searchsorted(numbers, PAPER_CONVERGED_BY, side="right") - 1
    late_share = (float((best[-1] - best[late]) / gain) if gain > 0 else 0.0) if numbers[index] >= PAPER_CONVERGED_BY \
        else math.nan
    settled = int(numbers[int(np.argmax(best >= best[-1] - LATE_GAIN_SHARE * gain))])
    return Kinetics(done=int(numbers[-1]), planned=planned, reading=reading, at=int(numbers[index]),
                    best=float(best[-1]), worst=float(worst[-1]), median=float(generations["median"][index]),
                    gain=gain, late_share=late_share, settled=settled)


PACE_GENERATIONS = 10  # the projection reads the pace of the last this many generations


def pace(result: RunResult) -> tuple[float, float]:
    """(seconds per generation, training physics steps per second) over the last PACE_GENERATIONS
    generations of its log: the pace a projection of the rest of the run reads."""
    wall = np.asarray(result.run.generations.get("wall_seconds", np.full(1, np.nan)), dtype=float)[-PACE_GENERATIONS:]
    seconds = float(np.nanmean(wall)) if np.isfinite(wall).any() else math.nan
    simulation = result.run.best.training_simulation or result.run.best.simulation
    steps = result.compute()[0] / len(result.run.generations["generation"]) * simulation.steps  # one generation's
    return seconds, steps / seconds if seconds > 0 else math.nan


def milestones(result: RunResult, every: int = 25) -> list[dict[str, float]]:
    """Figure 6 as a table: generation 1, every ``every``-th and the last, each with the
    generation's median, the best and worst seen so far and the centre's perturbed fitness
    (nan where the run did not measure it)."""
    generations = result.run.generations
    numbers = generations["generation"].astype(int)
    best, worst = running_best(generations), running_worst(generations)
    centre = generations.get("center_fitness", np.full(len(numbers), np.nan))
    keep = sorted({0, len(numbers) - 1, *np.flatnonzero(numbers % every == 0)})
    return [{"generation": int(numbers[i]), "median": float(generations["median"][i]), "best": float(best[i]),
             "worst": float(worst[i]), "centre": float(centre[i])} for i in keep]


@dataclass(frozen=True)
class BudgetClaim:
    """What the paper says of a figure, the rule that decides it here, the verdict, the numbers."""

    figure: str  # what of the paper it is about: "Figure 6", "Locomotion"
    says: str
    rule: str
    verdict: str
    evidence: str


def _one_seed(holds: bool, seeds: int) -> str:
    return ONE_SEED if seeds == 1 else "holds" if holds else "does not hold"


def _all_seeds(values: list[bool]) -> str:
    """holds when every seed meets the rule, does not hold when none does, else undecided."""
    if len(values) == 1:
        return _one_seed(values[0], 1)
    return "holds" if all(values) else "does not hold" if not any(values) else "undecided"


def budget_claims(study: Study, group: Group) -> list[BudgetClaim]:
    """The paper's sentences about Figures 6 to 8, decided on ``group`` (a paper-budget group)."""
    curves = [kinetics(result) for result in group.runs]
    complete = all(curve.complete for curve in curves)
    waiting = "not reached yet (" + ", ".join(f"generation {c.done} of {c.reading}" for c in curves) + ")"
    bodies = [result.report.bodies for result in group.runs]
    six = [name for name in SIX if all(name in each for each in bodies)]
    moved = {name: bootstrap_mean([abs(float(each[name].median("displacement_x")[0])) for each in bodies])
             for name in six}
    claims = [BudgetClaim(
        "Locomotion", "a decentralized controller that makes the robots walk, on the training bodies and "
                      "zero-shot on the test bodies",
        f"the 95 % interval of each of the six bodies' seed-mean |dx| at or above {GOAL_DISTANCE_M} m (the study's "
        "rule for the paper's fitness, which rewards dx² in either direction)",
        decide(moved.values(), GOAL_DISTANCE_M).replace("holds", "walks").replace("does not hold", "does not walk"),
        "|dx|: " + ", ".join(f"{name} {interval.text('.2f', ' m')}" for name, interval in moved.items()) + ".")]
    claims.append(BudgetClaim(
        "Figure 6", "the fitness tends to converge rather quickly after 100 generations, the same best solution "
             "kept for more than 100 more",
        f"at most {LATE_GAIN_SHARE:.0%} of the gain of the best fitness so far, from generation 1 to the "
        f"reading generation, comes after generation {PAPER_CONVERGED_BY}",
        (waiting if not complete else
         f"untested: the run reads its best at generation {curves[0].reading}, before {PAPER_CONVERGED_BY}"
         if not all(math.isfinite(curve.late_share) for curve in curves) else
         _all_seeds([curve.late_share <= LATE_GAIN_SHARE for curve in curves])),
        "; ".join(f"seed {result.seed}: best {curve.best:+.3f} at generation {curve.at} (from "
                  f"{curve.best - curve.gain:+.3f}), "
                  + (f"{curve.late_share:.1%} of the gain after generation {PAPER_CONVERGED_BY}, "
                     if math.isfinite(curve.late_share) else "")
                  + f"within {LATE_GAIN_SHARE:.0%} of it from generation {curve.settled}"
                  for result, curve in zip(group.runs, curves)) + "."))
    shown = [name for name in (*SLOWER_BODIES, *TEST_BODIES) if all(name in each for each in bodies)]
    if len(shown) == len(SLOWER_BODIES) + len(TEST_BODIES):
        fitness = [{name: float(each[name].median("fitness")[0]) for name in shown} for each in bodies]
        claims.append(BudgetClaim(
            "Figure 7a", "both the test bodies seem to perform better than Insect and Spider",
            "the median fitness of each test body lies above those of insect and spider",
            _all_seeds([min(f[b] for b in TEST_BODIES) > max(f[b] for b in SLOWER_BODIES) for f in fitness]),
            "; ".join(f"seed {result.seed}: " + ", ".join(f"{name} {f[name]:+.3f}" for name in shown)
                      for result, f in zip(group.runs, fitness)) + "."))
    widths = [{name: float(each[name].quantile("displacement_x", 0.9)[0] - each[name].quantile("displacement_x", 0.1)[0])
               for name in six} for each in bodies]
    claims.append(BudgetClaim(
        "Figure 7a", "the deviation of fitness among simulations over the same body is 0: the solution is stable "
              "and deterministic",
        f"on each of the six bodies, dx's p10 to p90 over the {study.repeats} micro-perturbed episodes spans at most "
        f"{STABLE_SPREAD_M} m (unperturbed episodes repeat exactly here, by construction)",
        _all_seeds([max(width.values()) <= STABLE_SPREAD_M for width in widths]),
        "; ".join(f"seed {result.seed}: widest {max(width, key=width.get)} {max(width.values()):.3f} m"
                  for result, width in zip(group.runs, widths)) + "."))
    claims += _kinds_alike(study, group, curves, complete)
    if not complete:  # the model claims read the best so far: provisional until the reading generation
        claims = [claim if claim.verdict.startswith(("not reached", "untested:")) else
                  dataclasses.replace(claim, verdict=f"{waiting}; so far, {claim.verdict}") for claim in claims]
    return claims


def _kinds_alike(study: Study, group: Group, curves: list[Kinetics], complete: bool) -> list[BudgetClaim]:
    """Figure 8: DecLoco against SCN-0 (and MLP-4) at the same budget, where the manifest has them.
    Decided in DecLoco's section only: an ablation's own group is what DecLoco is compared with."""
    kind = CONTROLLERS.get(group.runs[0].run.controller_name)
    if kind is not None and kind.ablates:
        return []
    others = {CONTROLLERS[g.runs[0].run.controller_name].ablates: g for g in budget_groups(study)
              if g is not group and g.runs[0].run.controller_name in CONTROLLERS}
    scn0 = others.get("neighbours")
    says = ("DecLoco seems to perform equally as well as SCN-0, albeit with faster convergence; SCN-0 has a "
            "larger fitness range than DecLoco")
    rule = (f"the training fitness of DecLoco's and SCN-0's selected seeds (perturbed re-runs) within "
            f"{ALIKE_SHARE:.0%} of DecLoco's; the range: best minus worst fitness seen by the reading generation")
    if scn0 is None:
        return [BudgetClaim("Figure 8", says, rule, "untested: no SCN-0 run at this budget", "")]
    theirs = [kinetics(result) for result in scn0.runs]
    if not complete or not all(curve.complete for curve in theirs):
        return [BudgetClaim("Figure 8", says, rule, "not reached yet", "")]
    mine, other = group.selected.training_fitness, scn0.selected.training_fitness
    gap = abs(mine - other)
    alike = gap <= ALIKE_SHARE * abs(mine)
    seeds = min(len(group.runs), len(scn0.runs))
    return [BudgetClaim(
        "Figure 8", says, rule, _one_seed(alike, seeds),
        f"training fitness {mine:+.3g} against {other:+.3g} (apart by {gap:.3g}, "
        f"{gap / abs(mine) if mine else np.inf:.0%} of DecLoco's); "
        f"range {np.mean([c.range for c in curves]):.1f} against {np.mean([c.range for c in theirs]):.1f}; "
        f"within {LATE_GAIN_SHARE:.0%} of the best from "
        f"generation {curves[0].settled} against {theirs[0].settled}.")]


def budget_groups(study: Study) -> list[Group]:
    return [group for name in study.paper_budget if (group := study.group(name)) is not None]
