"""Random parameter vectors: what ``evaluate --random`` and the benchmark workload run."""

from __future__ import annotations

import numpy as np

from decloco.controllers.networks import Controller
from decloco.errors import UserError


def random_params(controller: Controller, count: int, seed: int) -> np.ndarray:
    """(count x num_params) uniform in (−1, 1), row by row from default_rng(seed): the first k
    rows are those of ``random_params(controller, k, seed)``."""
    if count < 1:
        raise UserError(f"at least 1 random solution is needed, got {count}")
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-1.0, 1.0, controller.num_params) for _ in range(count)])
