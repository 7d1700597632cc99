"""The wave steered by the heading (docs/controllers.md): a kind beyond the paper, in its own module.

Its steering term is the wave's travelling sinusoids (``WaveSCN.travelling``) with amplitudes
tilted across the body by the heading.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from decloco.bodies.geometry import HINGE_RANGE
from decloco.controllers.networks import POSITION_SCALE, Controller, WaveSCN, gathered, heading, read_out


@dataclass(frozen=True)
class SteerSCN(WaveSCN):
    """The travelling wave steered by the core's heading ψ (the yaw of its x axis from the world's
    +x, the direction the fitness rewards): sinusoid i at hinge j is
    A_i (1 + m_i·p_j + s_i y_j sin ψ) sin(ω_i t + φ_i + k_i·p_j), with y_j the hinge's lateral
    rest position in the core's frame (the second coordinate of p_j, in units of POSITION_SCALE).
    Once the body has turned, the sinusoids grow on one side and shrink on the other, by a
    learned amount per sinusoid (s_i, sign included), so that a learned s_i can make one side
    push harder and turn the body back. Nothing is carried between steps; ψ is read live."""

    def parameter_slices(self) -> dict[str, slice]:
        slices = super().parameter_slices()
        end = max(part.stop for part in slices.values())
        return {**slices, "steer": slice(end, end + self.sinusoids)}

    def prepare(self, params, layout, num_controls):
        """The wave's term and the steering term, each (episodes x num_controls x hinges):
        fourier(t) = F0[t] + sin ψ_t · F1[t]."""
        prepared, state = super().prepare(params, layout, num_controls)
        parts = self.split(params)
        place = layout.position / POSITION_SCALE  # (H, 3)
        amplitude = parts["amplitude"][:, :, None] * parts["steer"][:, :, None] * place[None, None, :, 1]
        return {**prepared, "steering": self.travelling(parts, place, amplitude, num_controls)}, state

    def targets(self, prepared, state, observation, t, xp=np):
        _, sin, _ = heading(observation.core, xp)
        x = gathered(observation.hinges, prepared["inputs"])
        raw = (read_out(x, prepared["w"], xp) + prepared["b"] + prepared["fourier"][:, t]
               + sin[:, None] * prepared["steering"][:, t])
        return xp.clip(raw, -HINGE_RANGE, HINGE_RANGE), state

    # Its steering term reads the lateral rest position alone, which no change of its
    # parameters can read in a turned frame: adaptation turns no frame of it.
    turns_frame: ClassVar[bool] = False
    turned = Controller.turned
