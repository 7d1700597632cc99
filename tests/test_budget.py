"""The paper's experiment at its budget: Figure 6 read the paper's way and its claims decided by rule."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from decloco.reporting.budget import (
    LATE_GAIN_SHARE, PAPER_CONVERGED_BY, budget_claims, kinetics, milestones, pace, paper_steps,
)
from decloco.reporting.claims import SIX
from decloco.reporting.results import Group, Study


def _generations(best: np.ndarray) -> dict[str, np.ndarray]:
    """A log whose generation g has best fitness best[g-1] (and a median and worst below it)."""
    n = len(best)
    centre = np.full(n, np.nan)
    centre[9::10] = best[9::10] - 1.0
    return {"generation": np.arange(1, n + 1, dtype=float), "best": best, "median": best - 2.0,
            "worst": best - 5.0 - np.arange(n), "best_ever": np.fmax.accumulate(best), "center_fitness": centre}


class _Episodes:
    """A body's perturbed episodes: dx and fitness spread evenly around a median."""

    def __init__(self, dx: float, fitness: float, width: float, group: str = "train"):
        self.group = group
        self.terms = {"displacement_x": dx + np.linspace(-width, width, 16)[None],
                      "fitness": fitness + np.linspace(-width, width, 16)[None],
                      "displacement_xy": abs(dx) + np.zeros((1, 16))}

    def median(self, term):
        return np.median(self.terms[term], axis=1)

    def quantile(self, term, q):
        return np.quantile(self.terms[term], q, axis=1)


def _result(best: np.ndarray, *, controller="decloco", fitness=None, width=0.01, seed=0, planned=None,
            reading=150, training_fitness=1.0):
    fitness = fitness or dict.fromkeys(SIX, 1.0)
    run = SimpleNamespace(
        generations=_generations(best), controller_name=controller, name=f"{controller}-s{seed}",
        best=SimpleNamespace(metadata={"config": {"run": {"generations": planned or len(best), "read_best_at": reading}}}))
    report = SimpleNamespace(bodies={body: _Episodes(0.3, fitness[body], width) for body in SIX})
    return SimpleNamespace(run=run, report=report, seed=seed, training_fitness=training_fitness)


def _study(*groups: Group) -> Study:
    return Study("t", "m", groups[0].name, list(groups), list(SIX), repeats=16, perturb=1e-4,
                 paper_budget=tuple(group.name for group in groups))


def _verdicts(study: Study, group: Group) -> list[str]:
    return [claim.verdict for claim in budget_claims(study, group) if claim.figure != "Locomotion"]


def test_the_papers_budget_is_254_by_400_by_four_bodies_of_6000_steps():
    assert paper_steps(400) == 2_438_400_000 and paper_steps(150) == 914_400_000


def test_a_curve_that_settles_before_generation_100_converges_and_one_that_climbs_late_does_not():
    early = np.concatenate([np.linspace(-50.0, -1.0, 80), np.full(70, -1.0)])
    curve = kinetics(_result(early))
    assert (curve.at, curve.best, curve.gain) == (150, -1.0, 49.0)
    assert curve.late_share == 0.0 and curve.settled <= 80 and curve.complete
    late = np.linspace(-50.0, -1.0, 150)  # a third of the gain after generation 100
    curve = kinetics(_result(late))
    assert curve.late_share == pytest.approx(50 / 149, rel=1e-9) and curve.settled > PAPER_CONVERGED_BY
    assert curve.range == pytest.approx(-1.0 - (-1.0 - 5.0 - 149.0))  # best minus the worst seen
    # One seed: no verdict, its numbers beside it.
    for best, share in ((early, "0.0%"), (late, "33.6%")):
        group = Group("paper-150", "baseline", "", "", [_result(best)])
        claim = budget_claims(_study(group), group)[1]
        assert claim.figure == "Figure 6" and claim.verdict == "untested (one seed)"
        assert f"{share} of the gain after generation {PAPER_CONVERGED_BY}" in claim.evidence
    # Either side of the rule: 4 % and 6 % of the gain coming at generation 150; two seeds decide.
    for before, verdict in ((-2.0, "holds"), (-3.0, "does not hold")):
        edge = np.concatenate([np.linspace(-50.0, before, PAPER_CONVERGED_BY), np.full(49, before), [0.0]])
        group = Group("paper-150", "baseline", "", "", [_result(edge), _result(edge)])
        assert kinetics(group.runs[0]).late_share == pytest.approx(-before / 50.0)
        assert abs(-before / 50.0 - LATE_GAIN_SHARE) == pytest.approx(0.01)
        assert _verdicts(_study(group), group)[0] == verdict
        one = Group("paper-150", "baseline", "", "", [_result(edge)])
        assert _verdicts(_study(one), one)[0] == "untested (one seed)"

