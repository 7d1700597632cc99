"""DecLoco: one decentralised per-joint controller that makes many modular robot bodies walk.

The Python API (docs/python-api.md): ``decloco.bodies(...)``, ``decloco.train(...)``,
``decloco.resume(...)``, ``decloco.adapt(...)``, ``decloco.load(...)``, ``decloco.evaluate(...)``. They load on first
use, so ``import decloco`` starts quickly.
"""

from __future__ import annotations

import importlib

__version__ = "0.1.0"

_API = ("train", "resume", "adapt", "evaluate", "load")
_MODULES = ("bodies",)  # subpackages reached as attributes (decloco.bodies is callable)


def __getattr__(name: str):
    if name in _API:
        return getattr(importlib.import_module("decloco.api"), name)
    if name in _MODULES:
        return importlib.import_module(f"decloco.{name}")
    if name == "UserError":
        return importlib.import_module("decloco.errors").UserError
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted([*globals(), *_API, *_MODULES, "UserError"])


__all__ = ["UserError", "adapt", "bodies", "evaluate", "load", "resume", "train"]
