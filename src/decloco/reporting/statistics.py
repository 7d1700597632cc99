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


def generalisation_ratio(train_displacement, test_displacement) -> float:
    """Mean forward displacement on the test bodies over that on the training bodies (NaN if 0)."""
    a = np.asarray(train_displacement, dtype=np.float64).ravel()
    b = np.asarray(test_displacement, dtype=np.float64).ravel()
    if a.size == 0 or b.size == 0 or a.mean() == 0.0:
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
