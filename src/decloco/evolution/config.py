"""A training run's settings: four TOML sections, checked whole before anything runs.

A preset (``src/decloco/presets/*.toml``: paper, demo, quick, smoke, study) holds every setting; a user's own
TOML file (``--config``) overrides it key by key within each section it names; command-line
flags override both. The result is checked once: an unknown section or key, a value of the
wrong type, an unknown body or controller, a non-positive count, an odd population with
symmetric sampling, each is one ``UserError`` line that names the key.

Sections::

    [run]         controller, neighbours, sinusoids, hidden, bodies, generations, popsize,
                  seed, threads, actors, checkpoint_every, read_best_at, bodies_per_generation, center_every,
                  candidates, select_repeats, log (experiment trackers: docs/trackers.md)
    [simulation]  -> decloco.simulation.SimulationConfig(**section)
    [fitness]     -> decloco.fitness.FitnessConfig(**section)
    [optimizer]   radius_init, max_speed, center_learning_rate, momentum,
                  stdev_learning_rate, ranking, symmetric, init_low, init_high, algorithm
    [judge]       integrator, timestep, backend, iterations, ls_iterations, cone, collisions: the
                  physics that measures the centre and selects best.json, and that evaluation
                  and reports use for the run's models (each empty / 0: the training's own).
                  Search may use cheaper physics; RK4 judges.
    [adapt]       source, space, start: a search that starts from a trained controller
                  (``decloco adapt``, docs/adaptation.md) rather than from ``[optimizer]``'s
                  initial bounds; absent (and left out of config.toml) for a search from scratch.
"""

from __future__ import annotations

import copy
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields, replace
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from decloco.bodies import Body, body_set, standard_names
from decloco.bodies.sets import GENERATED_BODY, KEYWORDS as SET_KEYWORDS, MIRRORED as SET_MIRRORED
from decloco.bodies.tree import MIRROR_SUFFIX
from decloco.bodies.mjcf import COLLISIONS, CONES, INTEGRATORS
from decloco.controllers import Controller, controller_kind, controller_names, make_controller
from decloco.controllers.adaptation import SPACES, SearchSpace, search_space
from decloco.errors import UserError
from decloco.fitness import FitnessConfig
from decloco.limits import (MAX_CANDIDATES, MAX_GENERATIONS, MAX_HIDDEN, MAX_NEIGHBOURS, MAX_PERTURBATION,
                            MAX_POPSIZE, MAX_RADIUS, MAX_REPEATS, MAX_SINUSOIDS, MAX_THREADS, check_batch,
                            check_episode)
from decloco.simulation import SimulationConfig
from decloco.simulation.engine import WARP_DEVICES
from decloco.simulation.factory import BACKENDS
from decloco.userfiles import read_user_text

# The presets are the TOML files of decloco/presets/: a new one is one file. The paper's first.
PRESETS = tuple(sorted((entry.name[:-5] for entry in resources.files("decloco.presets").iterdir()
                        if entry.name.endswith(".toml")), key=lambda name: (name != "paper", name)))
SECTIONS = ("run", "simulation", "fitness", "optimizer", "judge", "adapt")
RANKINGS = ("centered", "linear", "nes", "normalized", "raw")  # evotorch.tools.ranking.rankers
ALGORITHMS = ("pgpe", "snes", "cmaes")
# [run] log: the experiment trackers decloco.trackers.TRACKERS implements (one class each; a test
# checks the two agree). Whether a tracker's library is installed is checked when a run starts.
TRACKERS = ("tensorboard", "mlflow", "wandb")


@dataclass(frozen=True)
class RunConfig:
    """What to train and for how long. threads 0: every core; actors 0: no Ray actors."""

    controller: str = "decloco"
    neighbours: int = 4
    sinusoids: int = 16
    hidden: int = 16
    bodies: tuple[str, ...] = ("babya", "insect", "spider", "ant")
    generations: int = 400
    popsize: int = 254
    seed: int = 0
    threads: int = 0
    actors: int = 0
    checkpoint_every: int = 1
    read_best_at: int = 150
    bodies_per_generation: int = 0  # bodies drawn from [run] bodies for each generation (0: every one)
    center_every: int = 5  # generations between perturbed measures of the centre (0: never)
    candidates: int = 4  # measured at the end: the centre and the best samples seen
    select_repeats: int = 16  # perturbed episodes per body for the centre and the candidates
    log: tuple[str, ...] = ()  # experiment trackers the run also logs to (TRACKERS; docs/trackers.md)


