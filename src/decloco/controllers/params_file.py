"""The params file: one controller's parameters and the metadata to reproduce them.

JSON: ``{"controller": NAME, "neighbours": 4, "sinusoids": 16, "hidden": 16, "params": [...],
...metadata}``: NAME from the controller registry, the sizes of ``Controller.sizes``
(docs/run-directory.md, best.json). ``train`` writes the best solution as one; ``evaluate``
and ``render`` read it. A wrong length or an unknown controller is refused with one clear line.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from decloco.atomic import atomic_write_text
from decloco.controllers.networks import SIZE_KEYS, Controller
from decloco.controllers.registry import make_controller
from decloco.errors import UserError
from decloco.userfiles import read_user_text


def write_params(path: str | Path, controller: Controller, params: np.ndarray, **metadata) -> None:
    """Write atomically (temporary file, then rename), so a crash never leaves half a file."""
    params = np.asarray(params, dtype=np.float64).ravel()
    if params.size != controller.num_params:
        raise ValueError(f"{controller.name} has {controller.num_params} parameters, got {params.size}")
    document = {
        "controller": controller.name,
        **controller.sizes(),
        "params": params.tolist(),
        **metadata,
    }
    atomic_write_text(path, json.dumps(document, indent=1) + "\n")


def read_params(path: str | Path) -> tuple[Controller, np.ndarray, dict]:
    """(controller, params (num_params,), metadata) from a params file; UserError if it is not one."""
    path = Path(path)
    text = read_user_text(path, "params file")
    try:
        document = json.loads(text)
    except RecursionError:
        raise UserError(f"{path}: not a params file (nested too deep)") from None
    except json.JSONDecodeError as error:
        raise UserError(f"{path}: not a params file (invalid JSON at line {error.lineno})") from None
    if not isinstance(document, dict) or "controller" not in document or "params" not in document:
        raise UserError(f"{path}: not a params file (needs \"controller\" and \"params\")")
    try:
        controller = make_controller(document["controller"], **{key: document[key] for key in SIZE_KEYS if key in document})
    except UserError as error:
        raise UserError(f"{path}: {error}") from None
    params = document["params"]
    if not isinstance(params, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in params):
        raise UserError(f"{path}: \"params\" must be a list of numbers")
    bad = next((index for index, value in enumerate(params) if not _finite(value)), None)
    if bad is not None:  # JSON's NaN and Infinity, or a number too large for a float
        raise UserError(f"{path}: \"params\" must be finite numbers, parameter {bad} is {params[bad]!r}")
    if len(params) != controller.num_params:
        raise UserError(
            f"{path}: {controller.name} with {controller.neighbours} neighbours takes "
            f"{controller.num_params} parameters, the file has {len(params)}"
        )
    metadata = {k: v for k, v in document.items() if k not in ("controller", "params", *SIZE_KEYS)}
    return controller, np.asarray(params, dtype=np.float64), metadata


def _finite(value: int | float) -> bool:
    try:
        return math.isfinite(value)
    except OverflowError:  # an integer beyond any float
        return False
