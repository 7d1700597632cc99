"""The module tree of a modular robot: core, bricks and active hinges, and the hinge order.

A body is a tree rooted at the core. Every module but the core hangs on one face of its parent
and is turned about that face's axis by ``rotation_deg``. Hinges are numbered in the canonical
order of docs/model.md (depth-first pre-order, faces in ``FACES`` order); every per-hinge array in
decloco uses that order.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import math

import numpy as np

from decloco.bodies import geometry
from decloco.errors import UserError

# Faces of each module type, in canonical visiting order.
FACES: dict[str, tuple[str, ...]] = {
    "core": ("front", "right", "back", "left"),
    "brick": ("front", "right", "left"),
    "hinge": ("attachment",),
}
MODULE_TYPES = tuple(FACES)
# Direction of each face: the attachment frame is the module frame turned by this about z
# (front and a hinge's attachment along +x, left +y, back -x, right -y).
FACE_YAW_DEG = {"front": 0.0, "left": 90.0, "back": 180.0, "right": -90.0, "attachment": 0.0}

Path = tuple[str, ...]
# The deepest module may hang this many modules below the core (the standard bodies: at most
# 6). MuJoCo runs out of its stack for chains of about 300, Python's parsers near 500.
MAX_DEPTH = 100


class BodyError(UserError):
    """A malformed body description; the message names the place in the file."""


@dataclass(frozen=True)
class Module:
    """One module and the modules attached to its faces (in canonical face order)."""

    type: str
    rotation_deg: float = 0.0
    children: dict[str, "Module"] = field(default_factory=dict)


@dataclass(frozen=True)
class Body:
    """A named robot body: its module tree and everything derived from it."""

    name: str
    root: Module

    def __repr__(self) -> str:  # the tree is ``root``: a notebook shows what ``decloco bodies`` lists
        return f"Body({self.name!r}: {self.num_hinges} hinges, {self.num_bricks} bricks)"

    @cached_property
    def hinge_paths(self) -> tuple[Path, ...]:
        """Face names from the core to each hinge, in canonical hinge order."""
        return tuple(path for path, module in self.modules() if module.type == "hinge")

    @property
    def num_hinges(self) -> int:
        return len(self.hinge_paths)

    @cached_property
    def num_bricks(self) -> int:
        return sum(module.type == "brick" for _, module in self.modules())

    @property
    def mass(self) -> float:
        """Total mass in kg."""
        return (
            geometry.CORE_MASS
            + self.num_bricks * geometry.BRICK_MASS
            + self.num_hinges * geometry.HINGE_MASS
        )

    def modules(self) -> list[tuple[Path, Module]]:
        """Every module with its path, in depth-first pre-order (the canonical order)."""
        found: list[tuple[Path, Module]] = []

        def visit(path: Path, module: Module) -> None:
            found.append((path, module))
            for face, child in module.children.items():
                visit(path + (face,), child)

        visit((), self.root)
        return found

    @cached_property
    def hinge_distances(self) -> np.ndarray:
        """(num_hinges x num_hinges) tree distance between hinges, counted in modules."""
        paths = self.hinge_paths
        distances = np.zeros((len(paths), len(paths)), dtype=np.int64)
        for i, a in enumerate(paths):
            for j, b in enumerate(paths):
                common = 0
                while common < min(len(a), len(b)) and a[common] == b[common]:
                    common += 1
                distances[i, j] = len(a) + len(b) - 2 * common
        return distances

    def hinge_neighbours(self, count: int) -> np.ndarray:
        """(num_hinges x count) indices of each hinge's nearest other hinges (docs/controllers.md).

        Nearest in tree distance; ties go to descendants first ("down before up"), then
        canonical order. With fewer than ``count`` other hinges the list repeats from the
        nearest; a body with a single hinge uses that hinge itself.
        """
        paths = self.hinge_paths
        neighbours = np.zeros((len(paths), count), dtype=np.int64)
        for j, own in enumerate(paths):
            others = [i for i in range(len(paths)) if i != j]
            if not others:
                neighbours[j] = j
                continue
            others.sort(
                key=lambda i: (
                    self.hinge_distances[j, i],
                    0 if paths[i][: len(own)] == own else 1,
                    i,
                )
            )
            neighbours[j] = [others[k % len(others)] for k in range(count)]
        return neighbours


def body_from_tree(name: str, tree: object, where: str = "tree") -> Body:
    """Build a Body from the reference file's tree shape, refusing anything malformed.

    ``where`` names the place in the file for error messages (e.g. ``body.json: tree``).
    """
    if not isinstance(tree, dict):
        raise BodyError(f"{where}: expected an object with \"type\": \"core\"")
    if tree.get("type") != "core":
        raise BodyError(f"{where}.type: the root module must be \"core\", got {tree.get('type')!r}")
    root = _module_from_dict(tree, where, is_root=True, depth=0)
    body = Body(name=name, root=root)
    if body.num_hinges == 0:
        raise BodyError(f"{where}: the body has no hinge, so there is nothing to control")
    _check_no_overlap(body, where)
    return body


def _module_from_dict(data: object, where: str, *, is_root: bool = False, depth: int) -> Module:
    if depth > MAX_DEPTH:
        file = where.rsplit(": tree", 1)[0]  # the full path to this module would be hundreds of faces long
        raise BodyError(f"{file}: the body is more than {MAX_DEPTH} modules deep from the core (at most "
                        f"{MAX_DEPTH}: MuJoCo cannot simulate much longer chains)")
    if not isinstance(data, dict):
        raise BodyError(f"{where}: expected a module object, got {type(data).__name__}")
    allowed_keys = {"type", "children"} | (set() if is_root else {"rotation_deg"})
    unknown = sorted(set(data) - allowed_keys)
    if unknown:
        raise BodyError(f"{where}: unknown key {unknown[0]!r} (allowed: {', '.join(sorted(allowed_keys))})")
    kind = data.get("type")
    if kind not in MODULE_TYPES:
        raise BodyError(f"{where}.type: unknown module type {kind!r} (known: brick, hinge, and core at the root)")
    if kind == "core" and not is_root:
        raise BodyError(f"{where}.type: a core can only be the root module")
    rotation = 0.0
    if not is_root:
        rotation = data.get("rotation_deg", 0.0)
        if isinstance(rotation, bool) or not isinstance(rotation, (int, float)) or not _finite(rotation):
            raise BodyError(f"{where}.rotation_deg: expected a number of degrees, got {rotation!r}")
        if float(rotation) % 90.0 != 0.0:
            raise BodyError(f"{where}.rotation_deg: must be a multiple of 90 degrees, got {rotation!r}")
    children_data = data.get("children", {})
    if not isinstance(children_data, dict):
        raise BodyError(f"{where}.children: expected an object mapping faces to modules")
    faces = FACES[kind]
    for face in children_data:
        if face not in faces:
            raise BodyError(f"{where}.children.{face}: a {kind} has no face {face!r} (faces: {', '.join(faces)})")
    children = {
        face: _module_from_dict(children_data[face], f"{where}.children.{face}", depth=depth + 1)
        for face in faces
        if face in children_data
    }
    return Module(type=kind, rotation_deg=float(rotation), children=children)


def _finite(number: int | float) -> bool:
    """True for a finite number, also for an integer too large for a float (which is not)."""
    try:
        return math.isfinite(number)
    except OverflowError:
        return False


MIRROR_SUFFIX = "-mirror"  # a body's left-right mirror is called NAME-mirror
_MIRRORED_FACES = {"left": "right", "right": "left"}


def mirrored(body: Body) -> Body:
    """``body`` reflected in its x-z plane (left and right swapped, y -> -y), called NAME-mirror:
    every left child hangs on the right face and the other way round, and every module's turn
    about its face's axis is reversed (a reflection turns a rotation by theta about x into one by
    -theta). Its rest layout is the original's with y negated, each hinge where its twin was."""

    def reflect(module: Module) -> Module:
        children = {_MIRRORED_FACES.get(face, face): reflect(child) for face, child in module.children.items()}
        ordered = {face: children[face] for face in FACES[module.type] if face in children}  # canonical order
        return Module(module.type, float(-module.rotation_deg % 360.0), ordered)

    twin = Body(body.name + MIRROR_SUFFIX, reflect(body.root))
    _check_no_overlap(twin, twin.name)  # a reflection never makes two modules meet; checked all the same
    return twin


