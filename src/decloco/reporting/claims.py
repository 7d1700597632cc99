"""What a study concludes: the goal check, training-vs-test statistics and the paper's claims,
as typed results computed from the study's numbers by rules stated with each."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from decloco.bodies import TEST_BODIES, TRAIN_BODIES
from decloco.controllers import CONTROLLERS
from decloco.reporting.evaluation import TRANSFER_THRESHOLDS_M
from decloco.reporting.statistics import (
    RATIO_MIN_TRAINING_M, Interval, bootstrap_difference, bootstrap_mean, bootstrap_ratio, cliffs_delta, cohens_d, decide,
    generalisation_ratio, interquartile_mean, performance_profile, probability_of_improvement, ONE_SEED,
)

from decloco.reporting.results import Group, Study

GOAL_DISTANCE_M = 0.25  # the goal: every one of the six bodies moves this far along x
GOAL_RATIO = 0.70  # ... and the test bodies' mean is at least this share of the training bodies'
EQUIVALENCE_MARGIN_M = 0.10  # "barely matters": two controllers' all-body dx within this of each other
SIX = (*TRAIN_BODIES, *TEST_BODIES)


@dataclass(frozen=True)
class GoalCheck:
    """The goal on a group's selected model: dx per body of the six, the test/train ratio, the verdict."""

    displacement_x: dict[str, float]
    ratio: float
    short: dict[str, float]  # bodies below GOAL_DISTANCE_M and their dx
    met: bool


@dataclass(frozen=True)
class TrainTest:
    """A group's training and test bodies, pooled over its seeds: mean dx, ratio and effect sizes."""

    train_dx: float
    test_dx: float
    ratio: float
    d_dx: float
    delta_dx: float
    d_f: float
    delta_f: float


@dataclass(frozen=True)
class Claim:
    """One of the paper's claims, its rule, the verdict the rule gives and the numbers behind it.

    qualifier: words between the claim and its verdict ("… at this budget **walks**").
    """

    statement: str
    rule: str
    verdict: str
    evidence: str
    qualifier: str = ""


@dataclass(frozen=True)
class SpecialistGap:
    """How much further a specialist moves on its body than the goal's generalist (means over seeds)."""

    body: str
    specialist: str
    generalist: str
    gap: Interval  # specialist − generalist seed means and its bootstrap interval


def goal_check(group: Group) -> GoalCheck:
    result = group.selected
    dx = {body: result.displacement(body) for body in SIX if body in result.report.bodies}
    train = [dx[body] for body in TRAIN_BODIES if body in dx]
    test = [dx[body] for body in TEST_BODIES if body in dx]
    ratio = generalisation_ratio(train, test)
    short = {body: value for body, value in dx.items() if value < GOAL_DISTANCE_M}
    met = len(dx) == len(SIX) and not short and ratio >= GOAL_RATIO
    return GoalCheck(displacement_x=dx, ratio=ratio, short=short, met=met)


def train_test(group: Group) -> TrainTest:
    train_dx, test_dx, train_f, test_f = [], [], [], []
    for result in group.runs:
        training = result.training
        for body in training:
            train_dx.append(result.displacement(body))
            train_f.append(result.fitness(body))
        for body in TEST_BODIES:
            if body not in training:
                test_dx.append(result.displacement(body))
                test_f.append(result.fitness(body))
    return TrainTest(train_dx=float(np.mean(train_dx)), test_dx=float(np.mean(test_dx)),
                     ratio=generalisation_ratio(train_dx, test_dx),
                     d_dx=cohens_d(train_dx, test_dx), delta_dx=cliffs_delta(train_dx, test_dx),
                     d_f=cohens_d(train_f, test_f), delta_f=cliffs_delta(train_f, test_f))


def seed_means(group: Group, study: Study) -> list[float]:
    """Per seed, the mean dx over every body of the study."""
    return [float(np.mean([r.displacement(b) for b in study.bodies])) for r in group.runs]


def seed_values(group: Group, body: str) -> list[float]:
    """Per seed, the dx of the seed's best solution on ``body``."""
    return [result.displacement(body) for result in group.runs]


def ablation_of(study: Study, ablates: str) -> Group | None:
    """The first shipped or baseline group whose controller leaves ``ablates`` out of DecLoco."""
    return next((group for group in study.role("shipped") + study.role("baseline")
                 if CONTROLLERS.get(group.runs[0].run.controller_name) is not None
                 and CONTROLLERS[group.runs[0].run.controller_name].ablates == ablates), None)


def _bodies_text(intervals: dict[str, Interval], form: str = "+.2f") -> str:
    return ", ".join(f"{body} {interval.text(form, ' m')}" for body, interval in intervals.items())


