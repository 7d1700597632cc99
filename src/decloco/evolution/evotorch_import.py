"""EvoTorch, imported without the optional libraries its loggers would use.

``import evotorch`` imports its logging module, which imports pandas, Sacred, MLflow, Neptune and
W&B whenever they are installed (about 1.5 s of every training process once ``decloco[trackers]``
is), and its wrapper of pycma, which imports pycma and with it SciPy's statistics and pyplot
(about 2.5 s), though decloco uses neither EvoTorch's loggers (its trackers are observers of its
own, ``decloco.trackers``) nor that wrapper (``[optimizer] algorithm = "cmaes"`` is EvoTorch's own
CMA-ES). Import this module before EvoTorch: it hides those libraries from
EvoTorch's first import only (each falls back to None there, as when not installed) and leaves
them importable for everything else.
"""

from __future__ import annotations

import importlib
import sys

# evotorch.logging's and evotorch.algorithms.pycmaes's try/except imports
OPTIONAL = ("pandas", "sacred", "mlflow", "neptune", "wandb", "cma")


def import_evotorch():
    if "evotorch" in sys.modules:
        return sys.modules["evotorch"]
    hidden = [name for name in OPTIONAL if name not in sys.modules]
    for name in hidden:
        sys.modules[name] = None  # `import name` raises ImportError while this is there
    try:
        return importlib.import_module("evotorch")
    finally:
        for name in hidden:
            if name in sys.modules and sys.modules[name] is None:
                del sys.modules[name]


import_evotorch()