@dataclass(frozen=True)
class OptimizerConfig:
    """PGPE with ClipUp (docs/training.md); the defaults are the paper's (σ0 2.5, vmax σ0/15, α vmax/2)."""

    radius_init: float = 2.5
    max_speed: float = 2.5 / 15
    center_learning_rate: float = 2.5 / 15 / 2
    momentum: float = 0.9
    stdev_learning_rate: float = 0.1
    ranking: str = "centered"
    symmetric: bool = True
    init_low: float = -1.0
    init_high: float = 1.0
    algorithm: str = "pgpe"  # pgpe | snes | cmaes (evolution/searchers.py)


@dataclass(frozen=True)
class JudgeConfig:
    """The physics that judges a run's models (the centre checks, the final selection of
    best.json, and ``evaluate`` and ``report`` of them), where it differs from the physics the
    search trains on. Each field is the ``SimulationConfig`` setting of that name; empty or 0
    keeps the training's own."""

    integrator: str = ""
    timestep: float = 0.0
    backend: str = ""
    iterations: int = 0
    ls_iterations: int = 0
    cone: str = ""
    collisions: str = ""


def judge_control_period(simulation: SimulationConfig, timestep: float, *, who: str = "[judge]",
                         keeps: str = "the judge keeps the period the controller trained with") -> int:
    """The control period in steps of ``timestep`` that lasts as long as ``simulation``'s (its
    control_period steps of its timestep); UserError where ``timestep`` does not divide it: the
    judge (or ``who``) would otherwise show the controller another period than the one it trained with."""
    period = simulation.control_seconds
    steps = period / timestep
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise UserError(f"{who} timestep {timestep:g} s does not divide the control period of "
                        f"{period * 1000:g} ms ([simulation] control_period {simulation.control_period} x timestep "
                        f"{simulation.timestep:g} s): {keeps}")
    return int(round(steps))


@dataclass(frozen=True)
class AdaptConfig:
    """A search that starts from a trained controller (``decloco adapt``): ``start`` its
    parameters (empty: a search from scratch, the kind's usual initial distribution), ``space``
    what is searched around them (``controllers.adaptation.SPACES``: every parameter, or a few
    body-level ones), ``source`` where they came from, in words (a model's name, a file, a run).
    The search samples offsets around the start at ``[optimizer] radius_init``."""

    source: str = ""
    space: str = "all"
    start: tuple[float, ...] = ()

    @property
    def adapting(self) -> bool:
        return bool(self.start)


