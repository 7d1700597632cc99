"""Controllers shared by every hinge: the protocol, the paper's kinds and ours, the registry, params files."""

from decloco.controllers.networks import (CPG, MLP4, SCN, STATE_SIZE, Controller, GlobalSCN, Observation,
                                          WaveSCN)
from decloco.controllers.params_file import read_params, write_params
from decloco.controllers.registry import (CONTROLLERS, ControllerKind, controller_kind, controller_names,
                                          make_controller, register, unregister)
from decloco.controllers.sampling import random_params
from decloco.controllers.sine import SineGait
from decloco.controllers.steer import SteerSCN

__all__ = [
    "CONTROLLERS", "CPG", "MLP4", "SCN", "STATE_SIZE", "Controller", "ControllerKind", "GlobalSCN", "Observation",
    "SineGait", "SteerSCN", "WaveSCN", "controller_kind", "controller_names", "make_controller", "random_params",
    "read_params", "register", "unregister", "write_params",
]
