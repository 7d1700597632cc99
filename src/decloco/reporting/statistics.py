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
    from scipy.stats import bootstrap

    result = bootstrap(samples, statistic, n_resamples=BOOTSTRAP_RESAMPLES, confidence_level=BOOTSTRAP_LEVEL,
                       method="percentile", paired=paired, vectorized=True, axis=-1,
                       random_state=np.random.default_rng(BOOTSTRAP_SEED))
    if not np.all(np.isfinite(result.bootstrap_distribution)):
        return float("nan"), float("nan")
    return float(result.confidence_interval.low), float(result.confidence_interval.high)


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


def decide(intervals, threshold: float) -> str:
    """One verdict for "every statistic is at least ``threshold``": 'holds' when every interval
    lies at or above it, 'does not hold' when one lies wholly below, else 'undecided'. With one
    seed (no interval) the point values decide, and the verdict says it was not tested."""
    intervals = list(intervals)
    if not all(interval.defined for interval in intervals):
        point = all(interval.value >= threshold for interval in intervals)
        return ("holds" if point else "does not hold") + " (one seed: untested)"
    if all(interval.low >= threshold for interval in intervals):
        return "holds"
    return "does not hold" if any(interval.high < threshold for interval in intervals) else "undecided"
