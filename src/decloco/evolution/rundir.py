"""The run directory: what a training run leaves behind (docs/run-directory.md).

::

    config.toml        the resolved config (every setting, all four sections)
    generations.csv    one row per finished generation
    best.json          the model to use: at the end of the run, the candidate (the centre or
                       one of the best samples) with the best perturbed training fitness;
                       until then, the best sample so far. A params file with metadata
    best_sample.json   the best sample ever (the highest fitness of any solution sampled)
    center.json        the search distribution's centre after the last generation
    best_gen150.json   the best of generation [run] read_best_at (150), once reached
    checkpoint.pkl     the state to continue exactly (``decloco train --resume``)

These names and the CSV's columns are the one schema of a run directory: training writes it
here, and reporting (``decloco.reporting.runs``) reads it through the same names.

``RunDirectory`` is an observer of a ``Training``, attached to it as EvoTorch's loggers are to
a searcher: ``started`` makes a new run resumable at once (the generation-0 checkpoint),
``generation`` writes each generation as it finishes (the CSV row is flushed to disk before
anything else) and checkpoints every ``[run] checkpoint_every`` generations, and ``finished``
writes the last state not yet checkpointed (normal end, Ctrl-C or error).
Every whole-file write is atomic (temporary file, then rename), and the checkpoint carries
the CSV rows it covers: a run killed at any moment resumes from its last checkpoint with
exactly the rows that checkpoint had, none duplicated, none missing.
"""

from __future__ import annotations

import csv
import fcntl
import io
import json
import os
import pickle
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from decloco.atomic import atomic_write_bytes, atomic_write_text, remedy, write_error
from decloco.controllers import write_params
from decloco.errors import RunStopped, UserError
from decloco.evolution.config import Config, config_from_dict
from decloco.evolution.records import LOGGED_TERMS, GenerationStats, Observer, PerturbedMeasure, RunInfo, Selection, Solution

CONFIG_FILE = "config.toml"
CSV_FILE = "generations.csv"
BEST_FILE = "best.json"
BEST_SAMPLE_FILE = "best_sample.json"
CENTER_FILE = "center.json"
SELECTED_KIND = "selected"
CHECKPOINT_FILE = "checkpoint.pkl"
LOCK_FILE = ".lock"
CHECKPOINT_FORMAT = "decloco-checkpoint"
CHECKPOINT_VERSION = 1
SUMMARY_COLUMNS = ("generation", "best", "median", "mean", "worst", "best_ever", "stdev_norm")  # then per body
CENTER_COLUMNS = ("center_fitness", "center_displacement_x")  # every [run] center_every generations, else empty
DRAWN_COLUMN = "drawn"  # with [run] bodies_per_generation: the generation's bodies, space-separated


def best_at_file(generation: int) -> str:
    return f"best_gen{generation}.json"


def csv_columns(body_names: list[str], slots: int | None = None) -> list[str]:
    """The header: per training body B its B_term columns; with bodies drawn per generation
    (``slots`` of them), ``drawn`` (their names) and slotI_term for the I-th drawn body."""
    columns = list(SUMMARY_COLUMNS)
    if slots:
        columns.append(DRAWN_COLUMN)
        for slot in range(1, slots + 1):
            columns += [f"slot{slot}_{term}" for term in LOGGED_TERMS]
    else:
        for name in body_names:
            columns += [f"{name}_{term}" for term in LOGGED_TERMS]
    return columns + [*CENTER_COLUMNS, "wall_seconds", "floor_episodes"]


def csv_row(stats: GenerationStats, body_names: list[str], slots: int | None = None) -> list[str]:
    # repr: the shortest text that reads back as the same float, so equal runs give equal files.
    row = [str(stats.generation)] + [repr(v) for v in (stats.best, stats.median, stats.mean, stats.worst,
                                                       stats.best_ever, stats.stdev_norm)]
    if slots:
        row.append(" ".join(stats.bodies))
    for name in stats.bodies if slots else body_names:
        row += [repr(stats.best_solution.terms[name][term]) for term in LOGGED_TERMS]
    measure = stats.center_measure
    if measure is None:
        row += [""] * len(CENTER_COLUMNS)
    else:
        row += [repr(float(measure.fitness[0])), repr(measure.mean_median_displacement(0))]
    return row + [f"{stats.wall_seconds:.3f}", str(stats.floor_episodes)]


