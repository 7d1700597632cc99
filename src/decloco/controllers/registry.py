"""The table of controllers: one entry per name drives the CLI choice, config checks and params files.

To add a controller, write its class (a ``Controller`` subclass, see ``networks.py``) and add
one ``ControllerKind`` to ``CONTROLLERS`` (or, from your own code, ``register`` it): ``decloco
train --controller NAME``, ``[run] controller``, params files, figure colours, the study's
ablation claims and both engines (the Warp engine runs a kind on its device when the class
says ``on_device``) all read this table and nothing else.
"""

from __future__ import annotations

from dataclasses import dataclass

from decloco.controllers.networks import CPG, MLP4, SCN, Controller, CPGExact, GlobalSCN, WaveSCN
from decloco.controllers.steer import SteerSCN
from decloco.controllers.urma import UrmaWave
from decloco.errors import UserError


@dataclass(frozen=True)
class ControllerKind:
    """A named controller: its class, neighbour rule, default sizes, and how reports show it.

    colour: its colour in figures, one of the Okabe–Ito colour-blind-safe palette (a figure with
    several series of one kind draws the later ones in shades of it). fixed_neighbours: the neighbour count the kind always has
    (SCN-0: 0), or None when it is a setting with at least ``min_neighbours``. ablates: what the
    kind leaves out of DecLoco, for the study's claims ("neighbours", "sinusoids"); adds: what
    it gives DecLoco beyond the paper (the controllers table in docs/controllers.md); both "" for DecLoco itself.
    """

    name: str
    colour: str
    build: type[Controller]
    fixed_neighbours: int | None = None
    min_neighbours: int = 1
    default_neighbours: int = 4
    ablates: str = ""
    adds: str = ""

    def neighbours(self, requested: int | None) -> int:
        """The neighbour count for a request (None: the default); UserError if the kind forbids it."""
        if self.fixed_neighbours is not None:
            if requested not in (None, self.fixed_neighbours):
                raise UserError(f"{self.name} uses {'no' if self.fixed_neighbours == 0 else self.fixed_neighbours} "
                                f"neighbours, got neighbours = {requested}")
            return self.fixed_neighbours
        if requested is None:
            return self.default_neighbours
        if isinstance(requested, int) and not isinstance(requested, bool) and requested < self.min_neighbours:
            without = next((kind.name for kind in CONTROLLERS.values() if kind.fixed_neighbours == 0), None)
            hint = f" (use {without} for none)" if without else ""
            raise UserError(f"{self.name} needs at least {self.min_neighbours} neighbour{'s' * (self.min_neighbours > 1)}{hint}")
        return requested


CONTROLLERS: dict[str, ControllerKind] = {
    kind.name: kind
    for kind in (
        ControllerKind("decloco", "#0072B2", SCN),
        ControllerKind("scn0", "#009E73", SCN, fixed_neighbours=0, ablates="neighbours"),
        ControllerKind("mlp4", "#D55E00", MLP4, ablates="sinusoids"),
        ControllerKind("cpg", "#CC79A7", CPG, fixed_neighbours=0, adds="Revolve2's CPG network, weights from grid positions"),
        ControllerKind("cpg-exact", "#882255", CPGExact, fixed_neighbours=0,
                       adds="Revolve2's CPG as Revolve2 runs it: sine-bounded weights, dt the real control period"),
        ControllerKind("wave", "#E69F00", WaveSCN, adds="a travelling wave: phase and amplitude from rest position"),
        ControllerKind("steer", "#56B4E9", SteerSCN, adds="the wave, its amplitude tilted across the body by the heading"),
        ControllerKind("global", "#000000", GlobalSCN, adds="poses in the heading frame, the core's velocity and heading"),
        ControllerKind("urma", "#332288", UrmaWave,
                       adds="the wave on URMA's hinge descriptions (core frame, over the body's size), the core's body-frame state"),
    )
}


def controller_names() -> tuple[str, ...]:
    """Every registered kind's name, in registry order (the CLI's choice reads this when it runs)."""
    return tuple(CONTROLLERS)


def register(kind: ControllerKind) -> None:
    """Add a kind at run time (a plug-in or a test): everything that reads the registry sees it."""
    if kind.name in CONTROLLERS:
        raise ValueError(f"a controller kind {kind.name!r} is registered already")
    CONTROLLERS[kind.name] = kind


def unregister(name: str) -> None:
    CONTROLLERS.pop(name)


def controller_kind(name: str) -> ControllerKind:
    if name not in CONTROLLERS:
        raise UserError(f"unknown controller {name!r} (known: {', '.join(controller_names())})")
    return CONTROLLERS[name]


def make_controller(name: str, *, neighbours: int | None = None, sinusoids: int = 16, hidden: int = 16) -> Controller:
    """The controller called ``name`` with these sizes, checked against its kind's rules."""
    kind = controller_kind(name)
    if neighbours is not None and (isinstance(neighbours, bool) or not isinstance(neighbours, int) or neighbours < 0):
        raise UserError(f"neighbours must be a non-negative whole number, got {neighbours!r}")
    neighbours = kind.neighbours(neighbours)
    for label, value in (("sinusoids", sinusoids), ("hidden", hidden)):
        if isinstance(value, bool) or not isinstance(value, int) or value < 0:
            raise UserError(f"{label} must be a non-negative whole number, got {value!r}")
    return kind.build(name=name, neighbours=neighbours, sinusoids=sinusoids, hidden=hidden)
