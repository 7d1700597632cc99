"""Reading what training left behind: a run directory, or a bare params file.

A run directory holds ``config.toml``, ``generations.csv`` (one row per generation) and
``best.json`` (a params file whose metadata carries the resolved ``config``): the names and
columns of ``decloco.evolution.rundir``, the one schema training writes. Everything the
reporting commands need to re-run the best solution exactly as it was trained (episode length,
control period, torque limit, fitness formulation, training bodies) is rebuilt from that
metadata by the same checks training applies (``config_from_dict``); a bare params file
without ``config`` gets the defaults. Whatever is missing or malformed is refused with one
line that names the file.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from decloco.bodies import Body, body_set
from decloco.controllers import Controller, read_params
from decloco.errors import UserError
from decloco.evolution.config import config_from_dict, read_toml
from decloco.evolution.rundir import BEST_FILE, CONFIG_FILE, CSV_FILE, DRAWN_COLUMN, SUMMARY_COLUMNS
from decloco.fitness import FitnessConfig
from decloco.models import shipped_names, shipped_path
from decloco.simulation import SimulationConfig
from decloco.userfiles import read_user_text

REQUIRED_COLUMNS = SUMMARY_COLUMNS[:6]  # generation … best_ever: what every figure and table reads


@dataclass(frozen=True)
class SavedSolution:
    """A params file read back: the parameters and the settings to evaluate them as trained.

    params: (num_params,). training_bodies: the names (or body files) the run trained on.
    simulation: the physics its models are judged on (the run's [judge], else its training
    physics); training_simulation: the physics the search trained on.
    """

    path: Path
    controller: Controller
    params: np.ndarray
    simulation: SimulationConfig
    fitness: FitnessConfig
    training_bodies: tuple[str, ...]
    metadata: dict
    training_simulation: SimulationConfig | None = None

    @property
    def generation(self) -> int | None:
        """The run's generation when this file was written (a best.json: the last one)."""
        value = self.metadata.get("generation")
        return value if isinstance(value, int) and not isinstance(value, bool) else None

    @property
    def origin(self) -> str:
        """Which solution this is, in words: "sample of generation 15, selected at generation 20",
        "centre at generation 20", "generation 7", or "" where the file does not say."""
        selected = self.metadata.get("selected")
        generation = self.generation
        if isinstance(selected, str) and selected:
            if selected == "centre":
                return f"centre at generation {generation}" if generation is not None else "centre"
            return selected + (f", selected at generation {generation}" if generation is not None else "")
        return f"generation {generation}" if generation is not None else ""


@dataclass(frozen=True)
class Run:
    """A run directory: its best solution and its per-generation log.

    generations: column name -> (generations,) array, in file order.
    """

    path: Path
    best: SavedSolution
    generations: dict[str, np.ndarray]

    @property
    def name(self) -> str:
        return self.path.resolve().name

    @property
    def seed(self) -> int:
        """The seed its config records (-1 if none)."""
        return int(self.best.metadata.get("config", {}).get("run", {}).get("seed", -1))

    @property
    def wall_seconds(self) -> float:
        """The training's own wall time, summed over generations.csv."""
        return float(np.nansum(self.generations.get("wall_seconds", np.zeros(1))))

    @property
    def controller_name(self) -> str:
        return self.best.controller.name

    @property
    def budget(self) -> tuple[int, int]:
        """(population size, planned generations) its config records; where it records none,
        (0, the generations its log holds)."""
        run = self.best.metadata.get("config", {}).get("run", {})
        logged = int(self.generations["generation"][-1]) if len(self.generations.get("generation", ())) else 0
        return int(run.get("popsize", 0) or 0), int(run.get("generations", logged) or logged)

    @cached_property
    def pool_bodies(self) -> tuple[Body, ...]:
        """Every body the run trained on (its ``[run] bodies`` resolved), once."""
        return tuple(body_set(",".join(self.best.training_bodies)))

    @property
    def pool(self) -> tuple[str, ...]:
        return tuple(body.name for body in self.pool_bodies)


