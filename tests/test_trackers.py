"""Experiment trackers (docs/trackers.md): TensorBoard, MLflow and W&B each write their real files
in the run directory, read back here through each library's own reader; a resume after kill -9
leaves every tracker with each generation exactly once, with generations.csv's values.

Every run is the smoke preset (8 solutions, 2 bodies, 0.25 s episodes) on one thread, 3 or 4
generations; the trackers' libraries are the `trackers` extra (`make setup` installs it).
"""

from __future__ import annotations

import csv
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from decloco.evolution import config as config_module
from decloco.evolution import load_config
from decloco.evolution.rundir import RunDirectory, read_checkpoint
from decloco.trackers import TRACKERS, physics_steps_per_generation, wandb_history, wandb_records
from test_faults import kill_at_checkpoint

MISSING = [name for name in ("tensorboard", "mlflow", "wandb") if importlib.util.find_spec(name) is None]
# `make setup` installs the trackers extra; without it only the refusals below can run.
needs_trackers = pytest.mark.skipif(bool(MISSING), reason=f"{', '.join(MISSING)} not installed: "
                                                          "pip install 'decloco[trackers]'")

DECLOCO = [str(Path(sys.executable).with_name("decloco"))]
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")
ALL = ("tensorboard", "mlflow", "wandb")
SMOKE3 = "[run]\ngenerations = 3\nread_best_at = 2\nthreads = 1\n"
SUMMARY = ("best", "median", "mean", "worst", "best_ever", "stdev_norm")
BODIES = ("spider", "gecko")
TERMS = ("fitness", "distance", "movement", "asymmetry", "displacement_x")
ENV = {key: value for key, value in os.environ.items()
       if not key.startswith(("MLFLOW_", "WANDB_"))}  # each tracker's own default: files in the run directory


def train(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([*DECLOCO, "train", *args], capture_output=True, text=True, env=ENV, timeout=timeout)


# --- reading each tracker back through its own library ------------------------------------------


def csv_rows(run: Path) -> list[dict[str, str]]:
    with open(run / "generations.csv", newline="") as stream:
        return list(csv.DictReader(stream))


def tensorboard_series(run: Path) -> dict[str, list[tuple[int, float]]]:
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run / "tensorboard"), size_guidance={"scalars": 0, "images": 0})
    events.Reload()
    series = {tag: [(event.step, event.value) for event in events.Scalars(tag)] for tag in events.Tags()["scalars"]}
    series["images"] = [(event.step, tag) for tag in events.Tags()["images"] for event in events.Images(tag)]
    return series


def mlflow_client(run: Path):
    from mlflow.tracking import MlflowClient

    record = json.loads((run / "mlflow" / "run.json").read_text())
    return MlflowClient(f"sqlite:///{(run / 'mlflow' / 'mlflow.db').resolve()}"), record["run_id"]


def mlflow_series(run: Path) -> dict[str, list[tuple[int, float]]]:
    client, run_id = mlflow_client(run)
    return {key: [(metric.step, metric.value) for metric in sorted(client.get_metric_history(run_id, key),
                                                                    key=lambda metric: (metric.step, metric.timestamp))]
            for key in client.get_run(run_id).data.metrics}


def wandb_id(run: Path) -> str:
    return json.loads((run / "wandb" / "run.json").read_text())["id"]


def wandb_series(run: Path) -> dict[str, list[tuple[int, float]]]:
    series: dict[str, list[tuple[int, float]]] = {}
    for row in wandb_history(run / "wandb", wandb_id(run)):
        for key, value in row.items():
            if not key.startswith("_"):
                series.setdefault(key, []).append((int(row["_step"]), value))
    return series


READERS = {"tensorboard": tensorboard_series, "mlflow": mlflow_series, "wandb": wandb_series}