def paper_claims(study: Study) -> list[Claim]:
    """The paper's claims, each decided over the seeds by a stated test: 95 % percentile bootstrap
    intervals over seeds (statistics.py), 'undecided' where an interval straddles the threshold."""
    goal = study.group(study.goal)
    claims = []
    training = goal.selected.training
    walks = {body: bootstrap_mean(seed_values(goal, body)) for body in training}
    claims.append(Claim(
        "One shared per-joint controller walks on every training body",
        f"the 95 % interval of each training body's seed-mean dx lies at or above {GOAL_DISTANCE_M} m",
        decide(walks.values(), GOAL_DISTANCE_M),
        f" for {goal.name} over {len(goal.runs)} seed(s), dx: {_bodies_text(walks)}."))
    stats = train_test(goal)
    test_bodies = [body for body in TEST_BODIES if body not in training]
    tests = {body: bootstrap_mean(seed_values(goal, body)) for body in test_bodies}
    ratio = bootstrap_ratio([np.mean([r.displacement(b) for b in test_bodies]) for r in goal.runs],
                            [np.mean([r.displacement(b) for b in training]) for r in goal.runs])
    verdicts = [decide(tests.values(), GOAL_DISTANCE_M), decide([ratio], GOAL_RATIO)]
    transfer = next((v for v in verdicts if v.startswith("does not hold")), None) or next(
        (v for v in verdicts if v != "holds"), "holds")
    claims.append(Claim(
        "It transfers zero-shot to unseen bodies",
        f"the 95 % intervals of both test bodies' seed-mean dx at or above {GOAL_DISTANCE_M} m and of the "
        f"test/train ratio at or above {GOAL_RATIO:.0%}",
        transfer,
        f"; {_bodies_text(tests)}; test/train {ratio.text('.0%')} "
        f"(pooled: Cohen's d {number(stats.d_dx)}, Cliff's δ {number(stats.delta_dx)})."))
    without_neighbours = ablation_of(study, "neighbours")
    if without_neighbours is not None:
        difference = bootstrap_difference(seed_means(goal, study), seed_means(without_neighbours, study))
        claims.append(Claim(
            "Neighbour inputs barely matter",
            f"the 95 % interval of the difference of seed means of all-body dx ({goal.name} − "
            f"{without_neighbours.name}) lies within ±{EQUIVALENCE_MARGIN_M} m; it does not hold when the "
            "interval excludes 0",
            _equivalence(difference, EQUIVALENCE_MARGIN_M),
            f"; difference {difference.text('+.3f', ' m')} over {len(goal.runs)} and "
            f"{len(without_neighbours.runs)} seeds."))
    mlp = ablation_of(study, "sinusoids")
    if mlp is not None:
        difference = bootstrap_difference(seed_means(goal, study), seed_means(mlp, study))
        claims.append(Claim(
            "The SCN beats the MLP",
            f"the 95 % interval of the difference of seed means of all-body dx ({goal.name} − {mlp.name}) "
            "lies above 0",
            decide([difference], 0.0),
            f"; difference {difference.text('+.3f', ' m')} over {len(goal.runs)} and {len(mlp.runs)} seeds."))
    paper = study.group(study.paper) if study.paper else None
    if paper is not None:
        moved = {body: bootstrap_mean(np.abs(seed_values(paper, body))) for body in SIX}
        verdict = decide(moved.values(), GOAL_DISTANCE_M).replace("does not hold", "does not walk")
        claims.append(Claim(
            "The paper's exact fitness",
            f"the 95 % interval of each of the six bodies' seed-mean |dx| at or above {GOAL_DISTANCE_M} m",
            verdict.replace("holds", "walks"),
            f": over {len(paper.runs)} seed(s), |dx|: {_bodies_text(moved, '.2f')}.",
            qualifier="(3·dx² − M − σ_A, min) at this budget"))
    return claims


def _equivalence(difference: Interval, margin: float) -> str:
    """Equivalence within ±margin (the interval inside it), difference (the interval excludes 0),
    else undecided; one seed: no verdict (``ONE_SEED``)."""
    if not difference.defined:
        return ONE_SEED
    if -margin <= difference.low and difference.high <= margin:
        return "holds"
    return "does not hold" if difference.low > 0 or difference.high < 0 else "undecided"


def specialist_gaps(study: Study) -> list[SpecialistGap]:
    goal = study.group(study.goal)
    return [SpecialistGap(body, group.name, goal.name,
                          bootstrap_difference(seed_values(group, body), seed_values(goal, body)))
            for group in study.role("specialist") for body in group.runs[0].training]