def test_the_pace_is_the_last_ten_generations_wall_time_and_the_steps_it_simulated():
    result = _result(np.zeros(30))
    result.run.generations["wall_seconds"] = np.concatenate([np.full(20, 500.0), np.full(10, 200.0)])
    result.run.best.simulation = SimpleNamespace(steps=6000)
    result.run.best.training_simulation = None
    result.compute = lambda: (254 * 30 * 4 * 1, 0)  # RunResult.compute: popsize × generations × bodies × repeats
    seconds, speed = pace(result)
    assert seconds == 200.0 and speed == pytest.approx(paper_steps(1) / 200.0)


def test_a_run_still_training_reads_as_far_as_it_went_and_waits_for_its_reading_generation():
    result = _result(np.linspace(-50.0, -10.0, 40), planned=150)
    curve = kinetics(result)
    assert (curve.done, curve.planned, curve.at, curve.complete) == (40, 150, 40, False)
    assert math.isnan(curve.late_share)
    group = Group("paper-150", "baseline", "", "", [result])
    verdicts = _verdicts(_study(group), group)
    assert verdicts[0] == "not reached yet (generation 40 of 150)"
    # What the best so far does is said, as provisional.
    assert verdicts[1:3] == ["not reached yet (generation 40 of 150); so far, untested (one seed)",
                             "not reached yet (generation 40 of 150); so far, untested (one seed)"]
    # A longer run is read at its reading generation, not its last.
    longer = kinetics(_result(np.linspace(-50.0, 0.0, 400)))
    assert longer.at == 150 and longer.best == pytest.approx(-50.0 + 50.0 * 149 / 399)
    rows = milestones(_result(np.linspace(-50.0, -10.0, 40)))
    assert [row["generation"] for row in rows] == [1, 25, 40]
    assert math.isnan(rows[1]["centre"]) and rows[2]["centre"] == pytest.approx(-10.0 - 1.0)


def test_the_test_bodies_beat_insect_and_spider_only_when_both_do_and_stability_reads_the_spread():
    fitness = {"babya": 5.0, "insect": 1.0, "spider": 2.0, "ant": 4.0, "babyb": 3.0, "gecko": 2.5}
    group = Group("paper-150", "baseline", "", "", [_result(np.zeros(150), fitness=fitness)])
    figure7a = [claim for claim in budget_claims(_study(group), group) if claim.figure == "Figure 7a"]
    assert [claim.verdict for claim in figure7a] == ["untested (one seed)"] * 2
    assert "gecko +2.500" in figure7a[0].evidence
    fitness["gecko"] = 1.5  # below spider
    wide = Group("paper-150", "baseline", "", "", [_result(np.zeros(150), fitness=fitness, width=0.2)])
    assert [c.verdict for c in budget_claims(_study(wide), wide) if c.figure == "Figure 7a"] == [
        "untested (one seed)"] * 2


def test_it_walks_when_every_body_moves_far_enough_either_way():
    group = Group("paper-150", "baseline", "", "", [_result(np.zeros(150))])  # every body: dx 0.3 m
    (walks,) = [claim for claim in budget_claims(_study(group), group) if claim.figure == "Locomotion"]
    assert walks.verdict == "untested (one seed)" and "gecko 0.30 m (one seed: no interval)" in walks.evidence
    group.runs[0].report.bodies["gecko"] = _Episodes(-0.1, 1.0, 0.01)
    (walks,) = [claim for claim in budget_claims(_study(group), group) if claim.figure == "Locomotion"]
    assert walks.verdict == "untested (one seed)"


def test_decloco_and_scn0_are_alike_only_when_both_reached_the_budget_and_their_fitness_agrees():
    curve = np.concatenate([np.linspace(-50.0, -1.0, 80), np.full(70, -1.0)])
    decloco = Group("decloco-150", "baseline", "", "", [_result(curve, training_fitness=10.0)])
    assert _verdicts(_study(decloco), decloco)[-1] == "untested: no SCN-0 run at this budget"
    for theirs, verdict in ((9.5, "untested (one seed)"), (5.0, "untested (one seed)")):
        scn0 = Group("scn0-150", "baseline", "", "", [_result(curve, controller="scn0", training_fitness=theirs)])
        claim = budget_claims(_study(decloco, scn0), decloco)[-1]
        assert claim.figure == "Figure 8" and claim.verdict == verdict
        assert f"against {theirs:+.3g} (apart by {10.0 - theirs:.3g}, {(10.0 - theirs) / 10.0:.0%} of" in claim.evidence
        # SCN-0's own section does not compare it with itself: the comparison is DecLoco's
        assert "Figure 8" not in [c.figure for c in budget_claims(_study(decloco, scn0), scn0)]
    unfinished = Group("scn0-150", "baseline", "", "", [_result(curve[:60], controller="scn0", planned=150)])
    assert _verdicts(_study(decloco, unfinished), decloco)[-1] == "not reached yet"
