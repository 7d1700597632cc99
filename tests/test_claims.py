"""The study's verdicts: bootstrap intervals over seeds and the rules that turn them into claims."""

from __future__ import annotations

import re
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from decloco.bodies import TEST_BODIES, TRAIN_BODIES
from decloco.reporting.claims import SIX, improvement_verdict, paper_claims, specialist_gaps
from decloco.reporting.statistics import (
    Interval, bootstrap_difference, bootstrap_mean, bootstrap_ratio, decide, interquartile_mean, performance_profile,
    probability_of_improvement,
)
from decloco.reporting.results import Group, Study


def test_a_bootstrap_interval_of_a_mean_brackets_it_inside_the_data_and_repeats_exactly():
    interval = bootstrap_mean([0.1, 0.4, 0.7])
    assert interval.value == pytest.approx(0.4)
    assert 0.1 <= interval.low < 0.4 < interval.high <= 0.7
    assert bootstrap_mean([0.1, 0.4, 0.7]) == interval  # a fixed generator: the report regenerates exactly


def test_a_bootstrap_interval_is_what_a_hand_computation_gives_on_small_examples():
    """Percentile bootstrap of a mean: with seeds (a, b) the resampled means are a, (a+b)/2 and b
    with chances 1/4, 1/2, 1/4, so the 2.5 % and 97.5 % quantiles are a and b; with (0, 0, 1)
    the means 0, 1/3, 2/3, 1 have chances 8/27, 12/27, 6/27, 1/27 (3.7 % > 2.5 %): [0, 1]."""
    assert bootstrap_mean([0.2, 0.6]) == Interval(pytest.approx(0.4), 0.2, 0.6)
    interval = bootstrap_mean([0.0, 0.0, 1.0])
    assert (interval.low, interval.high) == (0.0, 1.0)
    # a difference of two separate pairs: every resampled difference lies between the extremes
    difference = bootstrap_difference([1.0, 2.0], [0.0, 0.5])
    assert (difference.low, difference.high) == (0.5, 2.0) and difference.value == pytest.approx(1.25)


def test_a_bootstrap_difference_excludes_zero_only_for_separated_groups():
    apart = bootstrap_difference([1.0, 1.1, 0.9], [0.1, 0.2, 0.0])
    assert apart.value == pytest.approx(0.9) and apart.low > 0
    overlapping = bootstrap_difference([0.2, 0.6, 0.4], [0.3, 0.5, 0.1])
    assert overlapping.low < 0 < overlapping.high


def test_a_bootstrap_ratio_resamples_paired_seeds():
    ratio = bootstrap_ratio([0.4, 0.5, 0.6], [0.5, 0.5, 0.5])
    assert ratio.value == pytest.approx(1.0) and ratio.low < 1.0 < ratio.high
    assert np.isnan(bootstrap_ratio([0.1, 0.2], [-0.1, 0.1]).low)  # a resample's denominator ≤ 0


def test_one_seed_has_no_interval_and_no_verdict():
    single = bootstrap_mean([0.3])
    assert not single.defined and single.value == 0.3
    assert decide([single], 0.25) == "untested (one seed)"
    assert decide([single], 0.35) == "untested (one seed)"
    assert "one seed" in single.text()


def test_the_interquartile_mean_is_the_mean_of_the_middle_half_of_every_seed_and_body():
    """rliable's IQM over a (seeds, bodies) matrix: 8 scores, the 2 lowest and 2 highest cut (one
    cut each side would give 16/6, none 21/8)."""
    scores = [[0.0, 10.0, 2.0, 3.0], [-5.0, 4.0, 6.0, 1.0]]
    assert interquartile_mean(scores).value == pytest.approx((1.0 + 2.0 + 3.0 + 4.0) / 4)
    assert interquartile_mean([[1.0, 2.0]]).defined and not interquartile_mean([[1.0], [2.0]]).defined  # one body


