"""How close are generated bodies to the 22 standard ones? Writes docs/generated-bodies.md and its figures.

    MUJOCO_GL=egl .venv/bin/python studies/generated_bodies.py [--count 200] [--seed 0] [--docs docs]

Generates ``--count`` bodies of ``--seed`` with the default limits (exactly what ``decloco
bodies generate`` writes), measures hinges, bricks, depth, mass, modules and the share of hinges
with a vertical axis on them and on the standard bodies, counts how modules are attached in
both sets (the numbers the generator's growth process is built from), and renders a few
generated bodies at rest. Deterministic: the same files every time.
"""

from __future__ import annotations

import argparse
import io
import math
from collections import Counter
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from PIL import Image  # noqa: E402

from decloco.atomic import atomic_write_bytes, atomic_write_text  # noqa: E402
from decloco.bodies import Body, build_model, build_spec, generate_bodies, standard_body, standard_names  # noqa: E402
from decloco.bodies import generator  # noqa: E402
from decloco.bodies.generator import body_depth, vertical_hinge_share  # noqa: E402
from decloco.controllers import make_controller  # noqa: E402
from decloco.reporting.video import FrameRenderer  # noqa: E402
from decloco.simulation import Engine, SimulationConfig  # noqa: E402

MEASURES = {
    "hinges": lambda body: body.num_hinges,
    "bricks": lambda body: body.num_bricks,
    "depth": body_depth,
    "mass (kg)": lambda body: body.mass,
    "modules": lambda body: len(body.modules()),
    "vertical-axis share": vertical_hinge_share,
}
QUANTILES = (0, 10, 25, 50, 75, 90, 100)
GALLERY = 8  # bodies rendered
FRAME = (300, 225)  # pixels per rendered body


