"""Experiment trackers (docs/trackers.md): TensorBoard, MLflow and Weights & Biases, each an
``Observer`` of a training run, as the run directory and the progress display are.

    decloco train --log tensorboard,mlflow --log wandb ...     or     [run] log = ["tensorboard"]

A tracker is one class here and one line of ``TRACKERS``. It writes inside the run directory
(RUN/tensorboard/, RUN/mlflow/, RUN/wandb/) unless the library's own environment variable
points elsewhere (MLFLOW_TRACKING_URI, WANDB_MODE), and it logs, per generation (the step is
the generation): the fitness statistics, the physics steps (per generation, in total, per
second), the per-body terms of the generation's best solution and, when the generation has
them, the centre's perturbed checks; the config once; at the end, the selection, best.json and
the learning-curve figure (``decloco plot``'s Fig. 6).

Resume (``decloco train --resume``, after a kill -9 too) leaves every tracker with each
generation exactly once. The run directory hears of a generation first (its CSV row is on
disk, and so is its checkpoint when one is due) and the trackers after it, so at a restart a
tracker may lack generations the checkpoint has (killed in between: they are backfilled from
generations.csv) or hold generations past the checkpoint (``[run] checkpoint_every`` > 1:
the resumed run computes them again, bit for bit, wall time aside). Each tracker reads back
what it holds before it writes: TensorBoard discards from the first generation it must write
again (``purge_step``); MLflow and W&B cannot delete a logged step, so they keep the steps
they hold and log only the others.
"""

from __future__ import annotations

import contextlib
import importlib
import json
import logging
import math
import os
import re
import shutil
import struct
import sys
import tempfile
import time
import uuid
import zlib
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

from decloco.atomic import atomic_write_text
from decloco.errors import RunStopped, UserError
from decloco.evolution.config import Config
from decloco.evolution.records import LOGGED_TERMS, GenerationStats, Observer, RunInfo
from decloco.evolution.rundir import BEST_FILE, CONFIG_FILE, CSV_FILE, DRAWN_COLUMN, SELECTED_KIND
from decloco.reporting.figures import kinetics_figure, save_figure
from decloco.reporting.runs import read_generations

INSTALL = "pip install 'decloco[trackers]'"
MARKER = "generation"  # logged last in each generation's batch: its presence means the whole batch is there
SELECTION = "selection/fitness"  # logged last at the end of a run: the same for the end's batch
FIGURE = "fig6_kinetics"  # the learning curve, as decloco plot names it
RUN_RECORD = "run.json"  # the id of the tracker's run, in the tracker's folder of the run directory


def physics_steps_per_generation(config: Config) -> int:
    """Physics steps of one generation: every solution on every body of the plan, each repeat
    (the count ``GenerationStats.physics_steps`` reports, which generations.csv does not keep)."""
    bodies = config.run.bodies_per_generation or len(config.bodies())
    return config.run.popsize * bodies * config.fitness.repeats * config.simulation.steps


def flat_config(config: Config) -> dict[str, object]:
    """The config as ``section.key`` -> a plain value (lists joined by commas)."""
    flat: dict[str, object] = {}
    for section, values in config.as_dict().items():
        for key, value in values.items():
            flat[f"{section}.{key}"] = ",".join(map(str, value)) if isinstance(value, (list, tuple)) else value
    return flat


def _key(name: str) -> str:
    """A body name as a metric-name part (MLflow accepts word characters, '.', '-', '/' and ' ')."""
    return re.sub(r"[^\w.\-]", "_", name)


