"""Random Revolve2 v1 bodies shaped like the 22 standard ones, for training and testing on many.

Body ``i`` of seed ``S`` is named ``gen-S-NNNN`` and drawn from ``numpy.random.default_rng([S,
i])`` alone, so it depends neither on how many bodies are asked for nor on the others: the first
k of ``generate_bodies(N, S)`` are ``generate_bodies(k, S)``. A draw picks a size (modules, the
core included) uniformly between the limits, puts 1 to 4 modules on the core, then adds one
module at a time on a free face until the body has that size or no face is free; a draw with
too few modules or a hinge count outside the limits is thrown away and redrawn from the same
generator. The numbers below make the generated bodies resemble the standard ones in hinges,
bricks, depth and branching (docs/generated-bodies.md compares them).

Like every standard body, a generated body is flat: bricks lie level (a brick on a hinge whose
axis is vertical is turned back by -90°), so every module rests on the ground. A hinge's axis is
vertical (it swings what hangs on it sideways) or horizontal (it lifts it) with even odds, as in
the standard bodies. A module goes on a face only if its grid cell is free (``body_from_tree``'s
rule) and its ground plan keeps clear of every module but its parent: modules are not one grid
cell long (a hinge is 84 mm, a brick 63 mm, the core 89 mm), so a free cell alone would let a
curled limb press into the core, and a robot pressing on itself at rest does not rest.
"""

from __future__ import annotations

import functools

import json
from pathlib import Path

import numpy as np

from decloco import portable
from decloco.atomic import atomic_write_text
from decloco.bodies import geometry as g
from decloco.bodies.tree import FACE_YAW_DEG, FACES, Body, Module, body_from_tree
from decloco.errors import UserError

MAX_COUNT = 10_000  # four digits in the file names
MAX_MODULES = 128
STANDARD_MIN_MODULES = 12  # the smallest standard body, and the default lower size limit
DRAWS_PER_BODY = 1_000  # rejection-sampling attempts before the limits are called too tight

# Frequencies counted in the 22 standard bodies (studies/generated_bodies.py prints them).
CORE_CHILD_COUNTS = (0.41, 0.32, 0.18, 0.09)  # P(1, 2, 3, 4 modules on the core)
CORE_BRICK = 0.07  # P(a module on the core is a brick)
HINGE_CHILD_BRICK = 0.61  # P(a module on a hinge is a brick)
BRICK_CHILD_BRICK = 0.24  # P(a module on a brick is a brick)
VERTICAL_AXIS = 0.5  # P(a hinge's axis is vertical)
# Which free face gets the next module: weight FACE_WEIGHT_HINGE for a hinge's face (1 for a
# brick's), times exp(DEPTH_PULL * depth), which grows the long limbs of the standard bodies.
FACE_WEIGHT_HINGE = 2.0
DEPTH_PULL = 0.45
CLEARANCE = 0.001  # metres between the sides of modules that are not attached to each other

_STEP = {0: (1, 0), 90: (0, 1), 180: (-1, 0), 270: (0, -1)}  # heading (degrees) -> grid step


def generate_bodies(count: int, seed: int, *, min_hinges: int = 4, max_hinges: int = 12,
                    max_modules: int = 20, min_modules: int | None = None) -> list[Body]:
    """``count`` random bodies named ``gen-SEED-0000``...; a pure function of its arguments.

    Every body has ``min_hinges`` to ``max_hinges`` hinges and ``min_modules`` (default 12, or
    ``max_modules`` if that is smaller) to ``max_modules`` modules, the core included. UserError
    (one line naming the option) for limits out of range or too tight to meet.
    """
    min_modules = _default_min_modules(max_modules) if min_modules is None else min_modules
    check_limits(count, seed, min_hinges=min_hinges, max_hinges=max_hinges, min_modules=min_modules,
                 max_modules=max_modules)
    return list(_drawn(count, seed, min_hinges, max_hinges, min_modules, max_modules))


@functools.lru_cache(maxsize=16)
def _drawn(count: int, seed: int, min_hinges: int, max_hinges: int, min_modules: int,
           max_modules: int) -> tuple[Body, ...]:
    """The bodies of one call, drawn once per process: a report names the same generated set in
    many evaluations (bodies are frozen, and drawing them is most of naming them)."""
    return tuple(_draw(seed, index, min_hinges=min_hinges, max_hinges=max_hinges, min_modules=min_modules,
                       max_modules=max_modules) for index in range(count))


def generated_body(seed: int, index: int) -> Body:
    """Body ``index`` of ``seed`` (``gen-SEED-INDEX``), as ``generate_bodies(index + 1, seed)`` ends."""
    check_limits(index + 1, seed, min_hinges=4, max_hinges=12, min_modules=_default_min_modules(20), max_modules=20)
    return _draw(seed, index, min_hinges=4, max_hinges=12, min_modules=_default_min_modules(20), max_modules=20)


def _default_min_modules(max_modules: int) -> int:
    """The fewest modules when not given: as many as the smallest standard body, within the max."""
    return min(STANDARD_MIN_MODULES, max_modules)