@dataclass
class Checkpoint:
    """A checkpoint file's content: the config, the generations done, their CSV rows, the state."""

    config: Config
    generation: int
    rows: list[list[str]]
    state: bytes  # pickled Training.state()
    best_at: Solution | None  # the best of generation [run] read_best_at, once reached


class RunDirectory(Observer):
    """A run directory being written by one training process (it holds the directory's lock).

    checkpointed: the generation of the checkpoint on disk (None: none yet, a new run).
    """

    def __init__(self, path: Path, config: Config, body_names: list[str], rows: list[list[str]],
                 best_at: Solution | None = None, checkpointed: int | None = None):
        self.path = path
        self.config = config
        self.body_names = body_names
        self.rows = rows
        self.best_at = best_at
        self.checkpointed = checkpointed
        self._state: Callable[[], dict] | None = None
        self._pending: tuple[int, bytes] | None = None
        self._lock = _lock(path)

    def attach(self, state: Callable[[], dict]) -> None:
        """Checkpoint what ``state()`` returns (a Training's ``state``) after each generation."""
        self._state = state

    def selected(self, selection: Selection) -> None:
        """best.json becomes the chosen candidate, with every candidate's perturbed numbers."""
        chosen = selection.chosen
        candidate = selection.candidates[chosen]
        measured = [{"candidate": label, **selection.measure.summary(index)}
                    for index, label in enumerate(selection.labels)]
        write_params(
            self.path / BEST_FILE, self.config.controller(), candidate.params, kind=SELECTED_KIND,
            generation=selection.generation, fitness=float(selection.measure.fitness[chosen]), seed=self.config.run.seed,
            selected=selection.labels[chosen], perturbed=measured[chosen], candidates=measured,
            physics=self.physics(), config=self.config.as_dict(),
        )

    def started(self, info: RunInfo) -> None:
        if self.checkpointed is None:  # a new run: the checkpoint of generation 0 makes it resumable at once
            self.checkpoint(0, self._pickled_state())

    def generation(self, stats: GenerationStats) -> None:
        try:
            self.record(stats)
            state = self._pickled_state()
            if stats.generation % self.config.run.checkpoint_every == 0 or stats.generation == self.config.run.generations:
                self.checkpoint(stats.generation, state)
            else:
                self._pending = (stats.generation, state)
        except UserError as error:  # cannot write (a full disk): stop here, resumable from the last checkpoint
            self._pending = None
            raise RunStopped(self._stopped(error)) from None

    def finished(self, info: RunInfo, completed: bool) -> None:
        if self._pending is not None and self._pending[0] > (self.checkpointed or 0):
            try:
                self.checkpoint(*self._pending)
            except UserError as error:
                raise RunStopped(self._stopped(error)) from None

    def _stopped(self, error: UserError) -> str:
        return (f"{error}: the run stopped; {self.path} holds every generation up to its checkpoint "
                f"({self.checkpointed or 0}); {remedy(error)}, then decloco train --resume {self.path}")

    def _pickled_state(self) -> bytes:
        if self._state is None:
            raise RuntimeError("attach the run directory to a training before it runs")
        return pickle.dumps(self._state(), protocol=pickle.HIGHEST_PROTOCOL)

    @classmethod
    def create(cls, path: str | Path, config: Config) -> "RunDirectory":
        """A new run directory; refuses an existing non-empty one (it could be a run to --resume)."""
        path = check_new_run_directory(path)
        try:
            path.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise UserError(f"{path}: cannot create the run directory ({error.strerror or error})") from None
        run = cls(path, config, [body.name for body in config.bodies()], [])
        try:
            run.write_config()
            run._rewrite_csv()
        except BaseException:
            run.close()  # a retry in this process (a notebook) must not find the folder in use by itself
            raise
        return run

    @classmethod
    def resume(cls, path: str | Path) -> tuple["RunDirectory", Checkpoint]:
        """The run directory at ``path``, locked, and its checkpoint; nothing in it is changed yet."""
        path = Path(path)
        if not path.is_dir():
            raise UserError(f"{path}: no such run directory to resume")
        checkpoint = read_checkpoint(path / CHECKPOINT_FILE)
        run = cls(path, checkpoint.config, [body.name for body in checkpoint.config.bodies()], list(checkpoint.rows),
                  checkpoint.best_at, checkpointed=checkpoint.generation)
        return run, checkpoint

    def close(self) -> None:
        if self._lock is not None:
            self._lock.close()
            self._lock = None

    def __enter__(self) -> "RunDirectory":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def write_config(self) -> None:
        atomic_write_text(self.path / CONFIG_FILE, self.config.to_toml())

    def set_config(self, config: Config) -> None:
        """Record a changed config (a resume to more generations, other threads or actors)."""
        self.config = config
        self.write_config()

    def record(self, stats: GenerationStats) -> None:
        """Write one finished generation: its CSV row (on disk before returning), the best files."""
        row = csv_row(stats, self.body_names, self.config.run.bodies_per_generation or None)
        try:
            with open(self.path / CSV_FILE, "a", newline="") as stream:
                csv.writer(stream).writerow(row)
                stream.flush()
                os.fsync(stream.fileno())
        except OSError as error:  # half a row may be on disk: a resume cuts the CSV back to the checkpoint's
            raise write_error(f"{self.path / CSV_FILE}: cannot write ({error.strerror or error})", error) from None
        self.rows.append(row)
        if stats.new_best is not None:
            self.write_best(BEST_FILE, stats.new_best, kind="best ever")
            self.write_best(BEST_SAMPLE_FILE, stats.new_best, kind="best ever")
        if stats.center is not None:
            self.write_center(stats.generation, stats.center, stats.center_measure)
        if stats.generation == self.config.run.read_best_at:
            self.best_at = stats.best_solution
            self._write_best_at()

    def write_best(self, name: str, solution: Solution, *, kind: str) -> None:
        write_params(
            self.path / name, self.config.controller(), solution.params,
            kind=kind, generation=solution.generation, fitness=solution.fitness, seed=self.config.run.seed,
            terms=solution.terms, physics=self.physics(), config=self.config.as_dict(),
        )

    def write_center(self, generation: int, params, measure: PerturbedMeasure | None) -> None:
        extra = {} if measure is None else {"perturbed": measure.summary(0)}
        write_params(self.path / CENTER_FILE, self.config.controller(), params, kind="centre",
                     generation=generation, seed=self.config.run.seed, **extra, physics=self.physics(),
                     config=self.config.as_dict())

    def physics(self) -> dict[str, str]:
        """Which physics each number of a params file is from: "training" for the sampled fitness
        and terms, "judge" for the perturbed measures and the selection ([judge])."""
        return {"training": self.config.simulation.physics, "judge": self.config.judge_simulation.physics}

    def has_selection(self, generation: int) -> bool:
        """Whether best.json is the selection made at the end of ``generation`` generations."""
        try:
            document = json.loads((self.path / BEST_FILE).read_text())
        except (OSError, ValueError):
            return False
        return document.get("kind") == SELECTED_KIND and document.get("generation") == generation

    def rewind(self, best: Solution | None, generation: int) -> None:
        """Bring the files back to the checkpoint at ``generation``: the CSV cut to its rows (a
        crash may have left later rows, or half a row), best.json and best_genN.json as they were
        then, written with the current config."""
        self._rewrite_csv()
        if best is not None:
            if not self.has_selection(generation):  # the selection made at that generation stays
                self.write_best(BEST_FILE, best, kind="best ever")
            self.write_best(BEST_SAMPLE_FILE, best, kind="best ever")
        else:
            (self.path / BEST_FILE).unlink(missing_ok=True)
            (self.path / BEST_SAMPLE_FILE).unlink(missing_ok=True)
        if self.best_at is not None:
            self._write_best_at()
        else:
            (self.path / best_at_file(self.config.run.read_best_at)).unlink(missing_ok=True)

    def _write_best_at(self) -> None:
        self.write_best(best_at_file(self.best_at.generation), self.best_at,
                        kind=f"best of generation {self.best_at.generation}")

    def checkpoint(self, generation: int, state: bytes) -> None:
        """Write the checkpoint for ``generation`` (its state pickled right after that generation)."""
        document = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "config": self.config.as_dict(),
            "generation": generation,
            "rows": self.rows[:generation],
            "state": state,
            "best_at": self.best_at if self.best_at is not None and self.best_at.generation <= generation else None,
        }
        atomic_write_bytes(self.path / CHECKPOINT_FILE, pickle.dumps(document, protocol=pickle.HIGHEST_PROTOCOL))
        self.checkpointed, self._pending = generation, None

    def _rewrite_csv(self) -> None:
        text = io.StringIO(newline="")
        writer = csv.writer(text)
        columns = csv_columns(self.body_names, self.config.run.bodies_per_generation or None)
        writer.writerow(columns)
        writer.writerows(_padded(row, len(columns)) for row in self.rows)
        atomic_write_text(self.path / CSV_FILE, text.getvalue())