def generation_metrics(stats: GenerationStats, body_names: Sequence[str], slots: bool, total_steps: int) -> dict[str, float]:
    """What a tracker logs for one generation, the marker last."""
    metrics = {f"fitness/{name}": float(getattr(stats, name))
               for name in ("best", "median", "mean", "worst", "best_ever", "stdev_norm")}
    metrics.update({"physics/steps": float(stats.physics_steps), "physics/steps_total": float(total_steps),
                    "physics/steps_per_second": float(stats.steps_per_second),
                    "physics/wall_seconds": float(stats.wall_seconds),
                    "physics/floor_episodes": float(stats.floor_episodes)})
    for name in (stats.bodies if slots else body_names):
        for term in LOGGED_TERMS:
            metrics[f"best/{_key(name)}/{term}"] = float(stats.best_solution.terms[name][term])
    measure = stats.center_measure
    if measure is not None:
        metrics["center/fitness"] = float(measure.fitness[0])
        metrics["center/displacement_x"] = measure.mean_median_displacement(0)
        for name, terms in measure.bodies.items():
            median, p10, p90 = (float(values[0]) for values in terms["displacement_x"])
            metrics.update({f"center/{_key(name)}/displacement_x_median": median,
                            f"center/{_key(name)}/displacement_x_p10": p10,
                            f"center/{_key(name)}/displacement_x_p90": p90})
    metrics[MARKER] = float(stats.generation)
    return metrics


def csv_metrics(columns: dict, row: int, body_names: Sequence[str], per_generation: int) -> dict[str, float]:
    """The same for row ``row`` of generations.csv (``reporting.runs.read_generations``), for a
    generation a tracker missed: what the CSV keeps (not the centre's per-body spread)."""
    generation = int(columns["generation"][row])

    def cell(name: str) -> float:
        return float(columns[name][row])

    metrics = {f"fitness/{name}": cell(name) for name in ("best", "median", "mean", "worst", "best_ever", "stdev_norm")}
    wall = cell("wall_seconds")
    metrics.update({"physics/steps": float(per_generation), "physics/steps_total": float(generation * per_generation),
                    "physics/steps_per_second": per_generation / wall if wall > 0 else math.nan,
                    "physics/wall_seconds": wall, "physics/floor_episodes": cell("floor_episodes")})
    if DRAWN_COLUMN in columns:
        bodies = [(name, f"slot{slot}") for slot, name in enumerate(columns[DRAWN_COLUMN][row], start=1)]
    else:
        bodies = [(name, name) for name in body_names]
    for name, column in bodies:
        for term in LOGGED_TERMS:
            metrics[f"best/{_key(name)}/{term}"] = cell(f"{column}_{term}")
    if "center_fitness" in columns and math.isfinite(cell("center_fitness")):
        metrics["center/fitness"] = cell("center_fitness")
        metrics["center/displacement_x"] = cell("center_displacement_x")
    metrics[MARKER] = float(generation)
    return metrics


def _first_line(error: BaseException) -> str:
    lines = str(error).strip().splitlines()
    return f"{type(error).__name__}: {lines[0][:200]}" if lines else type(error).__name__