def number(value: float, form: str = "+.2f") -> str:
    """A statistic for a table: 'n/a' where it is undefined."""
    return "n/a" if not math.isfinite(value) else f"{value:{form}}"


def percent(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.0%}"


GENERALIST = "generalist"  # models/generalist.json: the best-transferring group's selected seed
GENERALIST_SHARE_M = TRANSFER_THRESHOLDS_M[0]  # the generalist's goal: this far (0.15 m) on at least
# GENERALIST_SHARE of the held-out bodies
GENERALIST_SHARE = 0.80
GENERALIST_RATIO = 0.70  # ... and its held-out median at least this share of its training-pool median
STRETCH_OF_SPECIALIST = 0.80  # the stretch: on gecko within this share of the gecko specialist


@dataclass(frozen=True)
class TransferRow:
    """A group on the held-out bodies, each statistic a mean over its seeds with its interval."""

    group: str
    controller: str
    pool: str  # what the runs trained on, as their config names it
    pool_size: int
    seeds: int
    held_out: Interval  # median over held-out bodies of each body's median dx
    share_low: Interval  # share of held-out bodies at least TRANSFER_THRESHOLDS_M[0]
    share_high: Interval
    training: Interval  # median over the measured training bodies of each body's median dx
    ratio: Interval  # held-out median over training median (paired by seed)
    test: dict[str, Interval]  # babyb, gecko: dx
    held_out_xy: Interval  # median over held-out bodies of each body's median planar distance |xy|
    share_forward: Interval  # share of held-out bodies moving >= TRANSFER_THRESHOLDS_M[0] in the plane, dx > 0
    test_xy: dict[str, Interval]  # babyb, gecko: |xy|
    held_out_turn: Interval  # median over held-out bodies of each body's median |net turn| (degrees)


@dataclass(frozen=True)
class PoolComparison:
    """A generalist group against the shipped group of its controller: held-out median dx."""

    controller: str
    group: str
    baseline: str
    difference: Interval  # group − baseline, difference of seed means
    verdict: str  # 'transfers better' | 'does not transfer better' | 'undecided' (+ one-seed note)


@dataclass(frozen=True)
class GeneralistCheck:
    """The generalist goal on models/generalist.json (the best-transferring group's selected seed)."""

    group: str
    run: str
    test: dict[str, float]  # babyb, gecko: median dx over the study's repeats
    held_out: float
    share: float  # of held-out bodies at least GENERALIST_SHARE_M
    training: float
    ratio: float
    met: bool
    specialist: float | None  # the gecko specialist's seed-mean dx on gecko, if the study has one

    @property
    def stretch(self) -> bool | None:
        """Within STRETCH_OF_SPECIALIST of the gecko specialist on gecko (None: no specialist)."""
        if self.specialist is None:
            return None
        return self.test.get("gecko", math.nan) >= STRETCH_OF_SPECIALIST * self.specialist


def _held_out_numbers(result) -> dict[str, float]:
    summary = result.transfer.transfer()["other"]
    low, high = TRANSFER_THRESHOLDS_M
    return {"held_out": result.held_out_median, "share_low": summary[f"share_at_least_{low:g}_m"][0],
            "share_high": summary[f"share_at_least_{high:g}_m"][0], "training": result.training_median,
            "held_out_xy": summary["median_displacement_xy"][0], "share_forward": summary["share_moving_forward"][0],
            "held_out_turn": summary.get("median_abs_net_turn_deg", [math.nan])[0]}


def transfer_rows(study: Study) -> list[TransferRow]:
    rows = []
    for group in study.transfer_groups:
        numbers = [_held_out_numbers(result) for result in group.runs]
        column = {key: [n[key] for n in numbers] for key in numbers[0]}
        first = group.runs[0].run
        rows.append(TransferRow(
            group.name, first.controller_name, ", ".join(first.best.training_bodies), len(first.pool), len(group.runs),
            bootstrap_mean(column["held_out"]), bootstrap_mean(column["share_low"]),
            bootstrap_mean(column["share_high"]), bootstrap_mean(column["training"]),
            bootstrap_ratio(column["held_out"], column["training"]),
            {body: bootstrap_mean(seed_values(group, body)) for body in TEST_BODIES},
            bootstrap_mean(column["held_out_xy"]), bootstrap_mean(column["share_forward"]),
            {body: bootstrap_mean([result.planar(body) for result in group.runs]) for body in TEST_BODIES},
            bootstrap_mean(column["held_out_turn"])))
    return rows


