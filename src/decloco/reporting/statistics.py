"""Effect sizes between the training and the test bodies (the paper's §3.4 generalisation test).

The paper reads generalisation as "a short effect size of fitness between" training and test
bodies. Both measures here are signed test minus training: positive means the unseen bodies do
better. An undefined value (too few samples, no spread) is NaN, never a guess.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def cohens_d(train, test) -> float:
    """(mean(test) − mean(train)) / pooled standard deviation (ddof 1 in each group).

    NaN when there are fewer than 3 samples in all (no pooled variance) or when both groups
    have no spread but different means; 0 when they have no spread and equal means.
    """
    a, b = np.asarray(train, dtype=np.float64).ravel(), np.asarray(test, dtype=np.float64).ravel()
    n1, n2 = a.size, b.size
    if n1 == 0 or n2 == 0 or n1 + n2 < 3:
        return float("nan")
    variance_a = a.var(ddof=1) if n1 > 1 else 0.0
    variance_b = b.var(ddof=1) if n2 > 1 else 0.0
    pooled = np.sqrt(((n1 - 1) * variance_a + (n2 - 1) * variance_b) / (n1 + n2 - 2))
    difference = b.mean() - a.mean()
    if pooled == 0.0:
        return 0.0 if difference == 0.0 else float("nan")
    return float(difference / pooled)


def cliffs_delta(train, test) -> float:
    """P(test > train) − P(test < train) over all (train, test) pairs; NaN if a group is empty."""
    a, b = np.asarray(train, dtype=np.float64).ravel(), np.asarray(test, dtype=np.float64).ravel()
    if a.size == 0 or b.size == 0:
        return float("nan")
    signs = np.sign(b[:, None] - a[None, :])
    return float(signs.sum() / signs.size)


RATIO_MIN_TRAINING_M = 0.05  # m: below this training mean, a test/train ratio says nothing (shown as n/a)


def generalisation_ratio(train_displacement, test_displacement) -> float:
    """Mean forward displacement on the test bodies over that on the training bodies; NaN (shown
    "n/a") when the training mean is below RATIO_MIN_TRAINING_M: a ratio over a run that barely
    moves on its own bodies is noise blown up (-25299 %), or its sign flipped, not a transfer."""
    a = np.asarray(train_displacement, dtype=np.float64).ravel()
    b = np.asarray(test_displacement, dtype=np.float64).ravel()
    if a.size == 0 or b.size == 0 or a.mean() < RATIO_MIN_TRAINING_M:
        return float("nan")
    return float(b.mean() / a.mean())


@dataclass(frozen=True)
class GroupComparison:
    """Training vs test samples of one quantity: sizes and both effect sizes."""

    n_train: int
    n_test: int
    cohens_d: float
    cliffs_delta: float

    def as_dict(self) -> dict:
        return {"n_train": self.n_train, "n_test": self.n_test, "cohens_d": self.cohens_d,
                "cliffs_delta": self.cliffs_delta}


def compare_groups(train, test) -> GroupComparison:
    """Effect sizes of ``test`` against ``train`` (any shapes; flattened)."""
    a, b = np.ravel(train), np.ravel(test)
    return GroupComparison(int(a.size), int(b.size), cohens_d(a, b), cliffs_delta(a, b))


BOOTSTRAP_LEVEL = 0.95
BOOTSTRAP_RESAMPLES = 10_000
BOOTSTRAP_SEED = 0  # fixed: the same seeds always give the same interval, so a report regenerates exactly


@dataclass(frozen=True)
class Interval:
    """A statistic over seeds and its percentile bootstrap interval (NaN ends: fewer than 2 seeds)."""

    value: float
    low: float
    high: float

    @property
    def defined(self) -> bool:
        return np.isfinite(self.low) and np.isfinite(self.high)

    def text(self, form: str = "+.2f", unit: str = "") -> str:
        """'+0.40 m [+0.31, +0.52]': the value, its unit and its interval."""
        if not self.defined:
            return f"{self.value:{form}}{unit} (one seed: no interval)"
        return f"{self.value:{form}}{unit} [{self.low:{form}}, {self.high:{form}}]"


def percentile_interval(samples: tuple, statistic, *, paired: bool = False) -> tuple[float, float]:
    """The 95 % percentile bootstrap interval of ``statistic(*samples)``: ``scipy.stats.bootstrap``
    (percentile method, ``BOOTSTRAP_RESAMPLES`` resamples, a generator seeded with
    ``BOOTSTRAP_SEED`` so the same data always give the same interval and a report regenerates
    exactly); each sample resampled on its own, or the samples' elements together as pairs
    (``paired``). A statistic that is NaN on some resample gives NaN ends (no interval)."""
    low, high = percentile_bands(samples, statistic, paired=paired)
    return float(low), float(high)


def percentile_bands(samples, statistic, *, paired: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """``percentile_interval`` of a statistic with one or more outputs: (low, high) arrays, NaN
    where some resample's output is NaN. ``samples`` a tuple of arrays, or one array whose last
    axis is resampled (its leading axes are outputs, resampled with the same indices)."""
    from scipy.stats import bootstrap

    samples = (samples,) if isinstance(samples, np.ndarray) else tuple(samples)
    result = bootstrap(samples, statistic, n_resamples=BOOTSTRAP_RESAMPLES, confidence_level=BOOTSTRAP_LEVEL,
                       method="percentile", paired=paired, vectorized=True, axis=-1,
                       random_state=np.random.default_rng(BOOTSTRAP_SEED))
    broken = ~np.all(np.isfinite(result.bootstrap_distribution), axis=-1)
    low, high = (np.where(broken, np.nan, bound) for bound in result.confidence_interval)
    return low, high


# Aggregates over (seeds, bodies) score matrices, as rliable defines them (Agarwal et al., NeurIPS
# 2021): the interquartile mean, the performance profile and the probability of improvement. The
# intervals resample the bodies, each body's seeds together (a percentile bootstrap over bodies by
# scipy.stats.bootstrap; docs/study.md), because the bodies, not the one to three
# seeds, are where most of the spread is. rliable itself is not a dependency: its pin of arch < 8
# cannot import beside pandas 3, which the rest of the stack brings.


def _scores(scores) -> np.ndarray:
    """A (seeds, bodies) float array: one seed's bodies may come as a 1-D array."""
    a = np.asarray(scores, dtype=np.float64)
    a = a[None, :] if a.ndim == 1 else a
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"scores must be a non-empty (seeds, bodies) array, got shape {np.shape(scores)}")
    return a