class Tracker(Observer):
    """One tracker of one run. A subclass says how to open its store and what it holds there
    (``open``), how to write one generation durably (``write``), the end of the run
    (``write_end``, ``has_end``) and how to close (``close``); ``rewrites`` when it can discard
    what it holds from a step on (``restart``)."""

    name = ""
    rewrites = False
    videos = False  # the tracker keeps files: it gets the selected model's gait as a video (gait_video)

    def started(self, info: RunInfo) -> None:
        self.path, self.config = info.path, info.config
        self.body_names = [body.name for body in info.config.bodies()]
        self.slots = bool(info.config.run.bodies_per_generation)
        self.per_generation = physics_steps_per_generation(info.config)
        self.total_steps = info.done * self.per_generation
        self.opened = False
        with self._guard("open its files in"):
            held = self.open(info)
            self.opened = True
            prefix = 0
            while prefix + 1 in held:
                prefix += 1
            if self.rewrites:  # discard from the first generation not held whole, or past the checkpoint
                first = min(prefix, info.done) + 1
                self.restart(first)
                held = {generation for generation in held if generation < first}
            self.held = held
            missing = [generation for generation in range(1, info.done + 1) if generation not in held]
            if missing:
                columns = read_generations(info.path / CSV_FILE)
                rows = {int(generation): index for index, generation in enumerate(columns["generation"])}
                for generation in missing:
                    self.write(generation, csv_metrics(columns, rows[generation], self.body_names, self.per_generation))

    def generation(self, stats: GenerationStats) -> None:
        self.total_steps += stats.physics_steps
        if stats.generation in self.held:  # logged before a restart, and computed again exactly since
            return
        with self._guard(f"log generation {stats.generation} to"):
            self.write(stats.generation, generation_metrics(stats, self.body_names, self.slots, self.total_steps))

    def finished(self, info: RunInfo, completed: bool) -> None:
        if not getattr(self, "opened", False):
            return
        try:
            with self._guard("finish in"):
                if completed:
                    document = _selection(info.path)
                    if document is not None and not self.has_end(int(document["generation"])):
                        self._end(document)
        finally:
            self.opened = False
            try:
                self.close(completed)
            except Exception as error:
                if completed:
                    raise RunStopped(self._stopped("close its files in", error)) from None

    def _end(self, document: dict) -> None:
        label = f"{self.path.name} ({self.config.run.controller})"
        figure = kinetics_figure(read_generations(self.path / CSV_FILE), f"Fitness kinetics: {label}")
        with tempfile.TemporaryDirectory(prefix="decloco-figures-") as folder:
            (png,) = save_figure(figure, Path(folder) / FIGURE, formats=("png",))
            self.write_end(int(document["generation"]), document, figure, png)
        if self.videos:
            video = gait_video(self.path, self.config)
            if video is not None:
                self.write_video(int(document["generation"]), video)

    @contextlib.contextmanager
    def _guard(self, what: str) -> Iterator[None]:
        """A library's error as one line that says how to go on (a UserError passes as it is)."""
        try:
            yield
        except UserError:
            raise
        except Exception as error:
            raise RunStopped(self._stopped(what, error)) from None

    def _stopped(self, what: str, error: BaseException) -> str:
        return (f"{self.name}: cannot {what} {self.path} ({_first_line(error)}): the run stopped; its generations "
                f"are safe in {self.path}; continue with decloco train --resume {self.path} (the tracker is "
                f"caught up from {CSV_FILE})")

    # What a subclass provides.
    def open(self, info: RunInfo) -> set[int]:
        """Open the store; the generations it holds whole (their marker logged)."""
        raise NotImplementedError

    def restart(self, first: int) -> None:
        """(``rewrites``) discard everything held from generation ``first`` on."""

    def write(self, generation: int, metrics: dict[str, float]) -> None:
        raise NotImplementedError

    def has_end(self, generation: int) -> bool:
        return False

    def write_end(self, generation: int, document: dict, figure, png: Path) -> None:
        raise NotImplementedError

    def write_video(self, generation: int, video: Path) -> None:
        """(``videos``) keep ``video``, the gait of the run's selected model."""

    def close(self, completed: bool) -> None:
        pass


VIDEO_SIZE, VIDEO_FPS = (320, 240), 15.0  # small: a look at the gait, not decloco render's film


def gait_video(run: Path, config: Config) -> Path | None:
    """The selected model (best.json) on the run's first training body, filmed once into the run
    directory (``gait-BODY.mp4``; every tracker of the run keeps the same file), on the judge's
    physics. None, with one line on stderr, where OpenGL cannot draw here (a server without EGL
    or OSMesa): the run is not stopped for a video, which ``decloco render`` can make later."""
    from decloco.reporting.runs import load_solution
    from decloco.reporting.video import render_video

    body = config.bodies()[0]
    output = run / f"gait-{body.name}.mp4"
    if output.is_file():
        return output
    solution = load_solution(run)
    try:
        render_video(solution.controller, solution.params, body, output, simulation=solution.simulation,
                     size=VIDEO_SIZE, fps=VIDEO_FPS)
    except Exception as error:  # no OpenGL context here: say so and go on
        print(f"decloco: no video of the gait for the trackers ({_first_line(error)}); "
              f"decloco render {run} --body {body.name} -o gait.mp4 films it", file=sys.stderr)
        return None
    return output


