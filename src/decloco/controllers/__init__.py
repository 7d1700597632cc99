"""Controllers shared by every hinge: SCN (DecLoco), SCN-0, MLP-4, the registry, and params files."""

from decloco.controllers.networks import MLP4, SCN, STATE_SIZE, Controller
from decloco.controllers.params_file import read_params, write_params
from decloco.controllers.registry import CONTROLLER_NAMES, CONTROLLERS, ControllerKind, controller_kind, make_controller
from decloco.controllers.sampling import random_params
from decloco.controllers.sine import SineGait

__all__ = [
    "CONTROLLERS", "CONTROLLER_NAMES", "MLP4", "SCN", "STATE_SIZE", "Controller", "ControllerKind", "SineGait",
    "controller_kind", "make_controller", "random_params", "read_params", "write_params",
]