def assert_every_generation_once(run: Path, name: str, *, live: tuple[int, ...]) -> dict:
    """``name``'s record of ``run`` against generations.csv: every logged series has each
    generation once, with the CSV's values (TensorBoard keeps float32); the centre's per-body
    spread (not in the CSV) for the generations in ``live`` at least."""
    series = READERS[name](run)
    rows = csv_rows(run)
    generations = [int(row["generation"]) for row in rows]
    assert [step for step, _ in series["generation"]] == generations, name
    tolerance = 1e-6 if name == "tensorboard" else 0.0
    steps = 8 * 2 * 2 * 250  # smoke: popsize x bodies x repeats x physics steps of a 0.25-s episode
    assert physics_steps_per_generation(load_config(preset="smoke")) == steps
    expected = {"physics/steps": [steps] * len(rows), "physics/steps_total": [g * steps for g in generations],
                "physics/floor_episodes": [float(row["floor_episodes"]) for row in rows]}
    expected.update({f"fitness/{key}": [float(row[key]) for row in rows] for key in SUMMARY})
    expected.update({f"best/{body}/{term}": [float(row[f"{body}_{term}"]) for row in rows]
                     for body in BODIES for term in TERMS})
    expected["center/fitness"] = [float(row["center_fitness"]) for row in rows]  # smoke: every generation
    expected["center/displacement_x"] = [float(row["center_displacement_x"]) for row in rows]
    for key, values in expected.items():
        assert [step for step, _ in series[key]] == generations, (name, key)
        assert [value for _, value in series[key]] == pytest.approx(values, rel=tolerance, abs=tolerance), (name, key)
    for body in BODIES:
        for stat in ("median", "p10", "p90"):
            logged = [step for step, _ in series[f"center/{body}/displacement_x_{stat}"]]
            assert len(logged) == len(set(logged)) and set(live) <= set(logged) <= set(generations), (name, body, logged)
    best = json.loads((run / "best.json").read_text())
    if name != "wandb":  # W&B keeps the selection in the run's summary, not its history
        assert series["selection/fitness"] == [(best["generation"], pytest.approx(best["fitness"], rel=tolerance))]
    return series


# --- one run, all three at once -----------------------------------------------------------------


@pytest.fixture(scope="module")
def tracked(tmp_path_factory) -> Path:
    """A 3-generation smoke run logging to all three trackers (--log repeated and comma-separated),
    then resumed once more with nothing left to do (--log naming one of its trackers again)."""
    folder = tmp_path_factory.mktemp("trackers")
    (folder / "smoke3.toml").write_text(SMOKE3)
    run = folder / "run"
    done = train("--preset", "smoke", "--config", str(folder / "smoke3.toml"), "--out", str(run),
                 "--log", "tensorboard", "--log", "mlflow,wandb")
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip() == ""  # the libraries' chatter kept off the terminal
    again = train("--resume", str(run), "--log", "tensorboard")
    assert again.returncode == 0 and "nothing to do" in again.stdout, again.stderr
    return run


def test_the_trackers_table_is_the_configs_list_of_names():
    assert tuple(TRACKERS) == config_module.TRACKERS == ALL


@needs_trackers
def test_tensorboard_logs_every_generation_and_the_end(tracked):
    series = assert_every_generation_once(tracked, "tensorboard", live=(1, 2, 3))
    assert series["images"] == [(3, "figures/fig6_kinetics")]
    assert [path.name.startswith("events.out.tfevents.") for path in (tracked / "tensorboard").iterdir()] == [True, True]


@needs_trackers
def test_mlflow_logs_every_generation_the_config_and_the_artifacts(tracked):
    assert_every_generation_once(tracked, "mlflow", live=(1, 2, 3))
    client, run_id = mlflow_client(tracked)
    found = client.get_run(run_id)
    assert found.info.status == "FINISHED" and found.info.run_name == tracked.name
    assert found.data.params["run.popsize"] == "8" and found.data.params["run.bodies"] == "spider,gecko"
    assert found.data.params["run.log"] == "tensorboard,mlflow,wandb"
    assert found.data.tags["decloco.selected"] == json.loads((tracked / "best.json").read_text())["selected"]
    artifacts = {item.path for item in client.list_artifacts(run_id)} | {item.path for item in client.list_artifacts(run_id, "figures")}
    assert {"best.json", "config.toml", "figures/fig6_kinetics.png"} <= artifacts
    videos = [item.path for item in client.list_artifacts(run_id, "videos")]
    assert videos == ["videos/gait-spider.mp4"]  # the selected model's gait on the first training body
    assert (tracked / "gait-spider.mp4").stat().st_size > 0
    stored = Path(client.download_artifacts(run_id, "best.json", str(tracked.parent)))
    assert stored.read_text() == (tracked / "best.json").read_text()
    assert (tracked / "mlflow" / "artifacts").is_dir()  # the artifacts stay in the run directory


@needs_trackers
def test_wandb_logs_every_generation_offline_and_the_files(tracked):
    assert_every_generation_once(tracked, "wandb", live=(1, 2, 3))
    identity = wandb_id(tracked)
    sessions = sorted((tracked / "wandb").glob(f"offline-run-*-{identity}"))
    assert len(sessions) >= 1
    from wandb.proto import wandb_internal_pb2

    for session in sessions:  # read to the end: every record's checksum holds, the last is the run's exit
        kinds = []
        for data in wandb_records(session / f"run-{identity}.wandb"):
            record = wandb_internal_pb2.Record()
            record.ParseFromString(data)
            kinds.append(record.WhichOneof("record_type"))
        assert kinds[0] == "header" and kinds[-1] == "exit", kinds
    files = {path.name for path in (sessions[0] / "files").iterdir()}
    assert {"best.json", "config.toml", "fig6_kinetics.png", "gait-spider.mp4"} <= files