@dataclass(frozen=True)
class Config:
    """Every setting of a run; ``as_dict`` gives the sections as plain TOML/JSON values."""

    run: RunConfig = field(default_factory=RunConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    fitness: FitnessConfig = field(default_factory=FitnessConfig)
    optimizer: OptimizerConfig = field(default_factory=OptimizerConfig)
    judge: JudgeConfig = field(default_factory=JudgeConfig)
    adapt: AdaptConfig = field(default_factory=AdaptConfig)

    @property
    def judge_simulation(self) -> SimulationConfig:
        """The training's simulation with the judge's physics: what measures and selects models.
        The control period stays the training's in seconds (what the controller sees does not
        change): with another timestep it is that many more or fewer of the judge's steps."""
        judge, simulation = self.judge, self.simulation
        own = {name: value for name, value in asdict(judge).items() if value}
        return replace(simulation, **own,
                       control_period=judge_control_period(simulation, judge.timestep or simulation.timestep))

    def as_dict(self) -> dict[str, dict[str, Any]]:
        result = {name: asdict(getattr(self, name)) for name in SECTIONS}
        result["run"]["bodies"] = list(self.run.bodies)
        result["run"]["log"] = list(self.run.log)
        if self.adapt.adapting:
            result["adapt"]["start"] = list(self.adapt.start)
        else:  # a search from scratch: its config reads as it did before adaptation existed
            del result["adapt"]
        return result

    def controller(self) -> Controller:
        run = self.run
        fixed = controller_kind(run.controller).fixed_neighbours is not None
        return make_controller(run.controller, neighbours=None if fixed else run.neighbours,
                               sinusoids=run.sinusoids, hidden=run.hidden)

    def search_space(self) -> SearchSpace | None:
        """What the search samples offsets in, around ``[adapt] start`` (None: from scratch)."""
        if not self.adapt.adapting:
            return None
        return search_space(self.adapt.space, self.controller(), np.asarray(self.adapt.start, dtype=np.float64))

    def bodies(self) -> list[Body]:
        """The training bodies: ``[run] bodies`` as a body set (names, files, folders,
        generated:N:S, standard, others, -NAME; ``decloco.bodies.sets``), resolved."""
        return body_set(",".join(self.run.bodies))

    def to_toml(self) -> str:
        return dumps_toml(self.as_dict())


_SECTION_TYPES = {"run": RunConfig, "simulation": SimulationConfig, "fitness": FitnessConfig, "optimizer": OptimizerConfig,
                  "judge": JudgeConfig, "adapt": AdaptConfig}
# Settings that are whole counts, and the least value each may take.
_COUNTS = {
    ("run", "neighbours"): 0, ("run", "sinusoids"): 1, ("run", "hidden"): 1, ("run", "generations"): 1,
    ("run", "popsize"): 2, ("run", "seed"): 0, ("run", "threads"): 0, ("run", "actors"): 0,
    ("run", "checkpoint_every"): 1, ("run", "read_best_at"): 1, ("run", "center_every"): 0, ("run", "bodies_per_generation"): 0,
    ("run", "candidates"): 1, ("run", "select_repeats"): 1,
    ("simulation", "control_period"): 1, ("fitness", "movement_warmup"): 0, ("fitness", "repeats"): 1,
    ("simulation", "iterations"): 1, ("simulation", "ls_iterations"): 1, ("judge", "iterations"): 0,
    ("judge", "ls_iterations"): 0,
}
# ... and the most (see decloco.limits): beyond these a run cannot finish, or runs out of memory.
_MOST = {
    ("run", "generations"): MAX_GENERATIONS, ("run", "popsize"): MAX_POPSIZE, ("run", "threads"): MAX_THREADS,
    ("run", "actors"): MAX_POPSIZE, ("run", "neighbours"): MAX_NEIGHBOURS, ("run", "sinusoids"): MAX_SINUSOIDS,
    ("run", "hidden"): MAX_HIDDEN, ("run", "center_every"): MAX_GENERATIONS, ("run", "candidates"): MAX_CANDIDATES,
    ("run", "select_repeats"): MAX_REPEATS, ("fitness", "repeats"): MAX_REPEATS,
    ("optimizer", "radius_init"): MAX_RADIUS,  # far above it, EvoTorch's radius**2 overflows (a traceback)
}
_POSITIVE = {("simulation", "seconds"), ("simulation", "timestep"), ("optimizer", "radius_init"), ("optimizer", "max_speed"),
             ("optimizer", "center_learning_rate")}
_NON_NEGATIVE = {("optimizer", "stdev_learning_rate"), ("simulation", "perturbation"), ("judge", "timestep")}
_MAX_SEED = 2**63 - 1
MAX_TIMESTEP = 0.01  # s: a bound against slips (17 steps of it are already a 170-ms control period)


def preset_text(name: str) -> str:
    if name not in PRESETS:
        raise UserError(f"unknown preset {name!r} (known: {', '.join(PRESETS)})")
    return resources.files("decloco.presets").joinpath(f"{name}.toml").read_text()


def read_toml(path: str | Path) -> dict:
    return parse_toml(read_user_text(path, "config file"), str(path))


def parse_toml(text: str, source: str) -> dict:
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"{source}: not valid TOML ({error})") from None


def merge(base: dict, override: dict, source: str) -> dict:
    """``base`` with each section's keys replaced by ``override``'s (sections are tables)."""
    result = copy.deepcopy(base)
    for section, values in override.items():
        if section not in SECTIONS and not isinstance(values, dict):
            home = next((name for name, kind in _SECTION_TYPES.items() if section in {f.name for f in fields(kind)}),
                        None)
            hint = f"put it under [{home}]" if home else f"settings go in the sections {', '.join(SECTIONS)}"
            raise UserError(f"{source}: {section} is outside any section: {hint}")
        if section not in SECTIONS:
            raise UserError(f"{source}: unknown section [{section}] (known: {', '.join(SECTIONS)})")
        if not isinstance(values, dict):
            raise UserError(f"{source}: {section} must be a table ([{section}])")
        result.setdefault(section, {}).update(values)
    return result