def quantile_table(standard: list[Body], generated: list[Body]) -> str:
    header = "| measure | set | " + " | ".join("min" if q == 0 else "max" if q == 100 else f"{q} %" for q in QUANTILES)
    lines = [header + " | mean |", "|" + "---|" * (len(QUANTILES) + 3)]
    for name, measure in MEASURES.items():
        for label, bodies in (("standard", standard), ("generated", generated)):
            values = np.array([measure(body) for body in bodies], dtype=float)
            digits = 2 if name in ("mass (kg)", "vertical-axis share") else 1
            cells = [f"{np.percentile(values, q):.{digits}f}" for q in QUANTILES] + [f"{values.mean():.{digits}f}"]
            lines.append(f"| {name if label == 'standard' else ''} | {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def attachment_counts(bodies: list[Body]) -> dict[str, str]:
    """How modules hang on each other: the frequencies the generator is built from."""
    core_children = Counter(len(body.root.children) for body in bodies)
    brick_children: Counter = Counter()
    on_type: dict[str, Counter] = {kind: Counter() for kind in ("core", "hinge", "brick")}
    hinge_leaves = hinges = 0
    for body in bodies:
        for _, module in body.modules():
            for child in module.children.values():
                on_type[module.type][child.type] += 1
            if module.type == "brick":
                brick_children[len(module.children)] += 1
            if module.type == "hinge":
                hinges += 1
                hinge_leaves += not module.children

    def shares(counter: Counter, keys) -> str:
        total = sum(counter.values())
        return " / ".join(f"{counter[key] / total:.2f}" for key in keys)

    return {
        "modules on the core (1 / 2 / 3 / 4)": shares(core_children, (1, 2, 3, 4)),
        "modules on a brick (0 / 1 / 2 / 3)": shares(brick_children, (0, 1, 2, 3)),
        "bricks among the modules on the core": shares(on_type["core"], ("brick",)),
        "bricks among the modules on a hinge": shares(on_type["hinge"], ("brick",)),
        "bricks among the modules on a brick": shares(on_type["brick"], ("brick",)),
        "hinges with nothing on them": f"{hinge_leaves / hinges:.2f}",
    }


def histogram_figure(standard: list[Body], generated: list[Body], path: Path) -> None:
    names = ("hinges", "bricks", "depth", "mass (kg)", "vertical-axis share")
    figure, axes = plt.subplots(1, len(names), figsize=(12, 2.6))
    for axis, name in zip(axes, names):
        ours = np.array([MEASURES[name](body) for body in generated], dtype=float)
        theirs = np.array([MEASURES[name](body) for body in standard], dtype=float)
        low, high = min(ours.min(), theirs.min()), max(ours.max(), theirs.max())
        if name in ("hinges", "bricks", "depth"):
            bins = np.arange(low - 0.5, high + 1.5)
        else:
            bins = np.linspace(low, high, 12)
        axis.hist(ours, bins=bins, density=True, alpha=0.55, label=f"generated ({len(generated)})")
        axis.hist(theirs, bins=bins, density=True, histtype="step", linewidth=2, color="black",
                  label=f"standard ({len(standard)})")
        axis.set_xlabel(name)
        axis.set_yticks([])
    axes[0].legend(fontsize=7, loc="upper left")
    figure.tight_layout()
    _save_png(figure, path)


def gallery_figure(bodies: list[Body], path: Path) -> None:
    """Each body at rest, seen from above at 60° from a camera that fits it in the frame."""
    columns = 4
    rows = math.ceil(len(bodies) / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(columns * 2.6, rows * 2.15))
    for axis, body in zip(axes.flat, bodies):
        axis.imshow(_render(body))
        axis.set_title(f"{body.name}: {body.num_hinges} hinges, {body.num_bricks} bricks", fontsize=7)
    for axis in axes.flat:
        axis.axis("off")
    figure.tight_layout(pad=0.3)
    _save_png(figure, path, colours=128)


def _render(body: Body) -> np.ndarray:
    """The body at rest from its ``track`` camera, moved to look down at 60° on the middle of it."""
    spec = build_spec(body)
    probe = spec.compile()
    data = mujoco.MjData(probe)
    mujoco.mj_forward(probe, data)
    robot = data.geom_xpos[probe.geom_bodyid > 0]
    low, high = robot.min(axis=0), robot.max(axis=0)
    span = float(np.max(high[:2] - low[:2])) + 0.15
    distance = span / (2 * math.tan(math.radians(probe.vis.global_.fovy / 2)))
    elevation = math.radians(60)
    middle = (low + high) / 2 - data.xpos[probe.body("core").id]
    middle[2] = 0.0
    camera = spec.camera("track")
    camera.pos = middle + distance * np.array([0.0, -math.cos(elevation), math.sin(elevation)])
    camera.alt.xyaxes = [1.0, 0.0, 0.0, 0.0, math.sin(elevation), math.cos(elevation)]
    model = spec.compile()
    with FrameRenderer(model, *FRAME) as renderer:
        return renderer.render(model.qpos0)


def rest_check(bodies: list[Body], seconds: float = 2.0) -> dict[str, float]:
    """Every body built, checked for modules touching at rest, and held at zero targets."""
    robots = [build_model(body) for body in bodies]
    touching = 0
    for robot in robots:
        model = robot.model
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        touching += any(model.geom_bodyid[c.geom1] and model.geom_bodyid[c.geom2] for c in data.contact[:data.ncon])
    controller = make_controller("decloco")
    with Engine(robots, config=SimulationConfig(seconds=seconds)) as engine:
        results = engine.run(controller, np.zeros((1, controller.num_params)), record_states=True)
    return {
        "built": len(robots),
        "touching": touching,
        "diverged": sum(bool(episodes.diverged.any()) for episodes in results),
        "height_mm": 1000 * max(float(np.ptp(episodes.states[0, :, 3])) for episodes in results),
        "dx_mm": 1000 * max(abs(float(episodes.displacement_x[0])) for episodes in results),
    }


def _save_png(figure, path: Path, colours: int | None = None) -> None:
    """PNG through a palette of ``colours`` (renders compress poorly in full colour)."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=80)
    plt.close(figure)
    if colours is not None:
        image = Image.open(io.BytesIO(buffer.getvalue())).convert("RGB").quantize(colours)
        buffer = io.BytesIO()
        image.save(buffer, format="png", optimize=True)
    atomic_write_bytes(path, buffer.getvalue())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--count", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--docs", type=Path, default=Path("docs"))
    args = parser.parse_args()

    standard = [standard_body(name) for name in standard_names()]
    generated = generate_bodies(args.count, args.seed)
    histogram_figure(standard, generated, args.docs / "generated-bodies-histograms.png")
    gallery_figure(generated[:GALLERY], args.docs / "generated-bodies-gallery.png")
    ours, theirs = attachment_counts(generated), attachment_counts(standard)
    counts = "\n".join(f"| {key} | {theirs[key]} | {ours[key]} |" for key in theirs)
    rest = {label: rest_check(bodies) for label, bodies in (("standard", standard), ("generated", generated))}
    rests = "\n".join(
        f"| {label} | {r['built']} | {r['touching']} | {r['diverged']} | {r['height_mm']:.2f} | {r['dx_mm']:.2f} |"
        for label, r in rest.items()
    )
    text = TEMPLATE.format(count=args.count, seed=args.seed, gallery=GALLERY, rests=rests,
                           quantiles=quantile_table(standard, generated), counts=counts,
                           face_weight=generator.FACE_WEIGHT_HINGE, depth_pull=generator.DEPTH_PULL,
                           clearance_mm=1000 * generator.CLEARANCE)
    atomic_write_text(args.docs / "generated-bodies.md", text)
    print(text)


TEMPLATE = """# Generated bodies against the standard ones

`decloco bodies generate --count N --seed S --out DIR` writes N random Revolve2 v1 bodies
(README, Bodies). This page compares {count} of them (seed {seed}, the default limits: 4 to 12
hinges, 12 to 20 modules with the core) with the 22 standard bodies. Written by
`studies/generated_bodies.py --count {count} --seed {seed}`; rerun it after changing the generator.

## How a body is grown

Body i of seed S is drawn from `numpy.random.default_rng([S, i])` alone, so it is the same
whatever the count. A draw picks a size uniformly between the module limits, puts 1 to 4
modules on the core, then adds one module at a time: it picks a free face, weighting a hinge's
face {face_weight:g} times a brick's and each face by exp({depth_pull:g} × its module's depth), so
limbs grow long as in the standard bodies, and hangs a brick or a hinge on it with the
frequencies counted in the standard bodies (table below). A hinge's axis is vertical or
horizontal with even odds; bricks are turned back level, so the body is flat like every
standard body. A module that would not fit beside those already placed (its grid cell taken,
or its ground plan within {clearance_mm:g} mm of another module's side) is not placed. A draw
outside the limits is redrawn from the same generator.

How modules hang on each other (shares over all modules of the set):

| attachment | standard | generated |
|---|---|---|
{counts}

## The distributions

Depth is the number of modules on the longest path from the core; the vertical-axis share is
the fraction of a body's hinges whose axis is vertical at rest (they swing what hangs on them
sideways; the others lift it). Mass follows from the counts (core 0.250 kg, brick 0.030 kg,
hinge 0.089 kg).