def check_limits(count: int, seed: int, *, min_hinges: int, max_hinges: int, min_modules: int,
                 max_modules: int) -> None:
    """Refuse limits that make no sense or that no body can meet, with one line naming the option."""
    if not 1 <= count <= MAX_COUNT:
        raise UserError(f"--count must be between 1 and {MAX_COUNT}, got {count}")
    if seed < 0:
        raise UserError(f"--seed must be at least 0, got {seed}")
    if min_hinges < 1:
        raise UserError(f"--min-hinges must be at least 1 (a body needs a hinge to control), got {min_hinges}")
    if max_hinges < min_hinges:
        raise UserError(f"--max-hinges ({max_hinges}) must be at least --min-hinges ({min_hinges})")
    if max_modules > MAX_MODULES:
        raise UserError(f"--max-modules must be at most {MAX_MODULES}, got {max_modules}")
    if max_modules < min_hinges + 1:
        raise UserError(
            f"--max-modules ({max_modules}) must leave room for the core and --min-hinges ({min_hinges}) hinges: "
            f"at least {min_hinges + 1}"
        )
    if not 2 <= min_modules <= max_modules:
        raise UserError(f"--min-modules must be between 2 and --max-modules ({max_modules}), got {min_modules}")


def _draw(seed: int, index: int, *, min_hinges: int, max_hinges: int, min_modules: int,
          max_modules: int) -> Body:
    """Body ``index`` of ``seed``: the first draw of its own generator that meets the limits."""
    rng = np.random.default_rng([seed, index])
    for _ in range(DRAWS_PER_BODY):
        size = int(rng.integers(min_modules, max_modules + 1))
        tree, modules, hinges = _grow(rng, size)
        if modules >= min_modules and min_hinges <= hinges <= max_hinges:
            return body_from_tree(body_name(seed, index), tree, where=body_name(seed, index))
    raise UserError(
        f"no body with {min_hinges} to {max_hinges} hinges and {min_modules} to {max_modules} modules in "
        f"{DRAWS_PER_BODY} draws (body {index} of seed {seed}): too tight, widen the hinge or module limits"
    )


def body_name(seed: int, index: int) -> str:
    """The name, and file stem, of body ``index`` of ``seed``."""
    return f"gen-{seed}-{index:04d}"


def body_depth(body: Body) -> int:
    """Modules on the longest path from the core (the core alone has depth 0)."""
    return max(len(path) for path, _ in body.modules())


def vertical_hinge_share(body: Body) -> float:
    """Share of a flat body's hinges whose axis is vertical at rest (they swing what hangs on them sideways)."""
    vertical = 0

    def visit(module: Module, roll: float) -> None:
        nonlocal vertical
        for child in module.children.values():
            child_roll = (roll + child.rotation_deg) % 180.0
            vertical += child.type == "hinge" and child_roll == 90.0
            visit(child, child_roll)

    visit(body.root, 0.0)
    return vertical / body.num_hinges


def body_file_text(body: Body) -> str:
    """``body`` as a body file (the format of docs/bodies.md) with its name and counts; it loads back equal."""
    document = {"name": body.name, "hinges": body.num_hinges, "bricks": body.num_bricks,
                "tree": _module_dict(body.root)}
    return json.dumps(document, indent=1) + "\n"


def _module_dict(module: Module) -> dict:
    data: dict = {"type": module.type}
    if module.rotation_deg:
        data["rotation_deg"] = int(module.rotation_deg)
    if module.children:
        data["children"] = {face: _module_dict(child) for face, child in module.children.items()}
    return data


def write_body_files(bodies: list[Body], out: str | Path) -> list[Path]:
    """Write each body to ``out/NAME.json``, all or none; the paths written (or already identical).

    A folder of body files is a body set, so ``out`` must hold no other body files (.json or
    .toml) and no different file of the same name; UserError (one line) otherwise, before any
    file is written. Rerunning the same generation into the same folder changes nothing.
    """
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out}: not a folder")
    texts = {out / f"{body.name}.json": body_file_text(body) for body in bodies}
    if out.is_dir():
        strangers = sorted(
            path.name for path in out.iterdir()
            if path.suffix.lower() in (".json", ".toml") and path not in texts
        )
        if strangers:
            raise UserError(
                f"--out {out}: already holds {len(strangers)} other body file(s) (e.g. {strangers[0]}); "
                "a folder of body files is one body set, so give an empty or new folder"
            )
        for path, text in texts.items():
            if path.exists() and _read(path) != text:
                raise UserError(f"--out {out}: {path.name} exists and differs; remove it or give another folder")
    created: list[Path] = []
    try:
        for path, text in texts.items():
            if not path.exists():
                atomic_write_text(path, text)
                created.append(path)
    except OSError as error:
        for path in created:
            path.unlink(missing_ok=True)
        raise UserError(f"--out {out}: cannot write the body files ({error.strerror or error})") from None
    return list(texts)


def _read(path: Path) -> str | None:
    try:
        return path.read_text()
    except (OSError, UnicodeDecodeError):
        return None