def _selection(path: Path) -> dict | None:
    """best.json when it is the end-of-run selection, else None."""
    try:
        document = json.loads((path / BEST_FILE).read_text())
    except (OSError, ValueError):
        return None
    return document if document.get("kind") == SELECTED_KIND else None


def _read_record(folder: Path) -> dict:
    try:
        return json.loads((folder / RUN_RECORD).read_text())
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as error:
        raise UserError(f"{folder / RUN_RECORD}: unreadable ({_first_line(error)}); it names the tracker's run") from None


def _write_record(folder: Path, record: dict) -> None:
    atomic_write_text(folder / RUN_RECORD, json.dumps(record, indent=1) + "\n")


def _quiet(*names: str) -> None:
    for name in names:
        logging.getLogger(name).setLevel(logging.WARNING)


def _markdown_config(config: Config) -> str:
    rows = "\n".join(f"| {key} | {value} |" for key, value in flat_config(config).items())
    return f"| setting | value |\n| --- | --- |\n{rows}"


def _markdown_selection(document: dict) -> str:
    lines = [f"best.json: the {document.get('selected')} (perturbed training fitness {document.get('fitness'):.6g})",
             "", "| candidate | perturbed fitness |", "| --- | --- |"]
    lines += [f"| {candidate.get('candidate')} | {candidate.get('fitness'):.6g} |"
              for candidate in document.get("candidates", [])]
    return "\n".join(lines)


# --- TensorBoard ---------------------------------------------------------------------------------


class TensorBoardTracker(Tracker):
    """RUN/tensorboard/: event files of ``torch.utils.tensorboard.SummaryWriter``. A restart
    writes ``purge_step`` = the first generation to write again, so TensorBoard's readers drop
    what an earlier session logged from there on (and its data server, which keeps the last
    record of a step, agrees): generations past the checkpoint, and one a kill cut in half."""

    name = "tensorboard"
    rewrites = True

    def open(self, info: RunInfo) -> set[int]:
        self.folder = info.path / "tensorboard"
        self.ends: set[int] = set()
        self.new = not any(self.folder.glob("events.out.tfevents.*"))
        if self.new:
            return set()
        from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

        _quiet("tensorboard")
        events = EventAccumulator(str(self.folder), size_guidance={"scalars": 0, "images": 1, "tensors": 1})
        events.Reload()
        scalars = set(events.Tags()["scalars"])
        held = {event.step for event in events.Scalars(MARKER)} if MARKER in scalars else set()
        self.ends = {event.step for event in events.Scalars(SELECTION)} if SELECTION in scalars else set()
        return held

    def restart(self, first: int) -> None:
        from torch.utils.tensorboard import SummaryWriter

        # A START at step 1 on a new run too: a reader that ignores a run's first START honours the next.
        self.writer = SummaryWriter(str(self.folder), purge_step=first, max_queue=10_000, flush_secs=3600)
        self.ends = {step for step in self.ends if step < first}
        if self.new:
            self.writer.add_text("config", _markdown_config(self.config), 0)
            self.writer.flush()

    def write(self, generation: int, metrics: dict[str, float]) -> None:
        for key, value in metrics.items():  # the marker last
            self.writer.add_scalar(key, value, generation)
        self.writer.flush()

    def has_end(self, generation: int) -> bool:
        return generation in self.ends

    def write_end(self, generation: int, document: dict, figure, png: Path) -> None:
        import numpy as np

        figure.canvas.draw()
        image = np.asarray(figure.canvas.buffer_rgba())[..., :3]
        self.writer.add_image(f"figures/{FIGURE}", image, generation, dataformats="HWC")
        self.writer.add_text("selection", _markdown_selection(document), generation)
        text = (self.path / BEST_FILE).read_text()
        self.writer.add_text(BEST_FILE, "    " + text.replace("\n", "\n    "), generation)  # a code block
        self.writer.add_scalar(SELECTION, float(document["fitness"]), generation)
        self.writer.flush()
        self.ends.add(generation)

    def close(self, completed: bool) -> None:
        if getattr(self, "writer", None) is not None:
            self.writer.close()
            self.writer = None