def load_solution(path: str | Path) -> SavedSolution:
    """The best solution of a run directory (its best.json), of a params file, or of a shipped
    model named as such (``generalist``: ``decloco.models``) where no such path exists."""
    path = Path(path)
    if not path.exists() and not path.is_symlink() and shipped_path(str(path)) is not None:
        path = shipped_path(str(path))
    if path.is_dir():
        best = path / BEST_FILE
        if not best.is_file():
            raise UserError(f"{path}: not a run directory (no {BEST_FILE})")
        return _read_solution(best, run_dir=path)
    if not path.exists():
        raise UserError(f"{path}: no such run directory or params file, nor a shipped model "
                        f"(shipped: {', '.join(shipped_names())})")
    return _read_solution(path, run_dir=None)


def load_run(path: str | Path) -> Run:
    """A run directory with both its best.json and its generations.csv."""
    path = Path(path)
    if not path.is_dir():
        raise UserError(f"{path}: not a run directory" + ("" if path.exists() else " (it does not exist)"))
    best = load_solution(path)
    return Run(path=path, best=best, generations=read_generations(path / CSV_FILE))


def read_generations(path: str | Path) -> dict[str, np.ndarray]:
    """Every column of a generations.csv as float arrays ('generation' as int, 'drawn' as the
    tuples of body names each generation ran on); at least one row."""
    path = Path(path)
    if not path.exists() and not path.is_symlink():
        raise UserError(f"{path.parent}: not a run directory (no {path.name})")
    text = read_user_text(path, "generations log")
    reader = csv.reader(text.splitlines())
    header = next(reader, None)
    if not header:
        raise UserError(f"{path}: empty, no header row")
    header = [name.strip() for name in header]
    missing = [name for name in REQUIRED_COLUMNS if name not in header]
    if missing:
        raise UserError(f"{path}: not a generations log (missing column {', '.join(missing)})")
    rows, row_lines, drawn = [], [], []
    for line, row in enumerate(reader, start=2):
        if not row or all(not cell.strip() for cell in row):
            continue
        if len(row) != len(header):
            raise UserError(f"{path}: line {line} has {len(row)} fields, the header has {len(header)}")
        values = []
        for name, cell in zip(header, row):
            if name == DRAWN_COLUMN:
                drawn.append(tuple(cell.split()))
                values.append(math.nan)
                continue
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
    for name in REQUIRED_COLUMNS:
        if not np.all(np.isfinite(columns[name])):
            line = row_lines[int(np.argmax(~np.isfinite(columns[name])))]
            raise UserError(f"{path}: line {line}, column {name}: must be a finite number")
    generation = columns["generation"]
    if not np.all(np.isfinite(generation)) or np.any(generation != np.round(generation)):
        raise UserError(f"{path}: column generation must hold whole numbers")
    columns["generation"] = generation.astype(np.int64)
    if DRAWN_COLUMN in columns:
        columns[DRAWN_COLUMN] = np.empty(len(drawn), dtype=object)
        for index, bodies in enumerate(drawn):  # one tuple per generation, not a 2-D array of names
            columns[DRAWN_COLUMN][index] = bodies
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


def _read_solution(path: Path, run_dir: Path | None) -> SavedSolution:
    controller, params, metadata = read_params(path)
    settings, where = metadata.get("config"), f"{path}: config"
    if settings is None and run_dir is not None and (run_dir / CONFIG_FILE).is_file():
        settings, where = read_toml(run_dir / CONFIG_FILE), str(run_dir / CONFIG_FILE)
    settings = {} if settings is None else settings
    if not isinstance(settings, dict):
        raise UserError(f"{where}: must be a table of settings")
    try:
        config = config_from_dict(settings, source=where, resolve_bodies=False)
    except UserError as error:
        raise UserError(f"{where}: {error}") from None
    named = settings.get("run", {}).get("controller")
    if named is not None and named != controller.name:
        raise UserError(
            f"{path}: holds {controller.name} parameters but its run was configured for {named!r}"
        )
    return SavedSolution(path=path, controller=controller, params=params, simulation=config.judge_simulation,
                         fitness=config.fitness, training_bodies=config.run.bodies, metadata=metadata,
                         training_simulation=config.simulation)