def _over_bodies(scores: np.ndarray, per_body_statistic) -> tuple[np.ndarray, np.ndarray]:
    """Bootstrap bands of ``per_body_statistic(matrix)`` where the bodies are resampled with each
    body's column (its seeds) kept together: the seeds' rows go in as paired samples."""
    if scores.shape[1] < 2:
        nan = np.full(np.shape(per_body_statistic(scores)), np.nan)
        return nan, nan

    def statistic(*rows, axis=-1):
        stacked = np.moveaxis(np.stack(rows), axis if axis < 0 else axis + 1, -1)  # (seeds, ..., bodies)
        return per_body_statistic(stacked)

    return percentile_bands(tuple(scores), statistic, paired=True)


def trim_mean(values, proportion: float, axis=0):
    """scipy.stats.trim_mean, imported when first used (scipy is slow to import)."""
    from scipy.stats import trim_mean as scipy_trim_mean

    return scipy_trim_mean(values, proportion, axis=axis)


def _interquartile_mean(matrix: np.ndarray) -> np.ndarray:
    """The mean of the middle 50 % of every (seed, body) score (rliable's IQM), over the leading
    seed axis and the trailing body axis; any middle axes are resamples."""
    flat = np.moveaxis(matrix, 0, -2).reshape(*matrix.shape[1:-1], -1)
    return trim_mean(flat, 0.25, axis=-1)


def interquartile_mean(scores) -> Interval:
    """rliable's IQM of a (seeds, bodies) score matrix: the mean of the middle 50 % of its
    scores (scipy.stats.trim_mean, 25 % cut from each end), with its 95 % bootstrap interval over
    bodies (no interval with one body)."""
    a = _scores(scores)
    low, high = _over_bodies(a, _interquartile_mean)
    return Interval(float(_interquartile_mean(a)), float(low), float(high))


@dataclass(frozen=True)
class Profile:
    """A performance profile: at each threshold, the share of (seed, body) scores at or above
    it, with its 95 % bootstrap band over bodies (NaN with one body)."""

    thresholds: np.ndarray
    share: np.ndarray
    low: np.ndarray
    high: np.ndarray