# --- MLflow --------------------------------------------------------------------------------------


class MlflowTracker(Tracker):
    """RUN/mlflow/: a SQLite store (mlflow.db) and its artifacts, unless MLFLOW_TRACKING_URI
    names another store; RUN/mlflow/run.json names the run, which a resume reopens. A
    generation is one ``log_batch``, one transaction: there whole or not at all. At a restart
    the history of the marker metric says which generations the run holds."""

    name = "mlflow"
    videos = True

    def open(self, info: RunInfo) -> set[int]:
        _quiet("alembic", "mlflow")
        from mlflow.entities import Param
        from mlflow.tracking import MlflowClient

        self.folder = info.path / "mlflow"
        self.folder.mkdir(exist_ok=True)
        record = _read_record(self.folder)
        if record.get("tracking_uri", "") is None and not (self.folder / "mlflow.db").exists():
            record = {}  # the run directory's own store is gone: a new MLflow run, caught up from the CSV
        if "tracking_uri" not in record:  # a new run: MLFLOW_TRACKING_URI's store, else the run directory's own
            record["tracking_uri"] = os.environ.get("MLFLOW_TRACKING_URI") or None
        local = record["tracking_uri"] is None  # found again wherever the run directory is now
        self.client = MlflowClient(tracking_uri=record["tracking_uri"] or
                                   f"sqlite:///{(self.folder / 'mlflow.db').resolve()}")
        self.run_id = record.get("run_id") or self._find(record.get("token"))
        if self.run_id is None:
            record["token"] = record.get("token") or uuid.uuid4().hex  # on disk before the run exists
            _write_record(self.folder, record)
            self.run_id = self.client.create_run(
                self._experiment(local), run_name=info.path.name,
                tags={"decloco.token": record["token"], "decloco.run_directory": str(info.path.resolve())},
            ).info.run_id
            record["run_id"] = self.run_id
            _write_record(self.folder, record)
        run = self.client.get_run(self.run_id)
        if not run.data.params:  # the config once, as flat parameters (MLflow's cannot change)
            params = [Param(key, str(value)[:6000]) for key, value in flat_config(info.config).items()]
            for start in range(0, len(params), 100):
                self.client.log_batch(self.run_id, params=params[start:start + 100])
        self.client.update_run(self.run_id, status="RUNNING")
        self.client.log_artifact(self.run_id, str(info.path / CONFIG_FILE))  # the config of this session
        self.ends = {metric.step for metric in self.client.get_metric_history(self.run_id, SELECTION)}
        return {metric.step for metric in self.client.get_metric_history(self.run_id, MARKER)}

    def _experiment(self, local: bool) -> str:
        name = os.environ.get("MLFLOW_EXPERIMENT_NAME", "decloco")
        experiment = self.client.get_experiment_by_name(name)
        if experiment is not None:
            return experiment.experiment_id
        location = (self.folder / "artifacts").resolve().as_uri() if local else None
        return self.client.create_experiment(name, artifact_location=location)

    def _find(self, token: str | None) -> str | None:
        """The run made with ``token`` (a kill may have come between making it and recording its id)."""
        if not token:
            return None
        experiments = [experiment.experiment_id for experiment in self.client.search_experiments()]
        runs = experiments and self.client.search_runs(experiments, f"tags.`decloco.token` = '{token}'", max_results=1)
        return runs[0].info.run_id if runs else None

    def write(self, generation: int, metrics: dict[str, float]) -> None:
        from mlflow.entities import Metric

        now = int(time.time() * 1000)
        self.client.log_batch(self.run_id, metrics=[Metric(key, value, now, generation) for key, value in metrics.items()])

    def has_end(self, generation: int) -> bool:
        return generation in self.ends

    def write_end(self, generation: int, document: dict, figure, png: Path) -> None:
        from mlflow.entities import Metric, RunTag

        self.client.log_artifact(self.run_id, str(self.path / BEST_FILE))
        self.client.log_artifact(self.run_id, str(png), "figures")
        self.client.log_batch(self.run_id, tags=[RunTag("decloco.selected", str(document.get("selected")))],
                              metrics=[Metric(SELECTION, float(document["fitness"]), int(time.time() * 1000), generation)])
        self.ends.add(generation)

    def write_video(self, generation: int, video: Path) -> None:
        self.client.log_artifact(self.run_id, str(video), "videos")

    def close(self, completed: bool) -> None:
        self.client.set_terminated(self.run_id, "FINISHED" if completed else "KILLED")