def mirrored_path(path: Path) -> Path:
    """Where the module at ``path`` hangs in the mirror (left and right swapped)."""
    return tuple(_MIRRORED_FACES.get(face, face) for face in path)


def _check_no_overlap(body: Body, where: str) -> None:
    """Refuse two modules in one place: each module fills one cell of Revolve2's grid."""
    seen: dict[tuple[int, ...], Path] = {}
    for path, cell in grid_cells(body):
        if cell in seen:
            raise BodyError(
                f"{_describe(where, path)}: two modules in the same place (it overlaps {_describe(where, seen[cell])})"
            )
        seen[cell] = path


def grid_cells(body: Body) -> list[tuple[Path, tuple[int, int, int]]]:
    """Every module's integer grid cell (core at the origin, one cell per module)."""
    cells: list[tuple[Path, tuple[int, int, int]]] = []

    def visit(path: Path, module: Module, cell: np.ndarray, orientation: np.ndarray) -> None:
        cells.append((path, tuple(int(v) for v in cell)))
        for face, child in module.children.items():
            child_orientation = orientation @ _rot_z(FACE_YAW_DEG[face]) @ _rot_x(child.rotation_deg)
            visit(path + (face,), child, cell + orientation @ _rot_z(FACE_YAW_DEG[face]) @ np.array([1, 0, 0]), child_orientation)

    visit((), body.root, np.zeros(3, dtype=np.int64), np.eye(3, dtype=np.int64))
    return cells


def _rot_z(degrees: float) -> np.ndarray:
    c, s = _right_angle_cos_sin(degrees)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]], dtype=np.int64)


def _rot_x(degrees: float) -> np.ndarray:
    c, s = _right_angle_cos_sin(degrees)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=np.int64)


def _right_angle_cos_sin(degrees: float) -> tuple[int, int]:
    quarter = int(round(degrees / 90.0)) % 4
    return ((1, 0), (0, 1), (-1, 0), (0, -1))[quarter]


def _describe(where: str, path: Path) -> str:
    return where + "".join(f".children.{face}" for face in path)