{quantiles}

![Histograms of hinges, bricks, depth, mass and vertical-axis share, generated against standard](generated-bodies-histograms.png)

The generated medians of hinges, bricks, depth and mass are close to the standard ones. What
differs: the module limit cuts the tail (no generated body has over 20 modules; salamander and
babyb have 25 and 21); a generated brick carries one module more often, and none less often,
than a standard one (the growth picks faces one at a time, it does not draw how many modules a
brick carries); and the vertical-axis share spreads wider, because the standard bodies were
designed, many with alike limbs (each of spider's legs is a vertical hip and a horizontal
knee), while the generator draws every axis on its own. Generated bodies are not symmetric.

## A few of them

The first {gallery} bodies of seed {seed} at rest (core yellow, bricks blue, hinge frames red,
servos grey):

![The first generated bodies of seed {seed}, rendered at rest](generated-bodies-gallery.png)

## At rest

Every body built into a MuJoCo model, checked for two of its modules touching at rest (the
robot would press on itself: a check on the grid cells alone let a curled limb into the core,
because a hinge is 84 mm long, a brick 63 mm and the core 89 mm), then held 2 s at zero targets:
the largest range of the core's height and the largest forward drift of the core over the set.

| set | bodies built | touching at rest | diverged | core height range (mm) | core drift (mm) |
|---|---|---|---|---|---|
{rests}

tests/test_generator.py checks the same on fewer bodies (no touching, and under 5 mm of height
range and drift over 1 s, as tests/test_bodies.py asks of the standard bodies), and that the
medians above stay close, so a change to the generator that drifts from the standard bodies
fails a test.
"""


if __name__ == "__main__":
    main()
