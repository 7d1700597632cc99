"""The per-joint controllers: SCN (DecLoco and SCN-0) and MLP-4, vectorised over episodes × hinges.

A controller is a parameter layout plus a pure function of (input, control-step index): one
parameter vector per episode, shared by every hinge of that episode's body. Inputs are
``x`` of shape (episodes x hinges x input_size): each hinge's live state followed by its
neighbours' (README, "Controllers"); outputs are joint targets (episodes x hinges), clipped to
the hinge range. What the engine needs of any controller is the small protocol of
``Controller``: ``neighbours``, ``num_params``, ``prepare`` and ``targets``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from decloco.bodies.geometry import HINGE_RANGE
from decloco.errors import UserError

STATE_SIZE = 7  # position (3) + quaternion x y z w (4)
SIZE_KEYS = ("neighbours", "sinusoids", "hidden")


@dataclass(frozen=True)
class Controller:
    """A controller kind with its sizes; ``prepare`` then ``targets`` compute joint targets.

    Every kind carries the same three sizes (the params file records them all); each kind uses
    the ones its layout needs.
    """

    name: str
    neighbours: int
    sinusoids: int = 16
    hidden: int = 16

    @property
    def input_size(self) -> int:
        return STATE_SIZE * (self.neighbours + 1)

    def sizes(self) -> dict[str, int]:
        """The sizes as a params file records them (``SIZE_KEYS``)."""
        return {key: getattr(self, key) for key in SIZE_KEYS}

    def parameter_slices(self) -> dict[str, slice]:
        """Named, consecutive slices of a parameter vector, in order."""
        raise NotImplementedError

    @property
    def num_params(self) -> int:
        return max(part.stop for part in self.parameter_slices().values())

    def split(self, params: np.ndarray) -> dict[str, np.ndarray]:
        """(episodes x num_params) cut into its named parts (views), after checking the width."""
        params = np.asarray(params, dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.num_params:
            raise UserError(
                f"{self.name} with {self.neighbours} neighbours takes {self.num_params} parameters, "
                f"got {params.shape[-1] if params.ndim else 0}"
            )
        return {name: params[:, part] for name, part in self.parameter_slices().items()}

    def prepare(self, params: np.ndarray, num_controls: int) -> dict[str, np.ndarray]:
        """Arrays for ``targets``, hoisting whatever does not depend on the input."""
        raise NotImplementedError

    def targets(self, prepared: dict[str, np.ndarray], x: np.ndarray, t: int) -> np.ndarray:
        """Joint targets (episodes x hinges) at control step ``t`` for inputs ``x`` (E x hinges x input_size)."""
        raise NotImplementedError


def _consecutive(*parts: tuple[str, int]) -> dict[str, slice]:
    slices, start = {}, 0
    for name, size in parts:
        slices[name] = slice(start, start + size)
        start += size
    return slices


@dataclass(frozen=True)
class SCN(Controller):
    """The paper's sinusoid-coupled network: a linear read-out of the inputs plus a Fourier term."""

    def parameter_slices(self) -> dict[str, slice]:
        s = self.sinusoids
        return _consecutive(("w", self.input_size), ("b", 1), ("amplitude", s), ("frequency", s), ("phase", s))

    def prepare(self, params: np.ndarray, num_controls: int) -> dict[str, np.ndarray]:
        """The Fourier term is the same for every hinge and input-independent, so it is computed
        for all ``num_controls`` control steps at once: (episodes x num_controls)."""
        parts = self.split(params)
        t = np.arange(num_controls, dtype=np.float64)
        fourier = (parts["amplitude"][:, None, :]
                   * np.sin(parts["frequency"][:, None, :] * t[None, :, None] + parts["phase"][:, None, :])).sum(-1)
        return {"w": parts["w"][:, :, None].copy(), "b": parts["b"], "fourier": fourier}

    def targets(self, prepared: dict[str, np.ndarray], x: np.ndarray, t: int) -> np.ndarray:
        raw = (x @ prepared["w"])[..., 0] + prepared["b"] + prepared["fourier"][:, t : t + 1]
        return np.clip(raw, -HINGE_RANGE, HINGE_RANGE)


@dataclass(frozen=True)
class MLP4(Controller):
    """The paper's MLP baseline: one tanh hidden layer, a tanh output scaled to the hinge range."""

    def parameter_slices(self) -> dict[str, slice]:
        h = self.hidden
        return _consecutive(("W1", h * self.input_size), ("b1", h), ("w2", h), ("b2", 1))

    def prepare(self, params: np.ndarray, num_controls: int) -> dict[str, np.ndarray]:
        parts = self.split(params)
        return {
            "W1": parts["W1"].reshape(-1, self.hidden, self.input_size).transpose(0, 2, 1).copy(),  # (E, d, h)
            "b1": parts["b1"][:, None, :],
            "w2": parts["w2"][:, :, None],
            "b2": parts["b2"],
        }

    def targets(self, prepared: dict[str, np.ndarray], x: np.ndarray, t: int) -> np.ndarray:
        hidden = np.tanh(x @ prepared["W1"] + prepared["b1"])
        raw = np.tanh((hidden @ prepared["w2"])[..., 0] + prepared["b2"]) * HINGE_RANGE
        return np.clip(raw, -HINGE_RANGE, HINGE_RANGE)