def pool_comparisons(study: Study) -> list[PoolComparison]:
    """Per controller, every generalist group's held-out median dx against the shipped group of
    the same controller (the study's usual training pool)."""
    comparisons = []
    for group in study.transfer_groups:
        if group.role != "generalist":
            continue
        controller = group.runs[0].run.controller_name
        baseline = next((other for other in study.transfer_groups if other.role == "shipped"
                         and other.runs[0].run.controller_name == controller), None)
        if baseline is None:
            continue
        difference = bootstrap_difference(_seed_held_out(group), _seed_held_out(baseline))
        verdict = decide([difference], 0.0)
        verdict = verdict.replace("does not hold", "does not transfer better").replace("holds", "transfers better")
        comparisons.append(PoolComparison(controller, group.name, baseline.name, difference, verdict))
    return comparisons


@dataclass(frozen=True)
class InputComparison:
    """A kind that knows its body (its registry entry ``adds`` something) against a paper kind
    trained on the same pool: held-out median dx, difference of seed means."""

    group: str
    controller: str
    adds: str
    baseline: str
    difference: Interval
    verdict: str  # 'carries better' | 'does not carry better' | 'undecided'


def knows_its_body(controller: str) -> bool:
    """A controller kind that adds something to DecLoco (docs/controllers.md): its groups are the
    rows of "Which inputs let a shared controller carry to new bodies"."""
    return CONTROLLERS.get(controller) is not None and bool(CONTROLLERS[controller].adds)


def body_aware_groups(study: Study) -> list[Group]:
    """The transfer groups whose controller kind adds something to DecLoco (docs/controllers.md)."""
    return [group for group in study.transfer_groups if knows_its_body(group.runs[0].run.controller_name)]


def input_comparisons(study: Study) -> list[InputComparison]:
    """Each body-aware group against every paper kind's group (DecLoco, SCN-0, ...) trained on the
    same pool: the 95 % bootstrap interval over seeds of the difference of held-out medians."""
    comparisons = []
    for group in body_aware_groups(study):
        pool = group.runs[0].run.best.training_bodies
        name = group.runs[0].run.controller_name
        for other in study.transfer_groups:
            kind = CONTROLLERS.get(other.runs[0].run.controller_name)
            if (kind is None or kind.adds or other.role not in ("shipped", "generalist")
                    or other.runs[0].run.best.training_bodies != pool):
                continue
            difference = bootstrap_difference(_seed_held_out(group), _seed_held_out(other))
            verdict = decide([difference], 0.0)
            verdict = verdict.replace("does not hold", "does not carry better").replace("holds", "carries better")
            comparisons.append(InputComparison(group.name, name, CONTROLLERS[name].adds, other.name, difference,
                                               verdict))
    return comparisons


def held_out_scores(group: Group) -> np.ndarray:
    """(seeds, held-out bodies): each seed's median dx on each held-out body, bodies in the
    transfer set's order."""
    return np.array([[body.median("displacement_x")[0] for body in result.transfer.group("other")]
                     for result in group.runs], dtype=np.float64)


@dataclass(frozen=True)
class TransferAggregate:
    """A group on the held-out bodies over all its (seed, body) pairs, as rliable aggregates them:
    the IQM of the median dx, the share reaching TRANSFER_THRESHOLDS_M[0] (the performance
    profile there), and the probability that it beats the reference group on a body; each with
    its 95 % bootstrap interval over bodies."""

    group: str
    seeds: int
    bodies: int
    iqm: Interval
    share_low: Interval
    improvement: Interval | None  # P(this group > the reference) per body; None for the reference itself
    verdict: str


def improvement_verdict(improvement: Interval) -> str:
    """"better" when the interval of P(X > Y) lies above 0.5, "worse" below, else "undecided"."""
    if not improvement.defined or improvement.low <= 0.5 <= improvement.high:
        return "undecided"
    return "better" if improvement.low > 0.5 else "worse"


def transfer_aggregates(study: Study) -> tuple[str, list[TransferAggregate]]:
    """(the reference group, every transfer group's aggregates): the reference is the study's
    goal group (DecLoco as the paper trains it) where it has transfer runs, else the first. A
    group is "better" than the reference when the interval of its probability of improvement
    lies above 0.5, "worse" when below, else "undecided". The intervals resample bodies, so a
    one-seed group has one too, but no verdict ("untested (one seed)"): over bodies, the interval
    holds its one trained model's luck fixed, and the claim is about the method."""
    groups = study.transfer_groups
    if not groups:
        return "", []
    reference = next((group for group in groups if group.name == study.goal), groups[0])
    theirs = held_out_scores(reference)
    low = TRANSFER_THRESHOLDS_M[0]
    rows = []
    for group in groups:
        scores = held_out_scores(group)
        profile = performance_profile(scores, [low])
        share = Interval(float(profile.share[0]), float(profile.low[0]), float(profile.high[0]))
        improvement = None if group is reference else probability_of_improvement(scores, theirs)
        verdict = ("" if improvement is None else ONE_SEED if min(len(group.runs), len(reference.runs)) < 2
                   else improvement_verdict(improvement))
        rows.append(TransferAggregate(group.name, scores.shape[0], scores.shape[1], interquartile_mean(scores),
                                      share, improvement, verdict))
    return reference.name, rows


