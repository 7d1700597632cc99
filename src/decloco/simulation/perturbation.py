"""Micro-perturbed episodes: why one episode is not a measurement, and the draws that fix it.

The robots' dynamics are chaotic: adding N(0, 1e-6 rad) to every joint target moves a 6-s
displacement by up to a metre. So a controller's result on a body is a distribution, and
decloco measures it over micro-perturbed episodes: every joint target of every control step
gets N(0, σ) added before clipping, σ far below what a servo resolves (default 1e-4 rad; the
medians do not depend on σ between 1e-6 and 1e-3, benchmarks/RESULTS.md), and nothing else
changes (no yaw, the rest start).

Draws are common random numbers: repeat r of body B under key K gets
``default_rng([*K, r, crc32(B), PERTURBATION_STREAM])``, whatever the solution, batch, thread
count, actor or resume, so every solution meets the same draws and a comparison between
solutions is fair. Evaluation uses the key (seed,); training (seed, generation), fresh draws
each generation.
"""

from __future__ import annotations

import zlib
from collections.abc import Sequence

import numpy as np

DEFAULT_SIGMA = 1e-4  # rad
PERTURBATION_STREAM = 0x70657274  # "pert": a stream of its own, apart from evaluate --noise's draws


def target_perturbations(body_name: str, hinges: int, num_controls: int, sigma: float, key: Sequence[int],
                         repeats: int) -> np.ndarray:
    """(repeats x num_controls x hinges) N(0, sigma) target offsets, one row per repeat."""
    body = zlib.crc32(body_name.encode())
    out = np.empty((repeats, num_controls, hinges))
    for repeat in range(repeats):
        rng = np.random.default_rng([*key, repeat, body, PERTURBATION_STREAM])
        out[repeat] = rng.normal(0.0, sigma, (num_controls, hinges))
    return out


def episode_perturbations(body_name: str, hinges: int, num_controls: int, sigma: float, key: Sequence[int],
                          repeats: int, solutions: int) -> np.ndarray:
    """The draws for ``solutions`` solutions × ``repeats`` episodes, row s * repeats + r: every
    solution meets the same ``repeats`` draws."""
    draws = target_perturbations(body_name, hinges, num_controls, sigma, key, repeats)
    return np.tile(draws, (solutions, 1, 1))