def load_config(*, preset: str | None = "paper", config_file: str | Path | None = None,
                overrides: dict[str, dict[str, Any]] | None = None) -> Config:
    """The checked Config of ``preset``, then ``config_file``'s values, then ``overrides``."""
    data: dict = {}
    if preset is not None:
        data = merge(data, parse_toml(preset_text(preset), f"preset {preset}"), f"preset {preset}")
    if config_file is not None:
        data = merge(data, read_toml(config_file), str(config_file))
    if overrides:
        data = merge(data, overrides, "command line")
    return config_from_dict(data, source=str(config_file) if config_file else f"preset {preset}")


def config_from_dict(data: dict, *, source: str = "config", resolve_bodies: bool = True) -> Config:
    """Check every value of ``data`` (four sections) and build the Config; UserError names the key.

    resolve_bodies: load every training body to check it (False where a recorded run is read
    on another machine, whose body files may not be there: they are checked when used).
    """
    for section in data:
        if section not in SECTIONS:
            raise UserError(f"{source}: unknown section [{section}] (known: {', '.join(SECTIONS)})")
    sections = {}
    for section, kind in _SECTION_TYPES.items():
        values = dict(data.get(section, {}))
        known = {f.name: f for f in fields(kind)}
        for key in values:
            if key not in known:
                raise UserError(f"{source}: unknown setting [{section}] {key} (known: {', '.join(known)})")
        checked = {}
        for key, value in values.items():
            if (section, key) == ("adapt", "start"):
                checked[key] = _checked_numbers(section, key, value)
                continue
            checked[key] = _checked_value(section, key, value, type(getattr(kind(), key)))
        sections[section] = checked

    run = sections["run"]
    controller = run.get("controller", RunConfig.controller)
    if controller not in controller_names():
        raise UserError(f"[run] controller: unknown controller {controller!r} (known: {', '.join(controller_names())})")
    kind = controller_kind(controller)
    if kind.fixed_neighbours is not None:
        run["neighbours"] = kind.fixed_neighbours  # e.g. SCN-0, the no-neighbour ablation, whatever the preset says
    else:
        try:
            kind.neighbours(run.get("neighbours", RunConfig.neighbours))
        except UserError as error:
            raise UserError(f"[run] neighbours: {error}") from None
    if "log" in run:
        unknown = [name for name in run["log"] if name not in TRACKERS]
        if unknown:
            raise UserError(f"[run] log: unknown tracker {unknown[0]!r} (known: {', '.join(TRACKERS)})")
        run["log"] = tuple(dict.fromkeys(run["log"]))  # each tracker once, in the order given
    if "bodies" in run and resolve_bodies:
        run["bodies"] = _checked_bodies(run["bodies"])
    elif "bodies" in run and not run["bodies"]:
        raise UserError("[run] bodies must name at least one body")

    try:
        fitness = FitnessConfig(**sections["fitness"])
    except UserError as error:
        raise UserError(f"[fitness] {error}") from None
    config = Config(
        run=RunConfig(**run),
        simulation=SimulationConfig(**sections["simulation"]),
        fitness=fitness,
        optimizer=OptimizerConfig(**sections["optimizer"]),
        judge=JudgeConfig(**sections["judge"]),
        adapt=AdaptConfig(**sections["adapt"]),
    )
    optimizer = config.optimizer
    if optimizer.ranking not in RANKINGS:
        raise UserError(f"[optimizer] ranking: unknown ranking {optimizer.ranking!r} (known: {', '.join(RANKINGS)})")
    if not 0.0 <= optimizer.momentum < 1.0:
        raise UserError(f"[optimizer] momentum must be in [0, 1), got {optimizer.momentum!r}")
    if not optimizer.init_low < optimizer.init_high:
        raise UserError(f"[optimizer] init_low ({optimizer.init_low!r}) must be below init_high ({optimizer.init_high!r})")
    if optimizer.algorithm not in ALGORITHMS:
        raise UserError(f"[optimizer] algorithm: unknown algorithm {optimizer.algorithm!r} (known: {', '.join(ALGORITHMS)})")
    if optimizer.algorithm == "pgpe" and optimizer.symmetric and config.run.popsize % 2:
        raise UserError(f"[run] popsize must be even with symmetric sampling ([optimizer] symmetric = true), "
                        f"got {config.run.popsize}")
    if config.run.actors == 1:
        raise UserError("[run] actors must be 0 (no Ray) or at least 2 (Ray actors, each a slice of the population), "
                        "got 1")
    if config.run.actors > config.run.popsize:
        raise UserError(f"[run] actors ({config.run.actors}) must not exceed popsize ({config.run.popsize}): "
                        "each actor evaluates a slice of the population")
    if config.simulation.backend not in BACKENDS:
        raise UserError(f"[simulation] backend: unknown backend {config.simulation.backend!r} "
                        f"(known: {', '.join(BACKENDS)})")
    if config.simulation.warp_device not in WARP_DEVICES:
        raise UserError(f"[simulation] warp_device must be one of {', '.join(WARP_DEVICES)}, "
                        f"got {config.simulation.warp_device!r}")
    if config.simulation.integrator not in INTEGRATORS:
        raise UserError(f"[simulation] integrator: unknown integrator {config.simulation.integrator!r} "
                        f"(known: {', '.join(INTEGRATORS)})")
    if config.simulation.timestep > MAX_TIMESTEP:
        raise UserError(f"[simulation] timestep must be at most {MAX_TIMESTEP} s, got {config.simulation.timestep!r}")
    if config.simulation.perturbation > MAX_PERTURBATION:
        raise UserError(f"[simulation] perturbation must be at most {MAX_PERTURBATION} rad (a micro-perturbation), "
                        f"got {config.simulation.perturbation!r}")
    for section, physics, empty in (("simulation", config.simulation, ""), ("judge", config.judge, ', or "" for the training\'s own')):
        for key, known in (("cone", CONES), ("collisions", COLLISIONS)):
            value = getattr(physics, key)
            if (value or section == "simulation") and value not in known:
                raise UserError(f"[{section}] {key}: unknown {key} setting {value!r} (known: {', '.join(known)}{empty})")
    judge = config.judge
    if judge.integrator and judge.integrator not in INTEGRATORS:
        raise UserError(f"[judge] integrator: unknown integrator {judge.integrator!r} "
                        f"(known: {', '.join(INTEGRATORS)}, or \"\" for the training's own)")
    if judge.backend and judge.backend not in BACKENDS:
        raise UserError(f"[judge] backend: unknown backend {judge.backend!r} (known: {', '.join(BACKENDS)}, "
                        "or \"\" for the training's own)")
    if judge.timestep > MAX_TIMESTEP:
        raise UserError(f"[judge] timestep must be at most {MAX_TIMESTEP} s, got {judge.timestep!r}")
    if judge.timestep:
        check_episode(config.simulation.seconds, judge_control_period(config.simulation, judge.timestep),
                      "[judge] timestep", timestep=judge.timestep)
    adapt = config.adapt
    if adapt.space not in SPACES:
        raise UserError(f"[adapt] space: unknown search space {adapt.space!r} (known: {', '.join(SPACES)})")
    if adapt.adapting:
        if len(adapt.start) != config.controller().num_params:
            raise UserError(f"[adapt] start: {config.run.controller} with {config.run.neighbours} neighbours takes "
                            f"{config.controller().num_params} parameters, the start has {len(adapt.start)}")
        try:
            config.search_space()  # the kind has that space
        except UserError as error:
            raise UserError(f"[adapt] space: {error}") from None
    simulation = config.simulation
    check_episode(simulation.seconds, simulation.control_period, "[simulation] seconds", timestep=simulation.timestep)
    if config.fitness.repeats > 1 and config.simulation.perturbation == 0:
        raise UserError(f"[fitness] repeats = {config.fitness.repeats} needs [simulation] perturbation > 0: "
                        "unperturbed episodes repeat exactly")
    if config.fitness.movement_warmup >= config.simulation.num_controls - 1:
        raise UserError(f"[fitness] movement_warmup ({config.fitness.movement_warmup}) must be below the episode's "
                        f"{config.simulation.num_controls} control steps minus 1")
    if resolve_bodies and config.run.bodies_per_generation > len(config.bodies()):
        raise UserError(f"[run] bodies_per_generation ({config.run.bodies_per_generation}) must not exceed the "
                        f"{len(config.bodies())} bodies of [run] bodies")
    if resolve_bodies:  # a recorded run read elsewhere may lack its body files; checked when it runs
        check_batch(config.run.popsize * config.fitness.repeats, simulation.num_controls,
                    [body.num_hinges for body in config.bodies()], copies=2 if simulation.perturbation else 1,
                    what="episodes ([run] popsize × [fitness] repeats)")
    return config


