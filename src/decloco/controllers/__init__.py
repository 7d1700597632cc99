"""Controllers shared by every hinge: SCN (DecLoco), SCN-0, MLP-4, and their params files."""

from decloco.controllers.networks import CONTROLLER_NAMES, STATE_SIZE, Controller, make_controller
from decloco.controllers.params_file import read_params, write_params

__all__ = ["CONTROLLER_NAMES", "STATE_SIZE", "Controller", "make_controller", "read_params", "write_params"]