# --- Weights & Biases ----------------------------------------------------------------------------

WANDB_BLOCK = 32768  # the .wandb transaction log: LevelDB's log format in blocks of this size
WANDB_HEADER = 7  # ":W&B", a two-byte magic and a version byte
WANDB_FLUSH_SECONDS = 1.0  # W&B's service writes the .wandb file this often (its default, 15 s, loses more to a kill)


def wandb_records(path: Path) -> Iterator[bytes]:
    """The records of a .wandb transaction log (each a serialised ``wandb_internal_pb2.Record``),
    up to the first one a kill left torn. wandb 0.31 has no Python reader of these files any more
    (its writer is the Go wandb-core): the framing is LevelDB's log format, checksums zlib's crc32."""
    data = path.read_bytes()
    if data[:4] != b":W&B":
        return
    position, pending = WANDB_HEADER, b""
    while position + 7 <= len(data):
        left = WANDB_BLOCK - position % WANDB_BLOCK
        if left < 7:  # a block's tail too short for a header is padding
            position += left
            continue
        checksum, length, kind = struct.unpack("<IHB", data[position:position + 7])
        chunk = data[position + 7:position + 7 + length]
        if kind == 0 or len(chunk) < length or zlib.crc32(chunk, zlib.crc32(bytes([kind]))) != checksum:
            return
        position += 7 + length
        if kind == 1:
            yield chunk
        elif kind == 2:
            pending = chunk
        elif kind == 3:
            pending += chunk
        elif kind == 4:
            yield pending + chunk


def wandb_history(folder: Path, run_id: str) -> Iterator[dict[str, object]]:
    """Every history row (step, and each key's value) logged locally for run ``run_id`` under
    ``folder`` (RUN/wandb/), session after session."""
    from wandb.proto import wandb_internal_pb2

    for log in sorted(folder.glob(f"*-{run_id}/run-{run_id}.wandb")):
        for data in wandb_records(log):
            record = wandb_internal_pb2.Record()
            record.ParseFromString(data)
            if record.WhichOneof("record_type") == "history":
                yield {item.key or "/".join(item.nested_key): json.loads(item.value_json)
                       for item in record.history.item}


