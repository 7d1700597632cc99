"""Reading what training left behind: a run directory, or a bare params file.

A run directory holds ``config.toml``, ``generations.csv`` (one row per generation) and
``best.json`` (a params file whose metadata carries the resolved ``config``). Everything the
reporting commands need to re-run the best solution exactly as it was trained (episode length,
control period, torque limit, fitness formulation, training bodies) is rebuilt from that
metadata; a bare params file without ``config`` gets the defaults. Whatever is missing or
malformed is refused with one line that names the file.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from decloco.bodies import TRAIN_BODIES
from decloco.controllers import Controller, read_params
from decloco.errors import UserError
from decloco.fitness import FitnessConfig
from decloco.limits import MAX_SECONDS, check_episode
from decloco.simulation import SimulationConfig
from decloco.userfiles import read_user_text

BEST_FILE = "best.json"
GENERATIONS_FILE = "generations.csv"
CONFIG_FILE = "config.toml"
GENERATION_COLUMNS = ("generation", "best", "median", "mean", "worst", "best_ever")


@dataclass(frozen=True)
class Solution:
    """One controller's parameters and the settings to evaluate them as they were trained.

    params: (num_params,). training_bodies: the names (or body files) the run trained on.
    """

    path: Path
    controller: Controller
    params: np.ndarray
    simulation: SimulationConfig
    fitness: FitnessConfig
    training_bodies: tuple[str, ...]
    metadata: dict

    @property
    def generation(self) -> int | None:
        value = self.metadata.get("generation")
        return value if isinstance(value, int) and not isinstance(value, bool) else None


@dataclass(frozen=True)
class Run:
    """A run directory: its best solution and its per-generation log.

    generations: column name -> (generations,) array, in file order.
    """

    path: Path
    best: Solution
    generations: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        return self.path.resolve().name

    @property
    def controller_name(self) -> str:
        return self.best.controller.name


def load_solution(path: str | Path) -> Solution:
    """The best solution of a run directory (its best.json) or of a params file."""
    path = Path(path)
    if path.is_dir():
        best = path / BEST_FILE
        if not best.is_file():
            raise UserError(f"{path}: not a run directory (no {BEST_FILE})")
        return _read_solution(best, run_dir=path)
    if not path.exists():
        raise UserError(f"{path}: no such run directory or params file")
    return _read_solution(path, run_dir=None)


def load_run(path: str | Path) -> Run:
    """A run directory with both its best.json and its generations.csv."""
    path = Path(path)
    if not path.is_dir():
        raise UserError(f"{path}: not a run directory" + ("" if path.exists() else " (it does not exist)"))
    best = load_solution(path)
    return Run(path=path, best=best, generations=read_generations(path / GENERATIONS_FILE))


def read_generations(path: str | Path) -> dict[str, np.ndarray]:
    """Every column of a generations.csv as float arrays ('generation' as int); at least one row."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise UserError(f"{path.parent}: not a run directory (no {path.name})")
    text = read_user_text(path, "generations log")
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if not header:
        raise UserError(f"{path}: empty, no header row")
    header = [name.strip() for name in header]
    missing = [name for name in GENERATION_COLUMNS if name not in header]
    if missing:
        raise UserError(f"{path}: not a generations log (missing column {', '.join(missing)})")
    rows, row_lines = [], []
    for line, row in enumerate(reader, start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise UserError(f"{path}: line {line} has {len(row)} fields, the header has {len(header)}")
        values = []
        for name, cell in zip(header, row):
            try:
                values.append(float(cell) if cell.strip() else math.nan)
            except ValueError:
                raise UserError(f"{path}: line {line}, column {name}: not a number ({cell!r})") from None
        rows.append(values)
        row_lines.append(line)
    if not rows:
        raise UserError(f"{path}: no generations logged yet")
    table = np.array(rows, dtype=np.float64)
    columns = {name: table[:, index] for index, name in enumerate(header)}
    for name in GENERATION_COLUMNS:
        if not np.all(np.isfinite(columns[name])):
            line = row_lines[int(np.argmax(~np.isfinite(columns[name])))]
            raise UserError(f"{path}: line {line}, column {name}: must be a finite number")
    generation = columns["generation"]
    if not np.all(np.isfinite(generation)) or np.any(generation != np.round(generation)):
        raise UserError(f"{path}: column generation must hold whole numbers")
    columns["generation"] = generation.astype(np.int64)
    return columns


def convergence_generation(generations: dict[str, np.ndarray], tolerance: float = 0.01) -> int:
    """The first generation whose best_ever is within ``tolerance`` (relative) of the final best_ever."""
    best_ever = generations["best_ever"]
    final = best_ever[-1]
    close = np.abs(best_ever - final) <= tolerance * abs(final)
    return int(generations["generation"][np.argmax(close)])


def running_best(generations: dict[str, np.ndarray]) -> np.ndarray:
    """(generations,) best fitness found so far: best_ever, or the running max of best."""
    if "best_ever" in generations and np.all(np.isfinite(generations["best_ever"])):
        return generations["best_ever"]
    return np.fmax.accumulate(generations["best"])


def running_worst(generations: dict[str, np.ndarray]) -> np.ndarray:
    """(generations,) worst fitness seen so far: the running min of each generation's worst."""
    return np.fmin.accumulate(generations["worst"])


def _read_solution(path: Path, run_dir: Path | None) -> Solution:
    controller, params, metadata = read_params(path)
    config = metadata.get("config")
    if config is None and run_dir is not None and (run_dir / CONFIG_FILE).is_file():
        config = _read_toml(run_dir / CONFIG_FILE)
        where = run_dir / CONFIG_FILE
    else:
        where = f"{path}: config"
    config = {} if config is None else config
    if not isinstance(config, dict):
        raise UserError(f"{where}: must be a table of settings")
    run = _section(config, "run", where)
    named = run.get("controller")
    if named is not None and named != controller.name:
        raise UserError(
            f"{path}: holds {controller.name} parameters but its run was configured for {named!r}"
        )
    return Solution(
        path=path,
        controller=controller,
        params=params,
        simulation=_simulation_config(_section(config, "simulation", where), f"{where}.simulation"),
        fitness=_fitness_config(_section(config, "fitness", where), f"{where}.fitness"),
        training_bodies=_training_bodies(run.get("bodies"), f"{where}.run.bodies"),
        metadata=metadata,
    )


def _read_toml(path: Path) -> dict:
    text = read_user_text(path, "config file")
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"{path}: not valid TOML ({error})") from None


