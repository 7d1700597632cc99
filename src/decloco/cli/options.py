"""Option types and options shared by the commands, so each check is written once.

A value click cannot parse (``--popsize abc``) is a usage error (exit 2); a number outside its
range is a ``UserError`` (exit 1) naming the flag, like every other bad setting.
"""

from __future__ import annotations

import dataclasses
import math

import click

from decloco.errors import UserError
from decloco.limits import MAX_SECONDS, MAX_THREADS, check_episode
from decloco.simulation import SimulationConfig


def _flag(param: click.Parameter | None) -> str:
    return max(param.opts, key=len) if param is not None and param.opts else "the value"


class ControllerChoice(click.Choice):
    """The registered controller kinds, read from the registry each time they are needed, so a
    kind registered at run time (``decloco.controllers.register``) is a valid ``--controller``."""

    def __init__(self) -> None:
        super().__init__(())

    @property
    def choices(self):
        from decloco.controllers import controller_names

        return controller_names()

    @choices.setter
    def choices(self, value) -> None:
        pass  # click.Choice's constructor sets it; the registry is the one source


class IntRange(click.IntRange):
    """click.IntRange whose out-of-range answer is one UserError line: '--repeats must be at least 1, got 0'."""

    def convert(self, value, param, ctx):
        number = click.INT.convert(value, param, ctx)
        if self.min is not None and number < self.min:
            raise UserError(f"{_flag(param)} must be at least {self.min}, got {number}")
        if self.max is not None and number > self.max:
            raise UserError(f"{_flag(param)} must be at most {self.max}, got {number}")
        return number


class FloatRange(click.FloatRange):
    """click.FloatRange that also refuses nan and infinity, with one UserError line naming the flag."""

    def convert(self, value, param, ctx):
        number = click.FLOAT.convert(value, param, ctx)
        low = "" if self.min is None else (f" > {self.min:g}" if self.min_open else f" >= {self.min:g}")
        high = "" if self.max is None else f" <= {self.max:g}"
        below = self.min is not None and (number < self.min or (self.min_open and number == self.min))
        above = self.max is not None and number > self.max
        if not math.isfinite(number) or below or above:
            raise UserError(f"{_flag(param)} must be a finite number{low}{' and' if low and high else ''}{high}, "
                            f"got {value}")
        return number


SECONDS = FloatRange(min=0.0, min_open=True, max=MAX_SECONDS)
SEED = IntRange(min=0, max=2**63 - 1)
THREADS = IntRange(min=0, max=MAX_THREADS)


def threads_option(default: int | None = None):
    """``--threads N``: 0 (or not given, unless a default is) means every core of this machine."""
    shown = "every core" if default is None else str(default)
    return click.option("--threads", type=THREADS, default=default,
                        help=f"Simulation threads (0: every core; default: {shown}).")


def every_core_if_zero(threads: int | None) -> int | None:
    """None (every core, the engine's default) for 0; the count otherwise."""
    return None if threads == 0 else threads


def with_seconds(simulation: SimulationConfig, seconds: float | None) -> SimulationConfig:
    """``simulation`` with the episode length ``--seconds`` (if given), checked against its control period."""
    if seconds is None:
        return simulation
    check_episode(seconds, simulation.control_period, "--seconds", timestep=simulation.timestep)
    return dataclasses.replace(simulation, seconds=seconds)


def backend_options(function):
    """``--backend mujoco|warp`` and ``--warp-device cuda|cpu``: where the episodes run."""
    from decloco.simulation.engine import WARP_DEVICES
    from decloco.simulation.factory import BACKENDS

    function = click.option("--warp-device", type=click.Choice(WARP_DEVICES), default=None,
                            help="With --backend warp: cuda (the first GPU, default) or cpu (Warp's CPU device).")(function)
    return click.option("--backend", type=click.Choice(BACKENDS), default=None,
                        help="Simulation backend: mujoco (the C engine, default) or warp (MuJoCo Warp).")(function)


def with_backend(simulation: SimulationConfig, backend: str | None, warp_device: str | None) -> SimulationConfig:
    """``simulation`` run on ``--backend`` / ``--warp-device`` where given."""
    changes = {key: value for key, value in (("backend", backend), ("warp_device", warp_device)) if value is not None}
    return dataclasses.replace(simulation, **changes) if changes else simulation