def test_the_performance_profile_counts_seed_body_pairs_at_or_above_each_threshold():
    scores = np.array([[0.1, 0.3, -0.2], [0.2, 0.3, 0.0]])
    profile = performance_profile(scores, [-1.0, 0.0, 0.2, 0.3, 0.5])
    assert profile.share.tolist() == pytest.approx([1.0, 5 / 6, 3 / 6, 2 / 6, 0.0])
    assert np.all(profile.low <= profile.share) and np.all(profile.share <= profile.high)
    # every resample of bodies reaches -1 and none 0.5; at 0.3 only body 1 counts (both seeds), and
    # resamples with no copy of it (chance 8/27) or three (1/27, above 2.5 %) give the band [0, 1]
    assert (profile.low[0], profile.high[0], profile.low[-1], profile.high[-1]) == (1.0, 1.0, 0.0, 0.0)
    assert (profile.low[3], profile.high[3]) == (0.0, 1.0)


def test_the_profiles_search_in_sorted_scores_gives_the_bits_of_comparing_every_score():
    """The profile counts by a search in each resample's sorted scores; it must give the same
    numbers, bands included, as the definition: the mean of (score >= threshold), with scores
    equal to a threshold, a NaN (reaches none), -inf and unsorted thresholds."""
    from decloco.reporting.statistics import _over_bodies

    rng = np.random.default_rng(3)
    taus = np.array([0.3, -0.5, 0.0, 0.15, 1.2, 0.25])
    scores = np.round(rng.normal(0.1, 0.4, (3, 9)), 2)
    scores[0, :3] = (0.15, 0.0, -np.inf)
    scores[2, 4] = np.nan

    def definition(matrix):
        return np.moveaxis((matrix[..., None] >= taus).mean(axis=(0, -2)), -1, 0)

    profile = performance_profile(scores, taus)
    low, high = _over_bodies(scores, definition)
    np.testing.assert_array_equal(profile.share, definition(scores))
    np.testing.assert_array_equal(profile.low, low)
    np.testing.assert_array_equal(profile.high, high)
    assert profile.share[3] == np.mean(scores >= 0.15)  # the body at exactly 0.15 counts


def test_the_probability_of_improvement_is_a_per_body_mann_whitney_share_averaged_over_bodies():
    """Per body, pairs of seeds (2 x 1): body 0: both beat 0.1 -> 1; body 1: a tie and a loss ->
    1/4; body 2: one win, one loss -> 1/2. Mean 7/12. The interval resamples the three bodies:
    their per-body values 1, 1/4, 1/2 give resampled means from 1/4 (3 x body 1, chance 1/27 >
    2.5 %) to 1 (3 x body 0, also 1/27): [1/4, 1]."""
    x = [[0.5, 0.2, 0.4], [0.3, 0.1, 0.0]]
    y = [[0.1, 0.2, 0.2]]
    improvement = probability_of_improvement(x, y)
    assert improvement.value == pytest.approx(7 / 12)
    assert (improvement.low, improvement.high) == (pytest.approx(0.25), pytest.approx(1.0))
    assert probability_of_improvement(y, y).value == 0.5
    assert probability_of_improvement(x, y).value + probability_of_improvement(y, x).value == pytest.approx(1.0)
    with pytest.raises(ValueError, match="same bodies"):
        probability_of_improvement(x, [[0.0, 0.0]])


@pytest.mark.parametrize("low, high, verdict", [(0.3, 0.5, "holds"), (0.1, 0.2, "does not hold"),
                                                (0.2, 0.4, "undecided")])
def test_decide_is_three_way(low, high, verdict):
    assert decide([Interval(0.3, low, high)], 0.25) == verdict
    # Several statistics: one wholly below decides against, one straddling leaves it undecided.
    assert decide([Interval(0.4, 0.3, 0.5), Interval(0.3, low, high)], 0.25) == verdict


def _group(name: str, controller: str, per_seed: list[dict[str, float]], role: str = "shipped",
           training=TRAIN_BODIES) -> Group:
    """A group whose seeds moved the given dx per body (stand-ins for re-run reports)."""
    runs = [SimpleNamespace(displacement=dx.__getitem__, fitness=dx.__getitem__, training=tuple(training),
                            training_fitness=float(np.mean(list(dx.values()))),
                            run=SimpleNamespace(controller_name=controller, pool=tuple(training)))
            for dx in per_seed]
    return Group(name, role, name, "", runs)


