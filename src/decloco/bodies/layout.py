"""What a controller may know of the body it drives: a static description of every hinge.

Controllers beyond the paper's SCN need to know where a hinge sits, not only how it moves
now (docs/controllers.md). ``hinge_layout`` computes, once per compiled body and in
canonical hinge order, each hinge's place at rest and in the module tree. It is computed
from the body and its model at rest, never from an episode's first step, so a perturbation
or a start state cannot change it. The engine hands it to ``Controller.prepare``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import mujoco
import numpy as np

from decloco import portable
from decloco.bodies.mjcf import RobotModel
from decloco.bodies.tree import Body, grid_cells


@dataclass(frozen=True, eq=False)
class HingeLayout:
    """One body's hinges at rest, canonical order, H hinges; frames are the core's at rest.

    position: (H x 3) m, the body each hinge moves (its servo), relative to the core's centre.
    orientation: (H x 4) that body's orientation, quaternion [x, y, z, w] (the engine's order).
    axis: (H x 3) the hinge's joint axis, a unit vector.
    grid: (H x 3) integer Revolve2 grid position of the hinge module (core at the origin, one
        cell per module: ``Body.grid_position`` in Revolve2).
    depth: (H,) modules from the core to the hinge (a hinge on a core face: 1).
    parent: (H,) index of the nearest hinge above it in the tree, -1 where there is none.
    distance: (H x H) tree distance between hinges, counted in modules.
    """

    name: str
    position: np.ndarray
    orientation: np.ndarray
    axis: np.ndarray
    grid: np.ndarray
    depth: np.ndarray
    parent: np.ndarray
    distance: np.ndarray
    body: Body = field(repr=False)

    @property
    def num_hinges(self) -> int:
        return len(self.depth)

    def neighbours(self, count: int) -> np.ndarray:
        """(H x count) each hinge's nearest other hinges (``Body.hinge_neighbours``), the engine's rule."""
        return self.body.hinge_neighbours(count)


def hinge_layout(robot: RobotModel) -> HingeLayout:
    """The layout of ``robot``'s hinges, read off its model at rest and its module tree."""
    model, body = robot.model, robot.body
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    core = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "core")
    core_rotation = data.xmat[core].reshape(3, 3)
    hinges = body.num_hinges
    position, orientation, axis = np.empty((hinges, 3)), np.empty((hinges, 4)), np.empty((hinges, 3))
    core_inverse = np.empty(4)
    mujoco.mju_negQuat(core_inverse, data.xquat[core])
    for index in range(hinges):
        moved = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, f"hinge{index}")
        joint = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"hinge{index}")
        position[index] = portable.contract("ji,j->i", core_rotation, data.xpos[moved] - data.xpos[core])
        axis[index] = portable.contract("ji,j->i", core_rotation, data.xaxis[joint])
        relative = np.empty(4)  # w x y z
        mujoco.mju_mulQuat(relative, core_inverse, data.xquat[moved])
        orientation[index] = [*relative[1:], relative[0]]
    cells = dict(grid_cells(body))
    paths = body.hinge_paths
    parent = np.full(hinges, -1, dtype=np.int64)
    for index, path in enumerate(paths):
        above = [other for other, candidate in enumerate(paths) if len(candidate) < len(path)
                 and path[: len(candidate)] == candidate]
        if above:
            parent[index] = max(above, key=lambda other: len(paths[other]))
    return HingeLayout(
        name=body.name, position=position, orientation=orientation, axis=axis,
        grid=np.array([cells[path] for path in paths], dtype=np.int64),
        depth=np.array([len(path) for path in paths], dtype=np.int64),
        parent=parent, distance=body.hinge_distances, body=body,
    )