def _seed_held_out(group: Group) -> list[float]:
    return [result.held_out_median for result in group.runs]


def generalist_check(study: Study) -> GeneralistCheck | None:
    group = study.generalist
    if group is None:
        return None
    result = group.selected
    numbers = _held_out_numbers(result)
    share = numbers["share_low"]
    test = {body: result.displacement(body) for body in TEST_BODIES if body in result.report.bodies}
    ratio = numbers["held_out"] / numbers["training"] if numbers["training"] >= RATIO_MIN_TRAINING_M else math.nan
    met = (len(test) == len(TEST_BODIES) and all(value >= GOAL_DISTANCE_M for value in test.values())
           and share >= GENERALIST_SHARE and ratio >= GENERALIST_RATIO)
    specialist = next((other for other in study.role("specialist")
                       if "gecko" in other.runs[0].training and "gecko" in other.runs[0].report.bodies), None)
    return GeneralistCheck(group.name, result.run.name, test, numbers["held_out"], share, numbers["training"],
                           ratio, met, specialist.mean_displacement("gecko") if specialist else None)


PHYSICS_SIX_MARGIN_M = 0.05  # a physics group is "at least as good" when its seed mean of the six
PHYSICS_HELD_OUT_MARGIN_M = 0.02  # bodies' mean median dx, and of the held-out median, are no more
# than these below its shipped group's, over the same seeds (docs/fitness-study.md §10's rule)


@dataclass(frozen=True)
class PhysicsComparison:
    """A physics group (trained on other physics, judged on its shipped group's) against the shipped
    group's runs of the same seeds: seed means, paired differences and the rule's verdict."""

    group: str
    baseline: str
    seeds: tuple[int, ...]
    trained: str  # the group's training physics, in words
    baseline_trained: str
    judge: str
    six: tuple[float, float]  # seed means (group, baseline) of the mean over the six bodies of median dx
    held_out: tuple[float, float]  # seed means of the held-out median dx
    six_difference: Interval  # group − baseline, paired by seed, with its bootstrap interval
    held_out_difference: Interval
    wall_seconds: tuple[float, float]  # seed means of the training's wall time
    physics_steps: tuple[float, float]  # seed means

    @property
    def met(self) -> bool:
        return (self.six_difference.value >= -PHYSICS_SIX_MARGIN_M
                and self.held_out_difference.value >= -PHYSICS_HELD_OUT_MARGIN_M)


def _six_mean(result) -> float:
    return float(np.mean([result.displacement(body) for body in SIX]))


def physics_comparisons(study: Study) -> list[PhysicsComparison]:
    """Each physics group against the runs of its ``against`` group with the same seeds."""
    comparisons = []
    for group in study.role("physics"):
        if group.against is None or group not in study.transfer_groups:
            continue
        baseline = study.group(group.against)
        by_seed = {result.seed: result for result in baseline.runs}
        pairs = [(result, by_seed[result.seed]) for result in group.runs if result.seed in by_seed]
        if not pairs:
            continue

        def both(measure) -> tuple[list[float], list[float]]:
            return [measure(mine) for mine, _ in pairs], [measure(theirs) for _, theirs in pairs]

        six, held_out = both(_six_mean), both(lambda result: result.held_out_median)
        wall = both(lambda result: result.run.wall_seconds)
        steps = both(lambda result: float(result.physics_steps))
        first, theirs = pairs[0][0].run.best, pairs[0][1].run.best
        comparisons.append(PhysicsComparison(
            group.name, baseline.name, tuple(mine.seed for mine, _ in pairs),
            (first.training_simulation or first.simulation).physics,
            (theirs.training_simulation or theirs.simulation).physics, first.simulation.physics,
            (float(np.mean(six[0])), float(np.mean(six[1]))),
            (float(np.mean(held_out[0])), float(np.mean(held_out[1]))),
            bootstrap_mean(np.subtract(*six)), bootstrap_mean(np.subtract(*held_out)),
            (float(np.mean(wall[0])), float(np.mean(wall[1]))), (float(np.mean(steps[0])), float(np.mean(steps[1])))))
    return comparisons