def _padded(row: list[str], width: int) -> list[str]:
    """A row of a run begun before the centre columns existed, with those cells empty."""
    missing = width - len(row)
    return row if missing <= 0 else row[:-2] + [""] * missing + row[-2:]


def read_checkpoint(path: Path) -> Checkpoint:
    """The checkpoint at ``path``; UserError (one line) if it is missing or not a decloco checkpoint."""
    if not path.exists():
        if path.parent.is_dir() and never_started(path.parent):
            raise UserError(f"{path.parent}: its training stopped before its first checkpoint, so nothing to resume; "
                            f"start it again with decloco train --out {path.parent}")
        raise UserError(f"{path.parent}: no {path.name} in it, so nothing to resume (is it a decloco run directory?)")
    try:
        document = pickle.loads(path.read_bytes())
    except Exception as error:  # a truncated or foreign file raises many kinds of error
        raise UserError(f"{path}: corrupt checkpoint, cannot resume ({type(error).__name__})") from None
    if not isinstance(document, dict) or document.get("format") != CHECKPOINT_FORMAT:
        raise UserError(f"{path}: not a decloco checkpoint, cannot resume")
    if document.get("version") != CHECKPOINT_VERSION:
        raise UserError(f"{path}: checkpoint version {document.get('version')!r} is not the {CHECKPOINT_VERSION} "
                        "this decloco reads")
    try:
        config = config_from_dict(document["config"], source=str(path))
        rows, generation, state = document["rows"], int(document["generation"]), document["state"]
        best_at = document["best_at"]
    except (KeyError, TypeError, ValueError) as error:
        raise UserError(f"{path}: corrupt checkpoint, cannot resume ({type(error).__name__}: {error})") from None
    if len(rows) != generation or not isinstance(state, bytes):
        raise UserError(f"{path}: corrupt checkpoint, cannot resume (rows do not match generation {generation})")
    if best_at is not None and not isinstance(best_at, Solution):
        raise UserError(f"{path}: corrupt checkpoint, cannot resume (best_at is not a solution)")
    return Checkpoint(config=config, generation=generation, rows=rows, state=state, best_at=best_at)