def _section(config: dict, name: str, where) -> dict:
    section = config.get(name, {})
    if not isinstance(section, dict):
        raise UserError(f"{where}.{name}: must be a table of settings")
    return section


def _check_fields(cls, values: dict, where: str) -> None:
    known = {field.name for field in dataclasses.fields(cls)}
    unknown = sorted(set(values) - known)
    if unknown:
        raise UserError(f"{where}: unknown setting {unknown[0]!r} (known: {', '.join(sorted(known))})")


def _simulation_config(values: dict, where: str) -> SimulationConfig:
    _check_fields(SimulationConfig, values, where)
    seconds = values.get("seconds", SimulationConfig.seconds)
    period = values.get("control_period", SimulationConfig.control_period)
    limited = values.get("torque_limited", SimulationConfig.torque_limited)
    if isinstance(seconds, bool) or not isinstance(seconds, (int, float)) or not 0 < seconds <= MAX_SECONDS:
        raise UserError(f"{where}.seconds must be a positive number (at most {MAX_SECONDS:g}), got {seconds!r}")
    if isinstance(period, bool) or not isinstance(period, int) or period < 1:
        raise UserError(f"{where}.control_period must be a whole number of steps >= 1, got {period!r}")
    if not isinstance(limited, bool):
        raise UserError(f"{where}.torque_limited must be true or false, got {limited!r}")
    check_episode(float(seconds), period, f"{where}.seconds")
    return SimulationConfig(seconds=float(seconds), control_period=period, torque_limited=limited)


def _fitness_config(values: dict, where: str) -> FitnessConfig:
    _check_fields(FitnessConfig, values, where)
    try:
        return FitnessConfig(**values)
    except UserError as error:
        raise UserError(f"{where}: {error}") from None


def _training_bodies(value, where: str) -> tuple[str, ...]:
    if value is None:
        return TRAIN_BODIES
    if isinstance(value, str):
        value = [part.strip() for part in value.split(",") if part.strip()]
    if not isinstance(value, list) or not value or not all(isinstance(v, str) for v in value):
        raise UserError(f"{where}: must be a list of body names, got {value!r}")
    names: list[str] = []
    for entry in value:
        for name in (TRAIN_BODIES if entry == "train" else (entry,)):
            if name not in names:
                names.append(name)
    return tuple(names)