def _checked_value(section: str, key: str, value: Any, kind: type) -> Any:
    where = f"[{section}] {key}"
    if kind is bool:
        if not isinstance(value, bool):
            raise UserError(f"{where} must be true or false, got {value!r}")
        return value
    if kind is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise UserError(f"{where} must be a whole number, got {value!r}")
        least = _COUNTS.get((section, key))
        if least is not None and value < least:
            raise UserError(f"{where} must be at least {least}, got {value}")
        if key == "seed" and value > _MAX_SEED:
            raise UserError(f"{where} must be below 2**63, got {value}")
        most = _MOST.get((section, key))
        if most is not None and value > most:
            raise UserError(f"{where} must be at most {most}, got {value}")
        return value
    if kind is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise UserError(f"{where} must be a finite number, got {value!r}")
        value = float(value)
        if (section, key) in _POSITIVE and value <= 0:
            raise UserError(f"{where} must be positive, got {value!r}")
        if (section, key) in _NON_NEGATIVE and value < 0:
            raise UserError(f"{where} must not be negative, got {value!r}")
        most = _MOST.get((section, key))
        if most is not None and value > most:
            raise UserError(f"{where} must be at most {most:g}, got {value:g}")
        return value
    if kind is str:
        if not isinstance(value, str):
            raise UserError(f"{where} must be a string, got {value!r}")
        return value
    if kind is tuple:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise UserError(f"{where} must be a list of strings, got {value!r}")
        return tuple(value)
    raise TypeError(f"no check for {where} of type {kind}")  # a new field without a check: our bug


