"""Which bodies a run's generations and measures run on: light (numpy only), so that reading a run
(``decloco report``) does not load torch and EvoTorch to know a run's measured bodies."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

BODY_DRAW_STREAM = 0x626F6479  # the body schedule's own stream of the run's seed ("body")
SELECTION_STREAM = 0x73656C65  # the draws of centre checks and of the final selection ("sele")
MEASURED_BODIES = 16  # at most this many of a pool's bodies in the centre checks and the selection


class BodySchedule:
    """Which of the pool's bodies each generation runs on: all of them, or ``per_generation`` drawn
    without replacement, fresh each generation, from the run's seed (its own stream, so the
    search's random numbers do not depend on it)."""

    def __init__(self, pool: list[str], per_generation: int | None, seed: int):
        if per_generation is not None and not 1 <= per_generation <= len(pool):
            raise ValueError(f"bodies per generation must be in 1..{len(pool)}, got {per_generation}")
        self.pool = list(pool)
        self.per_generation = per_generation
        self._rng = np.random.default_rng([seed, BODY_DRAW_STREAM])

    @property
    def slots(self) -> int:
        return len(self.pool) if self.per_generation is None else self.per_generation

    def next_bodies(self) -> tuple[str, ...]:
        if self.per_generation is None:
            return tuple(self.pool)
        drawn = self._rng.choice(len(self.pool), size=self.per_generation, replace=False)
        return tuple(self.pool[index] for index in drawn)

    def state(self) -> dict:
        return self._rng.bit_generator.state

    def restore(self, state: dict) -> None:
        self._rng.bit_generator.state = state


def measured_bodies(pool: Sequence[str], seed: int) -> list[str]:
    """A run's measured bodies: the whole pool, or for a pool of more than MEASURED_BODIES a
    fixed draw of that many from the run's seed (its own stream), in pool order."""
    if len(pool) <= MEASURED_BODIES:
        return list(pool)
    drawn = np.random.default_rng([seed, SELECTION_STREAM]).choice(len(pool), size=MEASURED_BODIES, replace=False)
    return [pool[index] for index in sorted(drawn)]