class WandbTracker(Tracker):
    """RUN/wandb/: W&B's own files, offline unless WANDB_MODE says otherwise (``wandb sync
    RUN/wandb/offline-run-*`` uploads them, session after session, as one run);
    RUN/wandb/run.json holds the run's id, which every session reuses (``resume="allow"``). A
    generation is one committed history row; at a restart the rows in the local transaction
    logs say which generations the run holds, and steps only go up."""

    name = "wandb"
    videos = True

    def open(self, info: RunInfo) -> set[int]:
        import wandb

        self.folder = info.path / "wandb"
        self.folder.mkdir(exist_ok=True)
        record = _read_record(self.folder)
        if not record.get("id"):
            record["id"] = uuid.uuid4().hex[:12]
            _write_record(self.folder, record)
        held = {int(row["_step"]) for row in wandb_history(self.folder, record["id"]) if MARKER in row}
        settings = wandb.Settings(console="off", silent=True, x_disable_stats=True, x_disable_meta=True,
                                  disable_git=True, x_save_requirements=False, save_code=False,
                                  x_transaction_log_flush_interval=WANDB_FLUSH_SECONDS)
        self.run = wandb.init(project=os.environ.get("WANDB_PROJECT", "decloco"), name=info.path.name,
                              id=record["id"], resume="allow", dir=str(info.path),
                              mode=os.environ.get("WANDB_MODE", "offline"), config=info.config.as_dict(),
                              settings=settings)
        return held

    def write(self, generation: int, metrics: dict[str, float]) -> None:
        self.run.log(metrics, step=generation, commit=True)

    def write_end(self, generation: int, document: dict, figure, png: Path) -> None:
        self.run.summary.update({SELECTION: float(document["fitness"]), "selection/selected": document.get("selected"),
                                 "selection/generation": generation})
        files = Path(self.run.dir)
        for source in (self.path / BEST_FILE, self.path / CONFIG_FILE, png):
            shutil.copyfile(source, files / source.name)
            self.run.save(str(files / source.name), base_path=str(files), policy="now")

    def write_video(self, generation: int, video: Path) -> None:
        files = Path(self.run.dir)
        shutil.copyfile(video, files / video.name)
        self.run.save(str(files / video.name), base_path=str(files), policy="now")

    def close(self, completed: bool) -> None:
        self.run.finish(exit_code=0 if completed else 1)


# --- the table -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class TrackerKind:
    name: str  # what --log and [run] log say
    tracker: type[Tracker]
    modules: tuple[str, ...]  # what must import for it to run
    folder: str  # where its files go in the run directory


TRACKERS = {kind.name: kind for kind in (
    TrackerKind("tensorboard", TensorBoardTracker, ("tensorboard", "torch.utils.tensorboard"), "tensorboard"),
    TrackerKind("mlflow", MlflowTracker, ("mlflow",), "mlflow"),
    TrackerKind("wandb", WandbTracker, ("wandb",), "wandb"),
)}


def check_trackers(names: Sequence[str]) -> None:
    """UserError (one line) for a name no tracker has, or a tracker whose library does not import."""
    for name in names:
        if name not in TRACKERS:
            raise UserError(f"[run] log: unknown tracker {name!r} (known: {', '.join(TRACKERS)})")
        for module in TRACKERS[name].modules:
            try:
                importlib.import_module(module)
            except ImportError:
                raise UserError(f"[run] log: {name} needs the {module.split('.')[0]} library, which is not "
                                f"installed: {INSTALL}") from None
            except Exception as error:  # installed but broken (a protobuf of the wrong version, say)
                raise UserError(f"[run] log: {name} needs {module}, which does not import ({_first_line(error)}): "
                                f"{INSTALL}") from None


def make_trackers(names: Sequence[str]) -> tuple[Tracker, ...]:
    """A tracker per name (checked: ``check_trackers``), in the order given."""
    check_trackers(names)
    return tuple(TRACKERS[name].tracker() for name in names)


def recorded_trackers(run: str | Path) -> tuple[str, ...]:
    """The trackers the run directory ``run`` was started with (its checkpoint's ``[run] log``), which
    a resume keeps; () for a run that cannot be read, which the resume then refuses in its own words."""
    from decloco.evolution.rundir import CHECKPOINT_FILE, read_checkpoint

    try:
        return tuple(read_checkpoint(Path(run) / CHECKPOINT_FILE).config.run.log)
    except UserError:
        return ()