def check_new_run_directory(path: str | Path, resume: str = "or continue that run with") -> Path:
    """``path`` if a new run may be written there; UserError otherwise. It may be absent or empty,
    or hold what a process that is gone left before its first checkpoint (``never_started``): that
    is no run to resume. ``resume``: how the refusal points to --resume."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise UserError(f"{path} exists and is not a directory: choose another --out for the run directory")
    if not path.exists():
        return path
    entries = [entry.name for entry in path.iterdir()]
    if never_started(path, entries):
        _lock(path).close()  # refused while a live process holds it
    elif entries:
        raise UserError(f"{path} already exists and is not empty: choose another --out, "
                        f"{resume} --resume {path}")
    return path


def never_started(path: Path, entries: list[str] | None = None) -> bool:
    """Whether ``path`` holds only what a training leaves before its checkpoint of generation 0:
    its lock, and perhaps its config and the header of generations.csv (a process stopped between
    taking the lock and that checkpoint). Nothing of it can be resumed, and nothing in it is a
    user's: a new run may take the folder (once no live process holds the lock)."""
    entries = [entry.name for entry in path.iterdir()] if entries is None else entries
    if LOCK_FILE not in entries or not set(entries) <= {LOCK_FILE, CONFIG_FILE, CSV_FILE}:
        return False
    if CSV_FILE not in entries:
        return True
    try:
        lines = [line for line in (path / CSV_FILE).read_text().splitlines() if line.strip()]
    except (OSError, UnicodeDecodeError):
        return False
    return len(lines) <= 1  # the header alone: no generation was written


def _lock(path: Path):
    """Hold an exclusive lock on the run directory for this process's lifetime (released on kill)."""
    try:
        stream = open(path / LOCK_FILE, "a")
    except OSError as error:
        raise UserError(f"{path / LOCK_FILE}: cannot open the run directory's lock ({error.strerror or error})") from None
    try:
        fcntl.flock(stream, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        stream.close()
        raise UserError(f"{path} is in use by another decloco train process") from None
    return stream