def _seeds(train: list[float], test: list[float]) -> list[dict[str, float]]:
    """One seed per value: every training body moves train[i], every test body test[i]."""
    return [{**dict.fromkeys(TRAIN_BODIES, a), **dict.fromkeys(TEST_BODIES, b)} for a, b in zip(train, test)]


def _study(decloco, scn0, mlp4, specialist=None) -> Study:
    groups = [_group("decloco", "decloco", decloco), _group("scn0", "scn0", scn0), _group("mlp4", "mlp4", mlp4)]
    if specialist is not None:
        groups.append(_group("specialist-gecko", "decloco", specialist, role="specialist", training=("gecko",)))
    return Study("t", "m", "decloco", groups, list(SIX))


def _verdicts(study: Study) -> dict[str, str]:
    return {claim.statement: claim.verdict for claim in paper_claims(study)}


def test_claims_hold_when_every_seed_clears_its_threshold():
    study = _study(_seeds([0.50, 0.55, 0.60], [0.45, 0.50, 0.55]), _seeds([0.50, 0.52, 0.58], [0.46, 0.50, 0.56]),
                   _seeds([0.05, 0.08, 0.10], [0.05, 0.06, 0.07]))
    verdicts = _verdicts(study)
    assert verdicts == {
        "One shared per-joint controller walks on every training body": "holds",
        "It transfers zero-shot to unseen bodies": "holds",
        "Neighbour inputs barely matter": "holds",
        "The SCN beats the MLP": "holds",
    }


def test_claims_fail_or_stay_undecided_by_their_intervals():
    study = _study(_seeds([0.50, 0.55, 0.60], [0.02, 0.05, 0.08]),  # walks, does not transfer
                   _seeds([0.05, 0.10, 0.15], [0.05, 0.10, 0.15]),  # clearly behind: neighbours matter
                   _seeds([0.00, 0.20, 0.60], [0.00, 0.20, 0.60]))  # the MLP's seeds straddle DecLoco's
    verdicts = _verdicts(study)
    assert verdicts["It transfers zero-shot to unseen bodies"] == "does not hold"
    assert verdicts["Neighbour inputs barely matter"] == "does not hold"
    assert verdicts["The SCN beats the MLP"] == "undecided"
    straddling = _study(_seeds([0.10, 0.30, 0.50], [0.3, 0.3, 0.3]), _seeds([0.3] * 3, [0.3] * 3), _seeds([0] * 3, [0] * 3))
    assert _verdicts(straddling)["One shared per-joint controller walks on every training body"] == "undecided"


def test_a_specialist_gap_is_a_difference_of_seed_means_with_its_interval():
    specialist = [{"gecko": value} for value in (1.2, 1.3, 1.4)]
    study = _study(_seeds([0.5] * 3, [0.1, 0.2, 0.3]), _seeds([0.5] * 3, [0.5] * 3), _seeds([0.1] * 3, [0.1] * 3),
                   specialist=specialist)
    (gap,) = specialist_gaps(study)
    assert gap.body == "gecko" and gap.specialist == "specialist-gecko" and gap.generalist == "decloco"
    assert gap.gap.value == pytest.approx(1.1) and 0.9 <= gap.gap.low < 1.1 < gap.gap.high <= 1.3


@pytest.mark.parametrize("low, high, verdict", [(0.55, 0.8, "better"), (0.2, 0.45, "worse"), (0.4, 0.6, "undecided"),
                                                (0.5, 0.7, "undecided"), (float("nan"), float("nan"), "undecided")])
def test_a_group_beats_the_reference_when_the_interval_of_its_probability_of_improvement_clears_one_half(
        low, high, verdict):
    assert improvement_verdict(Interval(0.6, low, high)) == verdict


def _transfer_group(name: str, per_seed: list[list[float]]) -> Group:
    """A group whose seeds moved each held-out body the given median dx."""
    def body(dx):
        return SimpleNamespace(median=lambda term: np.array([dx]))
    runs = [SimpleNamespace(transfer=SimpleNamespace(group=lambda which, row=row: [body(dx) for dx in row]))
            for row in per_seed]
    return Group(name, "generalist", name, "", runs)


