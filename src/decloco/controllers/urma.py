"""The wave with URMA's description of a body (docs/controllers.md): a kind beyond the paper.

URMA (Bohlinger et al., CoRL 2024, "One policy to run them all") transfers one policy across
bodies by describing each joint in the trunk's frame, normalised by the robot's size, and by
reading the trunk's state in its own frame. This kind does both for the travelling wave:

- each hinge j is described by d_j = (p_j / ρ, a_j): its rest position in the core's frame over
  the body's size ρ (the largest distance of a hinge from the core at rest), and its joint axis
  in the core's frame (``description``); a body and the same body scaled read the same d_j;
- the wave's phase shift and gain read d_j (k_i, m_i: 6 numbers per sinusoid);
- the read-out takes each hinge's own and neighbours' live poses in the core's heading frame,
  positions over ρ (``global``'s frame, ``networks.in_heading_frame``);
- g, the core's state in the core's own frame (``body_frame``): its linear velocity, its angular
  velocity (the yaw rate among it) and gravity, enters every hinge through (1, d_j)ᵀ U g: a
  part every hinge shares, and a part that depends on where the hinge sits and how it bends.
  The angular velocity is read in units of 10 rad/s (``READ_SCALE``): a flailing core turns at a
  few rad/s, and read unscaled at the search's initial spread (about 0.14 per parameter) it gave
  each hinge about a quarter radian of target per rad/s, enough to saturate the hinges and feed
  the flailing back (docs/fitness-study.md §12); scaled, every part of g starts at the size of
  the other inputs, a few tenths.

target_j = clip(w·x̃_j + (1, d_j)ᵀ U g + b + Σ_i A_i (1 + m_i·d_j) sin(ω_i t + φ_i + k_i·d_j), ±range).
Nothing is carried between steps.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from decloco import portable
from decloco.bodies.geometry import HINGE_RANGE
from decloco.bodies.layout import HingeLayout
from decloco.controllers.networks import Controller, WaveSCN, _consecutive, gathered, in_heading_frame, read_out

DESCRIPTION_SIZE = 6  # d_j: rest position over the body's size (3), joint axis (3), both in the core's frame
FEEDBACK_SIZE = DESCRIPTION_SIZE + 1  # (1, d_j): what the core's state reaches a hinge through
BODY_FRAME_SIZE = 9  # g: the core's linear velocity (3), angular velocity (3) and gravity (3), in the core's frame
# g as the controller reads it: m/s, rad/s over 10, and gravity's unit vector (module docstring)
READ_SCALE = np.array([1.0, 1.0, 1.0, 0.1, 0.1, 0.1, 1.0, 1.0, 1.0])


def body_size(layout: HingeLayout) -> float:
    """ρ (m): the largest distance of a hinge's moved body (its servo) from the core's centre at rest."""
    x, y, z = layout.position[:, 0], layout.position[:, 1], layout.position[:, 2]
    return float(np.sqrt(np.max(x * x + y * y + z * z)))


def description(layout: HingeLayout) -> np.ndarray:
    """(H x 6) d_j = (p_j / ρ, a_j) for every hinge, in canonical order."""
    return np.concatenate([layout.position / body_size(layout), layout.axis], axis=1)


def body_frame(core, core_velocity, xp=np):
    """(E x 9) the core's linear velocity, angular velocity and gravity (unit, down), each in the
    core's frame: Rᵀv, ω (the free joint's angular velocity is in that frame already), Rᵀ(0, 0, -1),
    with R the core's rotation from its quaternion [x, y, z, w]."""
    qx, qy, qz, qw = core[:, 3], core[:, 4], core[:, 5], core[:, 6]
    # The rotation matrix's columns: (Rᵀv)_k = column k · v.
    columns = (
        (1.0 - 2.0 * (qy * qy + qz * qz), 2.0 * (qx * qy + qz * qw), 2.0 * (qx * qz - qy * qw)),
        (2.0 * (qx * qy - qz * qw), 1.0 - 2.0 * (qx * qx + qz * qz), 2.0 * (qy * qz + qx * qw)),
        (2.0 * (qx * qz + qy * qw), 2.0 * (qy * qz - qx * qw), 1.0 - 2.0 * (qx * qx + qy * qy)),
    )
    vx, vy, vz = core_velocity[:, 0], core_velocity[:, 1], core_velocity[:, 2]
    velocity = [column[0] * vx + column[1] * vy + column[2] * vz for column in columns]
    gravity = [-column[2] for column in columns]
    return xp.stack([*velocity, core_velocity[:, 3], core_velocity[:, 4], core_velocity[:, 5], *gravity], -1)


@dataclass(frozen=True)
class UrmaWave(WaveSCN):
    """The travelling wave on URMA's hinge descriptions, with the core's body-frame state (module docstring)."""

    def parameter_slices(self) -> dict[str, slice]:
        s = self.sinusoids
        return _consecutive(("w", self.input_size), ("u", FEEDBACK_SIZE * BODY_FRAME_SIZE), ("b", 1),
                            ("amplitude", s), ("frequency", s), ("phase", s), ("wave", DESCRIPTION_SIZE * s),
                            ("gain", DESCRIPTION_SIZE * s))

    def describe(self, layout):
        """The wave's phase and gain read d_j (``description``) instead of the rest position."""
        return description(layout)

    def prepare(self, params, layout, num_controls):
        prepared, state = super().prepare(params, layout, num_controls)
        place = self.describe(layout)
        # (1, d_j)ᵀ U: (E x H x 9), what each hinge makes of the core's body-frame state
        reads = np.concatenate([np.ones((len(place), 1)), place], axis=1)
        u = self.split(params)["u"].reshape(-1, FEEDBACK_SIZE, BODY_FRAME_SIZE)
        # READ_SCALE folded into U's columns: the same as scaling g at every step, once
        return {**prepared, "feedback": portable.contract("ekg,hk->ehg", u, reads) * READ_SCALE,
                "size": np.array([body_size(layout)])}, state

    # It reads every pose in the core's heading frame and the core's state in its own frame, both
    # turning with the body: adaptation has no world frame of it to turn.
    turns_frame: ClassVar[bool] = False
    turned = Controller.turned

    def targets(self, prepared, state, observation, t, xp=np):
        local, _ = in_heading_frame(observation, xp)
        size = prepared["size"][0]
        local = xp.concatenate([local[..., 0:3] / size, local[..., 3:]], -1)  # positions over the body's size
        x = gathered(local, prepared["inputs"])
        g = body_frame(observation.core, observation.core_velocity, xp)
        raw = (read_out(x, prepared["w"], xp) + portable.contract("ehg,eg->eh", prepared["feedback"], g, xp=xp)
               + prepared["b"] + prepared["fourier"][:, t])
        return xp.clip(raw, -HINGE_RANGE, HINGE_RANGE), state