def _checked_numbers(section: str, key: str, value: Any) -> tuple[float, ...]:
    where = f"[{section}] {key}"
    if not isinstance(value, list) or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                                              and math.isfinite(v) for v in value):
        raise UserError(f"{where} must be a list of finite numbers")
    return tuple(float(v) for v in value)


def _checked_bodies(names: tuple[str, ...]) -> tuple[str, ...]:
    """The entries of ``[run] bodies``, each a body-set token, checked by resolving them all;
    files and folders are recorded by absolute path, so a resumed run finds them from anywhere."""
    if not names or not any(name.strip() for name in names):
        raise UserError("[run] bodies must name at least one body")
    try:
        body_set(",".join(names))  # checked as typed, so an error names what the user wrote
    except UserError as error:
        raise UserError(f"[run] bodies: {error}") from None
    return tuple(_recorded(name) for name in names)


def _recorded(name: str) -> str:
    """A ``[run] bodies`` entry as the run records it: a set token as typed, a file or folder by
    absolute path, ``mirrored:TOKEN`` and ``NAME-mirror`` with what they mirror recorded so."""
    if name.startswith(SET_MIRRORED):
        return SET_MIRRORED + _recorded(name[len(SET_MIRRORED):])
    if name.endswith(MIRROR_SUFFIX) and not Path(name).exists():
        return _recorded(name[:-len(MIRROR_SUFFIX)]) + MIRROR_SUFFIX
    if (name in standard_names() or name in SET_KEYWORDS or name.startswith("-") or name.startswith("generated:")
            or (GENERATED_BODY.fullmatch(name) is not None and not Path(name).exists())):
        return name
    return str(Path(name).resolve())


def dumps_toml(data: dict[str, dict[str, Any]]) -> str:
    """TOML text of sections of plain values (str, bool, int, float, lists of str)."""
    lines = []
    for section, values in data.items():
        if lines:
            lines.append("")
        lines.append(f"[{section}]")
        for key, value in values.items():
            lines.append(f"{key} = {_toml_value(value)}")
    return "\n".join(lines) + "\n"


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value)  # shortest text that reads back as the same float
    if isinstance(value, str):
        return _toml_string(value)
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write {value!r} as TOML")


def _toml_string(text: str) -> str:
    escaped = text.replace("\\", "\\\\").replace('"', '\\"')
    escaped = "".join(ch if ch >= " " and ch != "\x7f" else f"\\u{ord(ch):04x}" for ch in escaped)
    return f'"{escaped}"'
