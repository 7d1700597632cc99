"""Revolve2's benchmark brain as a controller with no parameters: targets from time only."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from decloco import portable
from decloco.bodies.geometry import HINGE_RANGE
from decloco.bodies.layout import HingeLayout
from decloco.controllers.networks import Observation


@dataclass(frozen=True)
class SineGait:
    """Hinge j of n (canonical order) gets amplitude · sin(2π · frequency_hz · k / control_hz
    + 2π j / n) at control step k ≥ 1 and 0 at k = 0 (Revolve2 does not control at t = 0).

    It follows the ``Controller`` protocol the engine uses (``neighbours``, ``num_params``,
    ``prepare``, ``targets``); ``params`` is (episodes x 0). Its targets are numpy's only, so
    on the Warp engine it runs on the host (``on_device`` False).
    """

    amplitude: float = 0.8
    frequency_hz: float = 1.0
    control_hz: float = 60.0
    name: str = "sine"
    neighbours: int = 0
    num_params: int = 0
    on_device: ClassVar[bool] = False

    def prepare(self, params: np.ndarray, layout: HingeLayout, num_controls: int) -> tuple[dict, dict]:
        return {}, {}

    def targets(self, prepared: dict, state: dict, observation: Observation, t: int, xp=np) -> tuple[np.ndarray, dict]:
        episodes, hinges = observation.hinges.shape[:2]
        if t == 0:
            return np.zeros((episodes, hinges)), state
        phases = 2.0 * math.pi * np.arange(hinges) / hinges
        row = self.amplitude * portable.sin(2.0 * math.pi * self.frequency_hz * t / self.control_hz + phases)
        return np.tile(np.clip(row, -HINGE_RANGE, HINGE_RANGE), (episodes, 1)), state