def test_a_one_seed_group_gets_an_interval_over_bodies_but_no_verdict_against_the_reference():
    """Issue 39: a comparison resting on one seed reads "untested (one seed)" with its numbers."""
    from decloco.reporting.claims import transfer_aggregates
    from decloco.reporting.statistics import ONE_SEED

    low, high = [[0.0, 0.1, 0.0, 0.1, 0.0, 0.1]] * 2, [[0.5, 0.6, 0.5, 0.6, 0.5, 0.6]]
    groups = [_transfer_group("decloco", low), _transfer_group("two", high * 2), _transfer_group("one", high)]
    study = Study("t", "m", "decloco", groups, list(SIX))
    reference, rows = transfer_aggregates(study)
    verdicts = {row.group: (row.verdict, row.improvement) for row in rows}
    assert reference == "decloco" and verdicts["decloco"] == ("", None)
    assert verdicts["two"][0] == "better" and verdicts["two"][1].value == 1.0
    assert verdicts["one"][0] == ONE_SEED and verdicts["one"][1].value == 1.0 and verdicts["one"][1].defined


# --- the committed study's verdicts, before and after the library's bootstrap -------------------------

ROOT = Path(__file__).resolve().parent.parent
# Verdicts an interval decided before that the regenerated page decides otherwise: label -> why.
CHANGED: dict[str, str] = {
    "The SCN beats the MLP": "holds -> undecided: the same difference, +0.044 m over 3 and 3 seeds; the hand-written "
                             "resampling's interval [+0.004, +0.086] cleared 0 by 4 mm, scipy.stats.bootstrap's draws "
                             "give [-0.002, +0.091]: with 3 seeds a side the interval's end moves with the draws, so "
                             "the claim sat on its threshold",
}


def verdict_lines(text: str) -> dict[str, str]:
    """label -> verdict word of every bullet of a report page that gives an interval and a bold
    verdict: "- A − B: +0.041 m [+0.006, +0.083]: **carries better**." is labelled "A − B", and a
    claim "- *It transfers ...* (rule: ...): **does not hold**; ..." by its italic statement."""
    found = {}
    for line in text.splitlines():
        verdict = re.search(r"\*\*([^*]+)\*\*", line)
        if not line.startswith("- ") or "[" not in line or verdict is None:
            continue
        claim = re.match(r"- \*([^*]+)\*", line)
        label = claim.group(1) if claim else re.split(r"\s[+−-]?\d", line[2:], maxsplit=1)[0].rstrip(": ")
        found[label] = verdict.group(1)
    return found


def test_verdict_lines_are_read_by_their_labels():
    page = ("- wave-four − decloco: +0.041 m [+0.006, +0.083]: **carries better**.\n"
            "- decloco: decloco-generated − decloco +0.055 m [+0.028, +0.073]: **transfers better**.\n"
            "- *The SCN beats the MLP* (rule: above 0): **holds**; difference +0.044 m [+0.004, +0.086].\n"
            "- steer-four − decloco: +0.034 m (one seed: no interval): **untested (one seed)**.\n"
            "| not a bullet [1] | **x** |\n")
    assert verdict_lines(page) == {"wave-four − decloco": "carries better",
                                   "decloco: decloco-generated − decloco": "transfers better",
                                   "The SCN beats the MLP": "holds"}


def test_the_committed_studys_verdicts_are_unchanged_where_an_interval_decided_them():
    """Every verdict an interval decided on the page the hand-written bootstrap wrote
    (tests/data/verdicts-hand-bootstrap.md) is the regenerated docs/results.md's too, by
    scipy.stats.bootstrap on the re-simulated episodes, unless CHANGED names it with why; an
    "undecided" one (its interval crossed the threshold) may go either way."""
    before = verdict_lines((ROOT / "tests" / "data" / "verdicts-hand-bootstrap.md").read_text())
    after = verdict_lines((ROOT / "docs" / "results.md").read_text())
    decided = {label: verdict for label, verdict in before.items() if verdict != "undecided"}
    assert len(decided) == 9  # the fixture's: 4 pools, 2 inputs, 3 of the paper's claims
    for label, verdict in decided.items():
        if label in CHANGED:
            assert after.get(label) != verdict, f"{label}: named as changed, but unchanged"
            continue
        assert after.get(label) == verdict, (label, verdict, after.get(label))
