"""The search algorithms a run may use, all EvoTorch's own: PGPE + ClipUp (the paper's), SNES
and CMA-ES (``[optimizer] algorithm``), with what a checkpoint needs to continue each exactly.

Every algorithm starts from a centre drawn uniformly in (init_low, init_high) by the problem's
generator (an adaptation, whose solutions are offsets around a trained controller, from 0),
and from a spread of ``radius_init`` (the norm of the standard-deviation vector, as
PGPE's radius): SNES takes it as its radius, CMA-ES as σ0 = radius_init / √d. The PGPE
settings (ClipUp's max_speed and momentum, center_learning_rate, stdev_learning_rate, ranking,
symmetric) are PGPE's only; SNES and CMA-ES use EvoTorch's defaults for their learning rates
and weights (SNES: natural-gradient rates and NES ranking; CMA-ES: Hansen's).
"""

from __future__ import annotations

import math

import numpy as np
import torch
import decloco.evolution.evotorch_import  # noqa: F401  (EvoTorch without its loggers' imports: before it)
from evotorch import Problem, SolutionBatch
from evotorch.algorithms import CMAES, PGPE, SNES
from evotorch.algorithms.searchalgorithm import SearchAlgorithm

from decloco.evolution.config import Config

# The attributes of each algorithm that change as it steps (beside the last population), by
# the key a checkpoint stores them under (PGPE's keys are those of earlier checkpoints).
_GAUSSIAN_STATE = {"distribution": "_distribution", "optimizer": "_optimizer", "first_iter": "_first_iter",
                   "steps_count": "_steps_count"}
_CMAES_STATE = {"cmaes_m": "m", "cmaes_sigma": "sigma", "cmaes_C": "C", "cmaes_A": "A", "cmaes_p_sigma": "p_sigma",
                "cmaes_p_c": "p_c", "steps_count": "_steps_count"}


def make_searcher(problem: Problem, config: Config) -> SearchAlgorithm:
    optimizer, popsize = config.optimizer, config.run.popsize
    start = {"center_init": torch.zeros(problem.solution_length, dtype=torch.float64)} if config.adapt.adapting else {}
    if optimizer.algorithm == "pgpe":
        return PGPE(
            problem, **start,
            popsize=popsize,
            radius_init=optimizer.radius_init,
            center_learning_rate=optimizer.center_learning_rate,
            stdev_learning_rate=optimizer.stdev_learning_rate,
            optimizer="clipup",
            optimizer_config={"max_speed": optimizer.max_speed, "momentum": optimizer.momentum},
            ranking_method=optimizer.ranking,
            symmetric=optimizer.symmetric,
        )
    if optimizer.algorithm == "snes":
        return SNES(problem, popsize=popsize, radius_init=optimizer.radius_init, **start)
    if optimizer.algorithm == "cmaes":
        return CMAES(problem, popsize=popsize, stdev_init=optimizer.radius_init / math.sqrt(problem.solution_length),
                     **start)
    raise ValueError(f"unknown algorithm {optimizer.algorithm!r}")  # config_from_dict refuses it first


def searcher_state(searcher: SearchAlgorithm) -> dict:
    """The searcher's changing state, tensors cloned, and its last population."""
    names = _CMAES_STATE if isinstance(searcher, CMAES) else _GAUSSIAN_STATE
    state = {key: _copy(getattr(searcher, name)) for key, name in names.items()}
    population = searcher.population
    state["population_values"] = None if population is None else population.access_values(keep_evals=True).clone()
    state["population_evals"] = None if population is None else population.access_evals().clone()
    return state


def restore_searcher(searcher: SearchAlgorithm, problem: Problem, state: dict) -> None:
    names = _CMAES_STATE if isinstance(searcher, CMAES) else _GAUSSIAN_STATE
    for key, name in names.items():
        setattr(searcher, name, state[key])
    values, evals = state["population_values"], state["population_evals"]
    if values is not None:
        population = SolutionBatch(problem, popsize=len(values), device="cpu", empty=True)
        population.set_values(values)
        population.set_evals(evals)
        searcher._population = population


def center(searcher: SearchAlgorithm) -> np.ndarray:
    """The search distribution's centre (the mean it samples around)."""
    return searcher.status["center"].detach().cpu().numpy().astype(np.float64).copy()


def stdev_norm(searcher: SearchAlgorithm) -> float:
    """Euclidean norm of the per-coordinate standard deviations of the search distribution."""
    if isinstance(searcher, CMAES):
        variances = torch.diagonal(searcher.C) if searcher.C.ndim == 2 else searcher.C
        return float(searcher.sigma * torch.sqrt(variances.sum()))
    return float(torch.linalg.vector_norm(searcher.status["stdev"]))


def _copy(value):
    return value.clone() if isinstance(value, torch.Tensor) else value
