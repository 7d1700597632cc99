"""What a study concludes: the goal check, training-vs-test statistics and the paper's claims,
as typed results computed from the study's numbers by rules stated with each."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from decloco.bodies import TEST_BODIES, TRAIN_BODIES
from decloco.controllers import CONTROLLERS
from decloco.reporting.statistics import cliffs_delta, cohens_d, generalisation_ratio

if TYPE_CHECKING:
    from decloco.reporting.study import Group, Study

GOAL_DISTANCE_M = 0.25  # the goal: every one of the six bodies moves this far along x
GOAL_RATIO = 0.70  # ... and the test bodies' mean is at least this share of the training bodies'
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
    gap: float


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
        training = result.run.best.training_bodies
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


def ablation_of(study: Study, ablates: str) -> Group | None:
    """The first shipped or baseline group whose controller leaves ``ablates`` out of DecLoco."""
    return next((group for group in study.role("shipped") + study.role("baseline")
                 if CONTROLLERS.get(group.runs[0].run.controller_name) is not None
                 and CONTROLLERS[group.runs[0].run.controller_name].ablates == ablates), None)


def paper_claims(study: Study) -> list[Claim]:
    """The paper's claims, each answered from the study's numbers by a fixed rule."""
    goal = study.group(study.goal)
    check = goal_check(goal)
    stats = train_test(goal)
    claims = []
    train_dx = [goal.selected.displacement(body) for body in goal.selected.run.best.training_bodies]
    claims.append(Claim(
        "One shared per-joint controller walks on every training body", f"each training body ≥ {GOAL_DISTANCE_M} m",
        "holds" if min(train_dx) >= GOAL_DISTANCE_M else "does not hold",
        f" for {goal.name}; the training bodies moved {min(train_dx):+.3f} to {max(train_dx):+.3f} m."))
    ratio = stats.ratio
    transfers = ratio >= GOAL_RATIO and all(check.displacement_x[b] >= GOAL_DISTANCE_M for b in TEST_BODIES)
    claims.append(Claim(
        "It transfers zero-shot to unseen bodies",
        f"both test bodies ≥ {GOAL_DISTANCE_M} m and test/train ≥ {GOAL_RATIO:.0%}",
        "holds" if transfers else "does not hold",
        f"; over {len(goal.runs)} seed(s) the test bodies reach {percent(ratio)} of the training bodies' mean dx "
        f"(Cohen's d {number(stats.d_dx)}, Cliff's δ {number(stats.delta_dx)})."))
    without_neighbours = ablation_of(study, "neighbours")
    if without_neighbours is not None:
        ours, theirs = seed_means(goal, study), seed_means(without_neighbours, study)
        spread = max(np.std(ours), np.std(theirs), 1e-9)
        difference = float(np.mean(ours) - np.mean(theirs))
        claims.append(Claim(
            "Neighbour inputs barely matter",
            f"the mean all-body dx of {goal.name} and {without_neighbours.name} differ by at most twice the larger "
            "seed standard deviation",
            "holds" if abs(difference) <= 2 * spread else "does not hold",
            f"; difference {difference:+.3f} m, seed sd {spread:.3f} m."))
    mlp = ablation_of(study, "sinusoids")
    if mlp is not None:
        ours, theirs = seed_means(goal, study), seed_means(mlp, study)
        claims.append(Claim(
            "The SCN beats the MLP", "higher mean all-body dx over seeds",
            "holds" if np.mean(ours) > np.mean(theirs) else "does not hold",
            f"; {goal.name} {np.mean(ours):+.3f} m, {mlp.name} {np.mean(theirs):+.3f} m."))
    paper = study.group(study.paper) if study.paper else None
    if paper is not None:
        moved = [paper.selected.displacement(b) for b in SIX]
        claims.append(Claim(
            "The paper's exact fitness", f"|dx| ≥ {GOAL_DISTANCE_M} m on all six bodies",
            "walks" if min(abs(v) for v in moved) >= GOAL_DISTANCE_M else "does not walk",
            f": |dx| from {min(abs(v) for v in moved):.3f} to {max(abs(v) for v in moved):.3f} m.",
            qualifier="(3·dx² − M − σ_A, min) at this budget"))
    return claims


def specialist_gaps(study: Study) -> list[SpecialistGap]:
    goal = study.group(study.goal)
    return [SpecialistGap(body, group.name, goal.name, group.mean_displacement(body) - goal.mean_displacement(body))
            for group in study.role("specialist") for body in group.runs[0].run.best.training_bodies]


def number(value: float, form: str = "+.2f") -> str:
    """A statistic for a table: 'n/a' where it is undefined."""
    return "n/a" if not math.isfinite(value) else f"{value:{form}}"


def percent(value: float) -> str:
    return "n/a" if not math.isfinite(value) else f"{value:.0%}"
