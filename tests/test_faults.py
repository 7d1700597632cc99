"""Faults of long runs (docs/run-directory.md, "Faults"): a full disk and a dying Ray actor stop
a run with one line and lose nothing; the run resumes exactly once the fault is gone.

The full-disk tests run on a real small filesystem (a 2 MiB tmpfs the test mounts, as root) and,
everywhere, with ENOSPC injected at the write itself.
"""

from __future__ import annotations

import csv
import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from decloco.evolution.rundir import read_checkpoint

DECLOCO = [str(Path(sys.executable).with_name("decloco"))]
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")
SMOKE3 = "[run]\ngenerations = 3\nread_best_at = 2\n"


def rows(run: Path) -> list[list[str]]:
    with open(run / "generations.csv", newline="") as stream:
        return [row[:-2] for row in csv.reader(stream)]  # without wall time and floor episodes


def comparable(run: Path, name: str) -> dict:
    document = json.loads((run / name).read_text())
    document["config"]["run"].pop("threads", None)  # where the episodes ran, never what they gave
    document["config"]["run"].pop("actors", None)
    return document


@pytest.fixture(scope="module")
def smoke3(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("config") / "smoke3.toml"
    path.write_text(SMOKE3)
    return path


@pytest.fixture(scope="module")
def reference(tmp_path_factory, smoke3) -> Path:
    """The 3-generation smoke run that nothing disturbed."""
    out = tmp_path_factory.mktemp("runs") / "reference"
    train_here("--preset", "smoke", "--config", str(smoke3), "--threads", "1", "--out", str(out))
    return out


def train_here(*args: str) -> None:
    """`decloco train ARGS` in this process, for a run nothing disturbs (a fresh process would only
    import torch and EvoTorch once more); a failure fails the test."""
    from decloco.cli import main

    try:
        main(["train", *args])
    except SystemExit as exit_:
        assert not exit_.code, f"decloco train {' '.join(args)} exited {exit_.code}"


@pytest.fixture
def small_disk(tmp_path):
    """A 2 MiB tmpfs mounted for the test (root only), unmounted afterwards."""
    if os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root; the injected-ENOSPC tests cover this machine")
    disk = tmp_path / "disk"
    disk.mkdir()
    mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=2m", "tmpfs", str(disk)], capture_output=True)
    if mounted.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {mounted.stderr.decode().strip()}")
    yield disk
    subprocess.run(["umount", "-l", str(disk)], check=False)


def wait_for_checkpoint(run: Path, generation: int, process: subprocess.Popen | None = None,
                        timeout: float = 600.0) -> None:
    """Return once ``run``'s checkpoint holds ``generation`` or a later one; fail the test if ``process``
    ends first or ``timeout`` seconds pass (a silent timeout would let the test go on mid-generation 1)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        try:
            if read_checkpoint(run / "checkpoint.pkl").generation >= generation:
                return
        except Exception:  # not written yet, or being replaced
            pass
        if process is not None and process.poll() is not None:
            raise AssertionError(f"the run ended (exit status {process.returncode}) before checkpoint {generation}")
        time.sleep(0.05)
    raise AssertionError(f"no checkpoint {generation} within {timeout:.0f} s")


def kill_at_checkpoint(process: subprocess.Popen, run: Path, generation: int = 1) -> None:
    """Once ``run``'s checkpoint holds ``generation``, kill -9 the process group of ``process`` (started
    with ``start_new_session``: the training and whatever it started) and wait for it."""
    try:
        wait_for_checkpoint(run, generation, process)
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
            process.wait()


def fill(disk: Path) -> Path:
    """Fill ``disk`` to the last byte (unbuffered writes, smaller and smaller); returns the filler
    file (delete it to make room)."""
    filler = disk / "filler"
    descriptor = os.open(filler, os.O_WRONLY | os.O_CREAT | os.O_TRUNC)
    try:
        for size in (65536, 4096, 512, 64, 8, 1):
            while True:
                try:
                    os.write(descriptor, b"\0" * size)
                except OSError as error:
                    assert error.errno == errno.ENOSPC
                    break
    finally:
        os.close(descriptor)
    return filler


def test_a_disk_that_fills_mid_run_stops_it_in_one_line_and_it_resumes_exactly(small_disk, tmp_path):
    """The disk fills while generation 2 runs: one line, the generation-1 checkpoint whole, and
    once there is room a resume equal to a run nothing disturbed."""
    config = tmp_path / "slow.toml"
    config.write_text(SMOKE3 + "[simulation]\nseconds = 0.5\n")  # generations long enough to fill the disk in one
    undisturbed = tmp_path / "undisturbed"
    train_here("--preset", "smoke", "--config", str(config), "--threads", "1", "--out", str(undisturbed))
    run = small_disk / "run"
    process = subprocess.Popen([*DECLOCO, "train", "--preset", "smoke", "--config", str(config), "--threads", "1",
                                "--out", str(run)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_checkpoint(run, 1, process)
    filler = fill(small_disk)
    _, stderr = process.communicate(timeout=300)
    lines = stderr.strip().splitlines()
    assert process.returncode == 1 and len(lines) == 1, stderr
    assert "No space left on device" in lines[0] and f"--resume {run}" in lines[0], stderr
    assert read_checkpoint(run / "checkpoint.pkl").generation == 1  # the last checkpoint is whole
    assert not [path for path in run.iterdir() if path.name.startswith(".") and path.name != ".lock"]  # no temporaries
    full = subprocess.run([*DECLOCO, "train", "--resume", str(run)], capture_output=True, text=True)
    assert full.returncode == 1 and len(full.stderr.strip().splitlines()) == 1 and "--resume" in full.stderr
    filler.unlink()
    again = subprocess.run([*DECLOCO, "train", "--resume", str(run), "--threads", "1"], capture_output=True, text=True)
    assert again.returncode == 0, again.stderr
    assert rows(run) == rows(undisturbed)
    for name in ("best.json", "best_sample.json", "center.json", "best_gen2.json"):
        assert comparable(run, name) == comparable(undisturbed, name)


def test_a_full_disk_leaves_reports_figures_and_videos_as_they_were(small_disk, reference, tmp_path):
    (small_disk / "figures").mkdir()
    old = small_disk / "results.md"
    old.write_text("the previous report\n")
    filler = fill(small_disk)
    study = tmp_path / "study.toml"
    study.write_text(f'title = "t"\nmachine = "m"\ngoal = "g"\nrepeats = 2\n[[group]]\nname = "g"\n'
                     f'role = "shipped"\nlabel = "g"\nruns = ["{reference}"]\n')
    for command in (["plot", str(reference), "--out", str(small_disk / "figures")],
                    ["render", str(reference / "best.json"), "--body", "spider", "--seconds", "0.2",
                     "-o", str(small_disk / "gait.gif")],
                    ["report", str(study), "--out", str(old), "--models", str(tmp_path / "models"), "--no-cache"]):
        done = subprocess.run([*DECLOCO, *command], capture_output=True, text=True,
                              env={**os.environ, "MUJOCO_GL": "egl"})
        lines = done.stderr.strip().splitlines()
        assert done.returncode == 1 and len(lines) == 1 and "No space left on device" in lines[0], \
            (command[0], done.stderr[-2000:])
    assert old.read_text() == "the previous report\n"
    # no figure, video or temporary file (at most an empty folder)
    assert sorted(path.name for path in small_disk.iterdir()) in (["figures", "filler", "results", "results.md"],
                                                                   ["figures", "filler", "results.md"])
    assert not [path for folder in ("figures", "results") for path in (small_disk / folder).rglob("*")
                if path.is_file()]
    filler.unlink()


def test_enospc_at_a_checkpoint_stops_the_run_in_one_line_and_it_resumes_exactly(tmp_path, smoke3, reference,
                                                                                 run_cli, monkeypatch):
    """ENOSPC injected at the fsync of the generation-2 checkpoint (no root needed)."""
    real_fsync, seen = os.fsync, []

    def fsync(fd):
        name = os.readlink(f"/proc/self/fd/{fd}")
        if ".checkpoint.pkl." in name:
            seen.append(name)
            if len(seen) == 3:  # generations 0 and 1 checkpoint; generation 2's disk is full
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real_fsync(fd)

    run = tmp_path / "run"
    monkeypatch.setattr(os, "fsync", fsync)
    code, _, stderr = run_cli("train", "--preset", "smoke", "--config", str(smoke3), "--threads", "1",
                              "--out", str(run))
    monkeypatch.undo()
    lines = stderr.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "No space left on device" in lines[0] and "--resume" in lines[0]
    assert "make room, then decloco train --resume" in lines[0]
    assert read_checkpoint(run / "checkpoint.pkl").generation == 1
    code, _, stderr = run_cli("train", "--resume", str(run), "--threads", "1")
    assert code == 0, stderr
    assert rows(run) == rows(reference)
    assert comparable(run, "best.json") == comparable(reference, "best.json")


def test_a_resume_that_cannot_write_says_what_to_do_by_the_cause(tmp_path, smoke3, run_cli, monkeypatch):
    """Room for a full disk, the right to write for a permission, else what the message names: a
    resume that cannot record its config (EACCES injected at its fsync; root writes anyway), or
    whose generations.csv is a folder, stops in one line and loses nothing."""
    run = tmp_path / "run"
    assert run_cli("train", "--preset", "smoke", "--config", str(smoke3), "--threads", "1", "--generations", "1",
                   "--out", str(run))[0] == 0
    real_fsync = os.fsync

    def denied(fd):
        if ".config.toml." in os.readlink(f"/proc/self/fd/{fd}"):
            raise OSError(errno.EACCES, os.strerror(errno.EACCES))
        real_fsync(fd)

    with monkeypatch.context() as patch:
        patch.setattr(os, "fsync", denied)
        code, _, stderr = run_cli("train", "--resume", str(run), "--generations", "3", "--threads", "1")
    lines = stderr.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "Permission denied" in lines[0], stderr
    assert f"make it writable, then decloco train --resume {run}" in lines[0] and "make room" not in lines[0]
    csv_file = run / "generations.csv"
    kept = csv_file.read_bytes()
    csv_file.unlink()
    csv_file.mkdir()
    code, _, stderr = run_cli("train", "--resume", str(run), "--generations", "3", "--threads", "1")
    lines = stderr.strip().splitlines()
    assert code == 1 and len(lines) == 1 and "generations.csv: a directory" in lines[0], stderr
    assert "put that right, then decloco train --resume" in lines[0] and "make room" not in lines[0]
    csv_file.rmdir()
    csv_file.write_bytes(kept)
    assert run_cli("train", "--resume", str(run), "--generations", "3", "--threads", "1")[0] == 0
    assert read_checkpoint(run / "checkpoint.pkl").generation == 3


def test_enospc_at_a_report_leaves_the_previous_one_whole(tmp_path, monkeypatch, reference, run_cli):
    out = tmp_path / "results.md"
    out.write_text("the previous report\n")
    study = tmp_path / "study.toml"
    study.write_text(f'title = "t"\nmachine = "m"\ngoal = "g"\nrepeats = 2\n[[group]]\nname = "g"\n'
                     f'role = "shipped"\nlabel = "g"\nruns = ["{reference}"]\n')

    def no_space(fd):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(os, "fsync", no_space)
    code, _, stderr = run_cli("report", str(study), "--out", str(out), "--models", str(tmp_path / "models"),
                              "--no-cache")
    monkeypatch.undo()
    assert code == 1 and "No space left on device" in stderr and len(stderr.strip().splitlines()) == 1
    assert out.read_text() == "the previous report\n"
    assert [path.name for path in tmp_path.iterdir() if path.name.startswith(".")] == []
