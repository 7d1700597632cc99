"""A body as a MuJoCo model, built with MuJoCo's model-editing API (MjSpec).

One MuJoCo body per rigid part: the core (with the frames of the hinges on it) and, for every
active hinge, the part that hinge moves (its two servo boxes and the bricks and hinge frames
rigidly attached beyond it). Hinge ``i`` in canonical order is joint ``hinge{i}``, moves body
``hinge{i}`` and is driven by actuator ``servo{i}``. Sensors give the engine what it reads at
every control step: the core position, then each moved body's frame position (its joint
anchor) and quaternion. They read the body frame (``xbody``): a ``body`` frame sensor would
read the inertial frame, whose orientation follows the principal axes, not the module.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from decloco import portable
from decloco.bodies import geometry as g
from decloco.bodies.tree import FACE_YAW_DEG, Body, Module

TIMESTEP = 0.001
GRAVITY = (0.0, 0.0, -9.81)
CORE_SENSOR_SIZE = 3  # core framepos
HINGE_SENSOR_SIZE = 7  # moved body framepos (3) + framequat (4, w x y z)

_COLOURS = {
    "core": (1.0, 0.85, 0.2, 1.0),
    "brick": (0.2, 0.45, 0.9, 1.0),
    "frame": (0.85, 0.25, 0.2, 1.0),
    "servo": (0.35, 0.35, 0.35, 1.0),
}


@dataclass(frozen=True)
class RobotModel:
    """A compiled body: the MjModel and what the engine needs to read and drive it."""

    body: Body
    model: mujoco.MjModel
    torque_limited: bool

    @property
    def num_hinges(self) -> int:
        return self.body.num_hinges

    def initial_state(self) -> np.ndarray:
        """(nstate,) full physics state at rest, lowest point on the ground."""
        data = mujoco.MjData(self.model)
        mujoco.mj_forward(self.model, data)
        state = np.empty(mujoco.mj_stateSize(self.model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
        mujoco.mj_getState(self.model, data, state, mujoco.mjtState.mjSTATE_FULLPHYSICS)
        return state


INTEGRATORS = {"rk4": mujoco.mjtIntegrator.mjINT_RK4, "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST,
               "euler": mujoco.mjtIntegrator.mjINT_EULER}
CONES = {"pyramidal": mujoco.mjtCone.mjCONE_PYRAMIDAL, "elliptic": mujoco.mjtCone.mjCONE_ELLIPTIC}
# Which contacts MuJoCo looks for: "all" (the paper's: every pair of geoms not in one body or a
# parent and its child) or "floor" (only module-floor contacts; a body's modules pass through
# each other: a cheaper search physics, which the presets' [judge] replaces by "all").
COLLISIONS = ("all", "floor")
SOLVER_ITERATIONS, LINE_SEARCH_ITERATIONS = 100, 50  # MuJoCo's defaults (mjOption.iterations, ls_iterations)


def build_spec(body: Body, *, torque_limited: bool = True, integrator: str = "rk4", timestep: float = TIMESTEP,
               iterations: int = SOLVER_ITERATIONS, ls_iterations: int = LINE_SEARCH_ITERATIONS,
               cone: str = "pyramidal", collisions: str = "all") -> mujoco.MjSpec:
    """The MjSpec of ``body`` on a flat floor, resting with its lowest point on the ground.

    integrator, timestep: RK4 at 1 ms is the paper's (Revolve2's); another choice is other
    physics, not a faster version of the same (docs/model.md). iterations, ls_iterations: the
    constraint solver's and its line search's most iterations per step; cone: the friction cone;
    collisions: ``COLLISIONS``. Their defaults are MuJoCo's, the paper's physics."""
    spec = _unplaced_spec(body, torque_limited=torque_limited)
    spec.option.integrator = INTEGRATORS[integrator]
    spec.option.timestep = timestep
    for name, value, known in (("cone", cone, CONES), ("collisions", collisions, COLLISIONS)):
        if value not in known:
            raise ValueError(f"{name} must be one of {', '.join(known)}, got {value!r}")
    spec.option.iterations = iterations
    spec.option.ls_iterations = ls_iterations
    spec.option.cone = CONES[cone]
    if collisions == "floor":  # a robot geom collides with the floor (conaffinity 1), not with another robot geom
        for geom in spec.geoms:
            if geom.name != "floor":
                geom.conaffinity = 0
    probe = spec.compile()
    data = mujoco.MjData(probe)
    mujoco.mj_forward(probe, data)
    spec.body("core").pos = [0.0, 0.0, -_lowest_point(probe, data)]
    return spec


def compiled_physics(model: mujoco.MjModel) -> dict:
    """The physics settings ``model`` was compiled with, as ``build_spec`` takes them (integrator,
    timestep, iterations, ls_iterations, cone, collisions)."""
    robot = [geom for geom in range(model.ngeom) if model.geom_bodyid[geom] != 0]  # not the world's floor
    return {"integrator": next(name for name, value in INTEGRATORS.items() if value == model.opt.integrator),
            "timestep": float(model.opt.timestep), "iterations": int(model.opt.iterations),
            "ls_iterations": int(model.opt.ls_iterations),
            "cone": next(name for name, value in CONES.items() if value == model.opt.cone),
            "collisions": "floor" if robot and not model.geom_conaffinity[robot].any() else "all"}


def build_model(body: Body, *, torque_limited: bool = True, **physics) -> RobotModel:
    """Compile ``body``; ``physics``: ``build_spec``'s integrator, timestep, iterations,
    ls_iterations, cone and collisions."""
    spec = build_spec(body, torque_limited=torque_limited, **physics)
    return RobotModel(body=body, model=spec.compile(), torque_limited=torque_limited)


def export_xml(body: Body, *, torque_limited: bool = True) -> str:
    """MJCF text of ``body`` that plain MuJoCo loads."""
    spec = build_spec(body, torque_limited=torque_limited)
    spec.compile()
    return spec.to_xml()


def _unplaced_spec(body: Body, *, torque_limited: bool) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.modelname = body.name
    spec.compiler.degree = False  # MjSpec reads angles (joint ranges) as degrees unless told
    spec.option.timestep = TIMESTEP
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = GRAVITY
    _add_scene(spec)

    core = spec.worldbody.add_body(name="core")
    core.add_freejoint(name="root")
    _add_box(core, g.CORE_SIZE, g.CORE_MASS, np.zeros(3), _IDENTITY, "core", "core")
    core.add_camera(
        name="track",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, -1.1, 0.7],
        xyaxes=[1, 0, 0, 0, 0.54, 0.84],
    )
    core.add_light(
        name="spot",
        mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
        pos=[0.0, 0.0, 2.0],
        dir=[0.0, 0.0, -1.0],
        diffuse=[0.6, 0.6, 0.6],
    )
    spec.add_sensor(
        name="core_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname="core",
    )

    builder = _Builder(spec, torque_limited)
    half = g.CORE_SIZE[0] / 2
    core_faces = {"front": (half, 0, 0), "left": (0, half, 0), "back": (-half, 0, 0), "right": (0, -half, 0)}
    for face, child in body.root.children.items():
        frame = _attachment(np.array(core_faces[face], float), _IDENTITY, face)
        _add_module(builder, core, child, frame)
    return spec


class _Builder:
    """The spec being built and the running hinge and brick numbers (canonical order)."""

    def __init__(self, spec: mujoco.MjSpec, torque_limited: bool):
        self.spec = spec
        self.torque_limited = torque_limited
        self.hinges = 0
        self.bricks = 0


def _add_module(builder: _Builder, parent, module: Module, attachment) -> None:
    """Add ``module`` to MuJoCo body ``parent`` at attachment frame (pos, quat) of that body."""
    pos, quat = attachment
    quat = _mul(quat, _quat_about((1.0, 0.0, 0.0), module.rotation_deg))
    if module.type == "brick":
        half = g.BRICK_SIZE[0] / 2
        centre = pos + _rotate(quat, (half, 0.0, 0.0))
        _add_box(parent, g.BRICK_SIZE, g.BRICK_MASS, centre, quat, "brick", f"brick{builder.bricks}")
        builder.bricks += 1
        faces = {"front": (half, 0, 0), "left": (0, half, 0), "right": (0, -half, 0)}
        for face, child in module.children.items():
            face_pos = centre + _rotate(quat, faces[face])
            _add_module(builder, parent, child, _attachment(face_pos, quat, face))
        return

    spec, index = builder.spec, builder.hinges
    builder.hinges += 1
    frame_centre = pos + _rotate(quat, (g.HINGE_FRAME_CENTRE, 0.0, 0.0))
    _add_box(parent, g.HINGE_FRAME_SIZE, g.HINGE_FRAME_MASS, frame_centre, quat, "frame", f"hinge{index}_frame")
    moved = parent.add_body(
        name=f"hinge{index}",
        pos=pos + _rotate(quat, (g.HINGE_JOINT_POS, 0.0, 0.0)),
        quat=quat,
    )
    moved.add_joint(
        name=f"hinge{index}",
        type=mujoco.mjtJoint.mjJNT_HINGE,
        axis=[0.0, 1.0, 0.0],
        range=[-g.HINGE_RANGE, g.HINGE_RANGE],
        limited=mujoco.mjtLimited.mjLIMITED_TRUE,
        armature=g.HINGE_ARMATURE,
    )
    local = g.HINGE_JOINT_POS
    _add_box(moved, g.HINGE_SERVO1_SIZE, g.HINGE_SERVO1_MASS, np.array([g.HINGE_SERVO1_CENTRE - local, 0, 0]),
             _IDENTITY, "servo", f"hinge{index}_servo1")
    _add_box(moved, g.HINGE_SERVO2_SIZE, g.HINGE_SERVO2_MASS, np.array([g.HINGE_SERVO2_CENTRE - local, 0, 0]),
             _IDENTITY, "servo", f"hinge{index}_servo2")
    servo = spec.add_actuator(name=f"servo{index}", target=f"hinge{index}", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    servo.set_to_position(kp=g.SERVO_KP, kv=g.SERVO_KV)
    servo.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    servo.ctrlrange = [-g.HINGE_RANGE, g.HINGE_RANGE]
    servo.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE if builder.torque_limited else mujoco.mjtLimited.mjLIMITED_FALSE
    servo.forcerange = [-g.SERVO_EFFORT, g.SERVO_EFFORT]
    for sensor_type in (mujoco.mjtSensor.mjSENS_FRAMEPOS, mujoco.mjtSensor.mjSENS_FRAMEQUAT):
        spec.add_sensor(type=sensor_type, objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=f"hinge{index}")
    child = module.children.get("attachment")
    if child is not None:
        child_pos = np.array([g.HINGE_CHILD_ATTACHMENT - local, 0.0, 0.0])
        _add_module(builder, moved, child, (child_pos, _IDENTITY))


def _add_scene(spec: mujoco.MjSpec) -> None:
    """Floor with a grid (so motion shows on video), a light, and a visible sky."""
    spec.add_texture(
        name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
        rgb1=[0.22, 0.25, 0.3], rgb2=[0.3, 0.33, 0.38], mark=mujoco.mjtMark.mjMARK_EDGE,
        markrgb=[0.8, 0.8, 0.8], width=300, height=300,
    )
    # texuniform: repeats per metre, so the checks are 0.25 m and centimetres of motion show.
    grid = spec.add_material(name="grid", texrepeat=[2, 2], texuniform=True, reflectance=0.1)
    grid.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = "grid"
    spec.worldbody.add_geom(
        name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[20.0, 20.0, 0.05], material="grid",
    )
    spec.worldbody.add_light(
        name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=[0, 0, 5], dir=[0.3, 0.3, -1.0],
        diffuse=[0.6, 0.6, 0.6], ambient=[0.3, 0.3, 0.3], castshadow=False,
    )


def _add_box(body, size, mass, pos, quat, colour, name) -> None:
    body.add_geom(
        name=name, type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in size], mass=mass,
        pos=list(pos), quat=list(quat), rgba=_COLOURS[colour], friction=[g.HINGE_FRICTION, 0.005, 0.0001],
    )


def _lowest_point(model: mujoco.MjModel, data: mujoco.MjData) -> float:
    """Lowest z of any box corner of the robot (the floor is geom 0)."""
    signs = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], float)
    lowest = np.inf
    for geom in range(model.ngeom):
        if model.geom_type[geom] != mujoco.mjtGeom.mjGEOM_BOX:
            continue
        corners = (portable.contract("ck,jk->cj", signs * model.geom_size[geom], data.geom_xmat[geom].reshape(3, 3))
                   + data.geom_xpos[geom])
        lowest = min(lowest, corners[:, 2].min())
    return float(lowest)


_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


def _attachment(pos: np.ndarray, quat: np.ndarray, face: str):
    return pos, _mul(quat, _quat_about((0.0, 0.0, 1.0), FACE_YAW_DEG[face]))


def _quat_about(axis, degrees: float) -> np.ndarray:
    """Unit quaternion (w, x, y, z); right angles come out exact so layouts stay on the grid."""
    half = np.deg2rad(degrees) / 2
    cos, sin = float(portable.cos(half)), float(portable.sin(half))
    cos, sin = (round(v) if abs(v - round(v)) < 1e-12 else v for v in (cos, sin))
    return np.array([cos, *(sin * np.asarray(axis, float))])


def _mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(4)
    mujoco.mju_mulQuat(out, np.asarray(a, float), np.asarray(b, float))
    return out


def _rotate(quat: np.ndarray, vector) -> np.ndarray:
    out = np.empty(3)
    mujoco.mju_rotVecQuat(out, np.asarray(vector, float), np.asarray(quat, float))
    return out