# --- refusals: one line, nothing written --------------------------------------------------------


@pytest.mark.parametrize("flags, message", [
    (("--log", "tensorbord"), "--log: [run] log: unknown tracker 'tensorbord' (known: tensorboard, mlflow, wandb)"),
    (("--log", "mlflow,comet"), "--log: [run] log: unknown tracker 'comet' (known: tensorboard, mlflow, wandb)"),
])
def test_an_unknown_tracker_is_refused_in_one_line(flags, message, tmp_path, run_cli):
    code, _, stderr = run_cli("train", "--preset", "smoke", "--out", str(tmp_path / "run"), *flags)
    assert code == 1 and stderr.strip().splitlines() == [f"decloco: error: {message}"]
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("text, message", [
    ('[run]\nlog = ["wandb", "neptune"]\n', "[run] log: unknown tracker 'neptune' (known: tensorboard, mlflow, wandb)"),
    ('[run]\nlog = "tensorboard"\n', "[run] log must be a list of strings, got 'tensorboard'"),
])
def test_a_bad_log_in_a_config_file_is_refused_in_one_line(text, message, tmp_path, run_cli):
    config = tmp_path / "bad.toml"
    config.write_text(text)
    code, _, stderr = run_cli("train", "--preset", "smoke", "--config", str(config), "--out", str(tmp_path / "run"))
    assert code == 1 and stderr.strip().splitlines() == [f"decloco: error: {message}"]
    assert not (tmp_path / "run").exists()


@pytest.mark.parametrize("name", ALL)
def test_a_tracker_whose_library_is_missing_is_refused_in_one_line(name, monkeypatch, tmp_path, run_cli):
    monkeypatch.setitem(sys.modules, name, None)  # `import name` now fails as if it were not installed
    code, _, stderr = run_cli("train", "--preset", "smoke", "--log", name, "--out", str(tmp_path / "run"))
    assert code == 1 and stderr.strip().splitlines() == [
        f"decloco: error: --log: [run] log: {name} needs the {name} library, which is not installed: "
        "pip install 'decloco[trackers]'"]
    assert not (tmp_path / "run").exists()


def test_resume_keeps_the_runs_trackers_and_adds_none(tmp_path, run_cli):
    with RunDirectory.create(tmp_path / "run", load_config(preset="smoke")) as run:  # a run without trackers
        run.checkpoint(0, b"")
    code, _, stderr = run_cli("train", "--resume", str(tmp_path / "run"), "--log", "wandb")
    assert code == 1 and stderr.strip().splitlines() == [
        f"decloco: error: --log: --resume keeps the trackers {tmp_path / 'run'} was started with (none); "
        "it cannot add wandb"]


# --- resume after kill -9 -----------------------------------------------------------------------


@needs_trackers
def test_kill_9_mid_run_then_resume_leaves_each_generation_once_in_every_tracker(tmp_path):
    config = tmp_path / "smoke3.toml"
    config.write_text(SMOKE3 + f"log = {json.dumps(list(ALL))}\n")  # [run] log in the config file this time
    run = tmp_path / "killed"
    process = subprocess.Popen([*DECLOCO, "train", "--preset", "smoke", "--config", str(config), "--out", str(run)],
                               stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=ENV, start_new_session=True)
    kill_at_checkpoint(process, run, 1)  # the training and its W&B service, wherever they were
    assert process.returncode == -signal.SIGKILL, process.stderr.read().decode()
    resumed = train("--resume", str(run))  # no --log: the run's own trackers
    assert resumed.returncode == 0, resumed.stderr
    assert len(csv_rows(run)) == 3
    for name in ALL:
        assert_every_generation_once(run, name, live=(3,))


KILLER = textwrap.dedent("""
    # Train or resume a run with its trackers and a process-group kill -9 at generation AT,
    # either BEFORE the trackers hear of it (the run directory has written and checkpointed it)
    # or AFTER (they have logged it, the run directory has written it but not checkpointed it).
    import os, signal, sys
    from decloco.evolution import load_config
    from decloco.evolution.records import Observer
    from decloco.evolution.runner import resume, train
    from decloco.trackers import make_trackers

    class Kill(Observer):
        def generation(self, stats):
            if stats.generation == int(sys.argv[4]):
                os.killpg(os.getpgid(0), signal.SIGKILL)

    command, run, where = sys.argv[1:4]
    if command == "train":
        config = load_config(preset="smoke", config_file=sys.argv[5])
        trackers = make_trackers(config.run.log)
        train(config, run, observers=(Kill(), *trackers) if where == "before" else (*trackers, Kill()))
    else:
        from decloco.evolution.rundir import read_checkpoint
        trackers = make_trackers(read_checkpoint(__import__("pathlib").Path(run) / "checkpoint.pkl").config.run.log)
        resume(run, observers=(Kill(), *trackers) if where == "before" else (*trackers, Kill()))
""")


