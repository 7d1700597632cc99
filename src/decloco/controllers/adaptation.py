"""What an adaptation searches: a space of offsets z around a trained controller's parameters.

``decloco adapt`` starts from a trained controller (the start, θ₀) and searches on a new body.
The search algorithm samples offsets z around 0, and ``expand`` maps each to the controller's
own parameters, so that the engine, the run directory and every reader of ``best.json`` see an
ordinary controller of the start's kind. z = 0 gives the start's values exactly.

- ``all``: every parameter, θ = θ₀ + z (z has num_params entries).
- ``body``: a few body-level parameters, for a body whose gait carries over but whose
  direction or timing does not (docs/adaptation.md):

  - ``turn`` (1): the frame the controller reads the body's poses in, turned about the
    vertical by z rad (``Controller.turned``; kinds that read no frame it can turn leave it out);
  - ``phase`` (one per sinusoid): an offset added to each sinusoid's phase φ_i;
  - ``scale`` (1): every sinusoid's amplitude times e^z.

  A kind with none of these (Revolve2's CPG network) has no body space, and says so.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from decloco import portable
from decloco.controllers.networks import Controller, _consecutive
from decloco.errors import UserError

SPACES = ("all", "body")
DEFAULT_SPACE = "all"  # the pilot's choice (studies/adaptation.py, docs/adaptation.md)
# The search's spread (the norm of its standard deviations, as [optimizer] radius_init) in each space.
DEFAULT_RADIUS = {"all": 0.5, "body": 2.0}


@dataclass(frozen=True, eq=False)
class SearchSpace:
    """Offsets z (N x size) around ``start`` (num_params,), and the parameters they stand for."""

    controller: Controller
    start: np.ndarray
    name: str = "all"
    parts: dict[str, slice] = field(default_factory=dict)  # named, consecutive slices of z

    @property
    def size(self) -> int:
        return max((part.stop for part in self.parts.values()), default=0)

    def expand(self, offsets: np.ndarray) -> np.ndarray:
        """(N x num_params): the controller's parameters for each row of ``offsets`` (N x size)."""
        offsets = np.asarray(offsets, dtype=np.float64)
        if offsets.ndim != 2 or offsets.shape[1] != self.size:
            raise ValueError(f"the {self.name} space takes (N x {self.size}) offsets, got {offsets.shape}")
        if self.name == "all":
            return self.start[None, :] + offsets
        params = np.tile(self.start, (len(offsets), 1))
        if "turn" in self.parts:
            params = self.controller.turned(params, offsets[:, self.parts["turn"]][:, 0])
        slices = self.controller.parameter_slices()
        if "phase" in self.parts:
            params[:, slices["phase"]] += offsets[:, self.parts["phase"]]
        if "scale" in self.parts:
            params[:, slices["amplitude"]] *= portable.exp(offsets[:, self.parts["scale"]])
        return params


def search_space(name: str, controller: Controller, start: np.ndarray) -> SearchSpace:
    """The space ``name`` (``SPACES``) around ``start``; UserError if the kind has no such space."""
    start = np.asarray(start, dtype=np.float64).ravel()
    if start.size != controller.num_params:
        raise UserError(f"{controller.name} with {controller.neighbours} neighbours takes {controller.num_params} "
                        f"parameters, the start has {start.size}")
    if name == "all":
        return SearchSpace(controller, start, "all", {"all": slice(0, controller.num_params)})
    if name != "body":
        raise UserError(f"unknown search space {name!r} (known: {', '.join(SPACES)})")
    slices, sizes = controller.parameter_slices(), []
    if controller.turns_frame:
        sizes.append(("turn", 1))
    if "phase" in slices:
        sizes.append(("phase", slices["phase"].stop - slices["phase"].start))
    if "amplitude" in slices:
        sizes.append(("scale", 1))
    if not sizes:
        raise UserError(f"{controller.name} has no body-level parameters (no frame to turn, no sinusoids): "
                        "search every parameter instead (space all, decloco adapt --space all)")
    return SearchSpace(controller, start, "body", _consecutive(*sizes))