def _grow(rng: np.random.Generator, size: int) -> tuple[dict, int, int]:
    """One draw of the growth process: a body-file tree of up to ``size`` modules, its modules and hinges."""
    root: dict = {"type": "core"}
    core = _Placed(root, (0, 0), 0, 0, 0, (0.0, 0.0))
    placed = [core]
    occupied = {(0, 0)}
    hinges = 0
    faces: list[tuple[_Placed, str]] = []  # faces of placed modules that may take one more

    def attach(parent: _Placed, face: str, kind: str) -> None:
        nonlocal hinges
        direction = (parent.heading + int(FACE_YAW_DEG[face])) % 360
        step = _STEP[direction]
        cell = (parent.cell[0] + step[0], parent.cell[1] + step[1])
        reach = parent.half_width if face in ("left", "right") else parent.half_length
        half_length = _HALF_LENGTH[kind]
        centre = (parent.centre[0] + step[0] * (reach + half_length), parent.centre[1] + step[1] * (reach + half_length))
        child = _Placed({"type": kind}, cell, direction, 0, parent.depth + 1, centre)
        if any(_overlap(child, other) for other in placed if other is not parent):
            return  # it would not fit, physically, beside what is there: this face stays empty
        if kind == "hinge":
            hinges += 1
            child.roll = 90 if rng.random() < VERTICAL_AXIS else 0
        if child.roll != parent.roll:
            child.module["rotation_deg"] = child.roll - parent.roll
        parent.module.setdefault("children", {})[face] = child.module
        placed.append(child)
        occupied.add(cell)
        faces.extend((child, own) for own in FACES[kind])

    count = min(1 + rng.choice(4, p=CORE_CHILD_COUNTS), size - 1)
    for face in rng.choice(FACES["core"], size=count, replace=False):
        attach(core, str(face), "brick" if rng.random() < CORE_BRICK else "hinge")
    while len(placed) < size:
        faces[:] = [(module, face) for module, face in faces if _is_free(module, face, occupied)]
        if not faces:
            break
        weights = np.array([
            (FACE_WEIGHT_HINGE if module.module["type"] == "hinge" else 1.0) * float(portable.exp(DEPTH_PULL * module.depth))
            for module, _ in faces
        ])
        parent, face = faces.pop(rng.choice(len(faces), p=weights / weights.sum()))
        brick_share = HINGE_CHILD_BRICK if parent.module["type"] == "hinge" else BRICK_CHILD_BRICK
        attach(parent, face, "brick" if rng.random() < brick_share else "hinge")
    return root, len(placed), hinges


# Half the length (along its heading, from the face it hangs on to its far face) and half the
# width of each module type on the ground, in metres: a hinge's widest box either way up.
_HALF_LENGTH = {"core": g.CORE_SIZE[0] / 2, "brick": g.BRICK_SIZE[0] / 2, "hinge": g.HINGE_CHILD_ATTACHMENT / 2}
_HALF_WIDTH = {
    "core": g.CORE_SIZE[1] / 2,
    "brick": g.BRICK_SIZE[1] / 2,
    "hinge": max(max(size[1:]) for size in (g.HINGE_FRAME_SIZE, g.HINGE_SERVO1_SIZE, g.HINGE_SERVO2_SIZE)) / 2,
}


class _Placed:
    """A module placed during growth: its body-file dict, grid cell, heading, roll and footprint."""

    def __init__(self, module: dict, cell: tuple[int, int], heading: int, roll: int, depth: int,
                 centre: tuple[float, float]):
        self.module, self.cell, self.heading, self.roll, self.depth, self.centre = (
            module, cell, heading, roll, depth, centre)
        self.half_length = _HALF_LENGTH[module["type"]]
        self.half_width = _HALF_WIDTH[module["type"]]

    def extent(self) -> tuple[float, float]:
        """Half sizes along x and y of the ground plan (headings are multiples of 90°)."""
        if self.heading in (0, 180):
            return self.half_length, self.half_width
        return self.half_width, self.half_length


def _overlap(a: _Placed, b: _Placed) -> bool:
    """Whether two modules' ground plans overlap or come closer than CLEARANCE side by side.

    Corners may meet (bricks on the front and a side of a brick do); sides may not touch, or
    MuJoCo would see the robot press on itself at rest.
    """
    (ax, ay), (bx, by) = a.extent(), b.extent()
    overlap_x = ax + bx - abs(a.centre[0] - b.centre[0])  # > 0 overlap, 0 touching, < 0 a gap
    overlap_y = ay + by - abs(a.centre[1] - b.centre[1])
    return min(overlap_x, overlap_y) > -CLEARANCE and max(overlap_x, overlap_y) > CLEARANCE


def _is_free(module: _Placed, face: str, occupied: set[tuple[int, int]]) -> bool:
    """Whether a face still has nothing on it and its neighbouring grid cell is empty."""
    if face in module.module.get("children", {}):
        return False
    step = _STEP[(module.heading + int(FACE_YAW_DEG[face])) % 360]
    return (module.cell[0] + step[0], module.cell[1] + step[1]) not in occupied
