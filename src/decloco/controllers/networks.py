"""The per-joint controllers: SCN (DecLoco), SCN-0 and MLP-4, vectorised over episodes × hinges.

A controller is a parameter layout plus a pure function of (input, control-step index): one
parameter vector per episode, shared by every hinge of that episode's body. Inputs are
``x`` of shape (episodes x hinges x input_size): each hinge's live state followed by its
neighbours' (SPEC §3); outputs are joint targets (episodes x hinges), clipped to the hinge range.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from decloco.bodies.geometry import HINGE_RANGE
from decloco.errors import UserError

STATE_SIZE = 7  # position (3) + quaternion x y z w (4)
CONTROLLER_NAMES = ("decloco", "scn0", "mlp4")


@dataclass(frozen=True)
class Controller:
    """A controller kind with its sizes; ``prepare`` then ``targets`` compute joint targets."""

    name: str
    neighbours: int
    sinusoids: int = 16
    hidden: int = 16

    @property
    def input_size(self) -> int:
        return STATE_SIZE * (self.neighbours + 1)

    @property
    def num_params(self) -> int:
        if self.name == "mlp4":
            return self.hidden * self.input_size + self.hidden + self.hidden + 1
        return self.input_size + 1 + 3 * self.sinusoids

    def prepare(self, params: np.ndarray, num_controls: int) -> dict[str, np.ndarray]:
        """Split (episodes x num_params) into named arrays, hoisting what does not depend on the input.

        For the SCNs the Fourier term is the same for every hinge and input-independent, so it
        is computed for all ``num_controls`` control steps at once: (episodes x num_controls).
        """
        params = np.asarray(params, dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.num_params:
            raise UserError(
                f"{self.name} with {self.neighbours} neighbours takes {self.num_params} parameters, "
                f"got {params.shape[-1] if params.ndim else 0}"
            )
        d, h, s = self.input_size, self.hidden, self.sinusoids
        if self.name == "mlp4":
            return {
                "W1": params[:, : h * d].reshape(-1, h, d).transpose(0, 2, 1).copy(),  # (E, d, h)
                "b1": params[:, h * d : h * d + h][:, None, :],
                "w2": params[:, h * d + h : h * d + 2 * h][:, :, None],
                "b2": params[:, -1:],
            }
        amplitude = params[:, d + 1 : d + 1 + s]
        frequency = params[:, d + 1 + s : d + 1 + 2 * s]
        phase = params[:, d + 1 + 2 * s : d + 1 + 3 * s]
        t = np.arange(num_controls, dtype=np.float64)
        fourier = (amplitude[:, None, :] * np.sin(frequency[:, None, :] * t[None, :, None] + phase[:, None, :])).sum(-1)
        return {"w": params[:, :d, None].copy(), "b": params[:, d : d + 1], "fourier": fourier}

    def targets(self, prepared: dict[str, np.ndarray], x: np.ndarray, t: int) -> np.ndarray:
        """Joint targets (episodes x hinges) at control step ``t`` for inputs ``x`` (E x hinges x input_size)."""
        if self.name == "mlp4":
            hidden = np.tanh(x @ prepared["W1"] + prepared["b1"])
            raw = np.tanh((hidden @ prepared["w2"])[..., 0] + prepared["b2"]) * HINGE_RANGE
        else:
            raw = (x @ prepared["w"])[..., 0] + prepared["b"] + prepared["fourier"][:, t : t + 1]
        return np.clip(raw, -HINGE_RANGE, HINGE_RANGE)


def make_controller(name: str, *, neighbours: int | None = None, sinusoids: int = 16, hidden: int = 16) -> Controller:
    """The controller called ``name``; SCN-0 always has 0 neighbours, the others 4 by default."""
    if name not in CONTROLLER_NAMES:
        raise UserError(f"unknown controller {name!r} (known: {', '.join(CONTROLLER_NAMES)})")
    if name == "scn0":
        if neighbours not in (None, 0):
            raise UserError(f"scn0 uses no neighbours, got neighbours = {neighbours}")
        neighbours = 0
    elif neighbours is None:
        neighbours = 4
    for label, value in (("neighbours", neighbours), ("sinusoids", sinusoids), ("hidden", hidden)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise UserError(f"{label} must be a non-negative whole number, got {value!r}")
    if name != "scn0" and neighbours < 1:
        raise UserError(f"{name} needs at least one neighbour (use scn0 for none)")
    return Controller(name=name, neighbours=neighbours, sinusoids=sinusoids, hidden=hidden)