@needs_trackers
def test_kills_on_either_side_of_the_trackers_then_resume_leave_each_generation_once(tmp_path):
    """Generation 2: checkpointed, then killed before any tracker logged it (they catch up from
    generations.csv). Generation 3: logged by every tracker, then killed before its checkpoint
    (checkpoint_every 2): the resume computes it again, and no tracker holds it twice."""
    config = tmp_path / "smoke4.toml"
    config.write_text(f"[run]\ngenerations = 4\ncheckpoint_every = 2\nread_best_at = 2\nthreads = 1\n"
                      f"log = {json.dumps(list(ALL))}\n")
    script = tmp_path / "killer.py"
    script.write_text(KILLER)
    run = tmp_path / "run"
    for command, where, at, held in (("train", "before", 2, [1]), ("resume", "after", 3, [1, 2, 3])):
        killed = subprocess.run([sys.executable, str(script), command, str(run), where, str(at), str(config)],
                                capture_output=True, text=True, env=ENV, start_new_session=True, timeout=300)
        assert killed.returncode == -signal.SIGKILL, killed.stderr
        assert read_checkpoint(run / "checkpoint.pkl").generation == 2 and len(csv_rows(run)) == at
        for name in ("tensorboard", "mlflow"):  # what each held when killed (W&B's service died with it)
            assert [step for step, _ in READERS[name](run)["generation"]] == held, (name, command)
    resumed = train("--resume", str(run))
    assert resumed.returncode == 0, resumed.stderr
    assert len(csv_rows(run)) == 4
    for name in ALL:  # W&B's service died with the process: what it had not written of generation 1 is backfilled
        assert_every_generation_once(run, name, live=(4,) if name == "wandb" else (1, 4))


@needs_trackers
def test_a_tracker_that_cannot_write_stops_the_run_in_one_line_and_resume_catches_it_up(tmp_path, monkeypatch,
                                                                                        run_cli):
    from decloco.trackers import TensorBoardTracker

    write = TensorBoardTracker.write

    def full_disk_at_2(self, generation, metrics):
        if generation == 2:
            raise OSError(28, "No space left on device")
        write(self, generation, metrics)

    monkeypatch.setattr(TensorBoardTracker, "write", full_disk_at_2)
    config = tmp_path / "smoke3.toml"
    config.write_text(SMOKE3)
    run = tmp_path / "run"
    code, _, stderr = run_cli("train", "--preset", "smoke", "--config", str(config), "--log", "tensorboard",
                              "--out", str(run))
    assert code == 1 and stderr.strip().splitlines() == [
        f"decloco: error: tensorboard: cannot log generation 2 to {run} (OSError: [Errno 28] No space left on "
        f"device): the run stopped; its generations are safe in {run}; continue with decloco train --resume {run} "
        "(the tracker is caught up from generations.csv)"]
    assert len(csv_rows(run)) == 2  # the run directory had generation 2 before the tracker failed
    monkeypatch.setattr(TensorBoardTracker, "write", write)
    code, _, stderr = run_cli("train", "--resume", str(run))
    assert code == 0, stderr
    assert_every_generation_once(run, "tensorboard", live=(1, 3))


def test_a_machine_that_cannot_draw_gets_no_video_and_the_run_goes_on(tracked, tmp_path, monkeypatch, capsys):
    """The gait video is a look, not a result: where OpenGL cannot draw, one line says how to film
    it later and the trackers carry on without it."""
    import decloco.reporting.video as video
    from decloco.reporting.runs import load_run
    from decloco.trackers import gait_video

    run = tmp_path / "copy"
    shutil.copytree(tracked, run, ignore=shutil.ignore_patterns("gait-*.mp4", "mlflow", "wandb", "tensorboard"))

    def cannot_draw(*args, **kwargs):
        raise RuntimeError("no EGL display")

    monkeypatch.setattr(video, "render_video", cannot_draw)
    config = load_run(run).best.metadata["config"]
    from decloco.evolution.config import config_from_dict

    assert gait_video(run, config_from_dict(config)) is None
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no EGL display" in err and "decloco render" in err
    assert not list(run.glob("gait-*.mp4"))
