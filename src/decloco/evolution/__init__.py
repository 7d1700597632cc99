"""Training: EvoTorch's PGPE + ClipUp (or SNES, CMA-ES) on the batched engine, run directories, presets.

The settings (``config``) and the records a run reports (``records``) load without torch and
EvoTorch; everything else is loaded on first use, so a command line starts quickly.
"""

from __future__ import annotations

import importlib

from decloco.evolution.config import PRESETS, Config, OptimizerConfig, RunConfig, config_from_dict, load_config
from decloco.evolution.records import GenerationStats, Observer, PerturbedMeasure, RunInfo, Selection, Solution

_LAZY = {
    "LocomotionProblem": "decloco.evolution.problem",
    "EVAL_DATA_TERMS": "decloco.evolution.problem",
    "GenerationPlan": "decloco.evolution.problem",
    "Training": "decloco.evolution.training",
    "train": "decloco.evolution.runner",
    "resume": "decloco.evolution.runner",
}


def __getattr__(name: str):
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def config_from_params_metadata(metadata: dict) -> Config:
    """The Config a best.json / best_genN.json was trained with, from read_params' metadata."""
    from decloco.errors import UserError

    if not isinstance(metadata.get("config"), dict):
        raise UserError("this params file has no training config in it (it was not written by decloco train)")
    return config_from_dict(metadata["config"], source="params file")


__all__ = [
    "EVAL_DATA_TERMS", "PRESETS", "Config", "GenerationPlan", "GenerationStats", "LocomotionProblem", "Observer",
    "OptimizerConfig", "PerturbedMeasure", "RunConfig", "RunInfo", "Selection", "Solution", "Training",
    "config_from_dict", "config_from_params_metadata", "load_config", "resume", "train",
]