def performance_profile(scores, thresholds) -> Profile:
    """rliable's performance profile of a (seeds, bodies) score matrix at ``thresholds`` ("the
    share of bodies that walk at least this far", over every seed), with bootstrap bands."""
    a, taus = _scores(scores), np.asarray(thresholds, dtype=np.float64).ravel()

    def share(matrix):  # (seeds, ..., bodies) -> (thresholds, ...)
        # the count of scores >= each threshold, by a search in each resample's sorted scores:
        # the same numbers as the mean of (matrix >= threshold) without its resamples x scores x
        # thresholds comparisons; a NaN sorts last and reaches no threshold
        flat = np.moveaxis(matrix, 0, -2).reshape(*matrix.shape[1:-1], -1)  # (..., seeds x bodies)
        ordered = np.sort(flat, axis=-1)
        valid = flat.shape[-1] - np.isnan(ordered).sum(axis=-1)
        below = np.stack([np.searchsorted(row, taus, side="left") for row in ordered.reshape(-1, flat.shape[-1])])
        reached = (valid[..., None] - below.reshape(*flat.shape[:-1], len(taus))) / flat.shape[-1]
        return np.moveaxis(reached, -1, 0)

    low, high = _over_bodies(a, share)
    return Profile(taus, share(a), low, high)


def probability_of_improvement(scores, other) -> Interval:
    """rliable's probability of improvement P(X > Y) of a method X over Y on the same bodies:
    per body, the share of (seed of X, seed of Y) pairs where X scores higher, a tie counting one
    half (the Mann-Whitney U over the pairs, scaled to [0, 1]), averaged over the bodies; its 95 %
    interval resamples the bodies. ``scores`` and ``other`` are (seeds, bodies) matrices with the
    same bodies in the same order; the seed counts may differ."""
    x, y = _scores(scores), _scores(other)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"the two methods must score the same bodies: {x.shape[1]} against {y.shape[1]}")
    pairs = x[:, None, :] - y[None, :, :]
    per_body = ((pairs > 0).mean(axis=(0, 1)) + 0.5 * (pairs == 0).mean(axis=(0, 1)))
    low, high = _over_bodies(per_body[None, :], lambda matrix: matrix.mean(axis=(0, -1)))
    return Interval(float(per_body.mean()), float(low), float(high))


def bootstrap_mean(values) -> Interval:
    """The mean over seeds and its 95 % percentile bootstrap interval (resampling the seeds)."""
    a = np.asarray(values, dtype=np.float64).ravel()
    if a.size < 2:
        return Interval(float(a.mean()) if a.size else float("nan"), float("nan"), float("nan"))
    if np.all(a == a[0]):
        return Interval(float(a[0]), float(a[0]), float(a[0]))  # every resample is the same
    return Interval(float(a.mean()), *percentile_interval((a,), _mean))


def _mean(a, axis=-1):
    return np.mean(a, axis=axis)


def _difference(a, b, axis=-1):
    return np.mean(a, axis=axis) - np.mean(b, axis=axis)


def bootstrap_difference(a, b) -> Interval:
    """mean(a) − mean(b) over seeds and its 95 % bootstrap interval (each group's seeds resampled
    on their own); undefined ends when either group has fewer than 2 seeds."""
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    value = float(a.mean() - b.mean()) if a.size and b.size else float("nan")
    if a.size < 2 or b.size < 2:
        return Interval(value, float("nan"), float("nan"))
    return Interval(value, *percentile_interval((a, b), _difference))


def _ratio_of_means(top, bottom, axis=-1):
    below = np.mean(bottom, axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(below > 0, np.mean(top, axis=axis) / np.where(below > 0, below, 1.0), np.nan)


def bootstrap_ratio(numerator, denominator) -> Interval:
    """mean(numerator) / mean(denominator) over paired seeds (one pair per seed) and its 95 %
    bootstrap interval, resampling the pairs; NaN where the denominator's mean is below
    RATIO_MIN_TRAINING_M, no interval where a resample's is ≤ 0."""
    top = np.asarray(numerator, dtype=np.float64).ravel()
    bottom = np.asarray(denominator, dtype=np.float64).ravel()
    value = float(top.mean() / bottom.mean()) if bottom.size and bottom.mean() >= RATIO_MIN_TRAINING_M else float("nan")
    if top.size < 2 or not np.isfinite(value):
        return Interval(value, float("nan"), float("nan"))
    return Interval(value, *percentile_interval((top, bottom), _ratio_of_means, paired=True))


ONE_SEED = "untested (one seed)"  # what a rule that needs an interval says of one seed: no verdict word


def decide(intervals, threshold: float) -> str:
    """One verdict for "every statistic is at least ``threshold``": 'holds' when every interval
    lies at or above it, 'does not hold' when one lies wholly below, else 'undecided'. With one
    seed (no interval) there is no verdict: 'untested (one seed)'."""
    intervals = list(intervals)
    if not all(interval.defined for interval in intervals):
        return ONE_SEED
    if all(interval.low >= threshold for interval in intervals):
        return "holds"
    return "does not hold" if any(interval.high < threshold for interval in intervals) else "undecided"
