"""Faults of long runs with Ray (docs/run-directory.md, "Faults"): a dying Ray actor stops a run
with one line and loses nothing; the run resumes exactly. In a file of its own, so that the test
suite's two workers (make test) run it beside the other faults, not after them."""

from __future__ import annotations

import contextlib
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import pytest

from decloco.evolution.rundir import read_checkpoint
from test_faults import DECLOCO, comparable, rows, train_here, wait_for_checkpoint

pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")
# Ray's C++ core writes info lines straight to the process's stderr, before any log level applies:
# the first Ray session on a machine prints "[2026-12-18 11:39:00,970 I 6169 6169]
# authentication_token_loader.cc:421: Generated new authentication token ...". Not ours, and once.
RAY_NATIVE_INFO = re.compile(r"^\[\d{4}-\d\d-\d\d \d\d:\d\d:\d\d,\d+ I \d+ \d+\] \w+\.cc:\d+: ")


@pytest.fixture(scope="module")
def slow(tmp_path_factory) -> tuple[Path, Path]:
    """(config, run): a 2-generation smoke run long enough to kill an actor mid-generation, undisturbed
    (trained once for both clusters). The kill falls in the last generation, so what the resume
    computes is that generation and the selection."""
    folder = tmp_path_factory.mktemp("slow")
    config = folder / "slow.toml"
    config.write_text("[run]\ngenerations = 2\nread_best_at = 2\npopsize = 8\n[simulation]\nseconds = 1.5\n")
    undisturbed = folder / "undisturbed"
    train_here("--preset", "smoke", "--config", str(config), "--threads", "1", "--out", str(undisturbed))
    return config, undisturbed


def _actor_pids() -> list[int]:
    found = subprocess.run(["pgrep", "-f", "ray::EvaluationActor"], capture_output=True, text=True).stdout.split()
    return [int(pid) for pid in found]


def _new_actor(before: set[int], process: subprocess.Popen, timeout: float = 120.0) -> int | None:
    """An evaluation actor that was not running in ``before``, polled for while ``process`` runs: on a
    loaded machine Ray names its workers late, and an actor left over from an earlier test is not ours."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and process.poll() is None:
        new = [pid for pid in _actor_pids() if pid not in before]
        if new:
            return new[0]
        time.sleep(0.1)
    return None


def _free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return probe.getsockname()[1]


@contextlib.contextmanager
def _ray_head(tmp_path: Path):
    """A Ray head on loopback, in a process group of its own (stopped by killing that group, never
    by `ray stop`, which would stop every Ray cluster on the machine, the other worker's too):
    yields its address, or skips where Ray itself cannot start here."""
    port = _free_port()
    temp_dir = tempfile.mkdtemp(prefix="dlray-", dir="/tmp")  # short: Ray's socket paths live under it
    log = open(tmp_path / "ray-head.log", "w")
    head = subprocess.Popen(
        [str(Path(sys.executable).with_name("ray")), "start", "--head", f"--port={port}",
         "--node-ip-address=127.0.0.1", "--num-cpus=2", "--include-dashboard=false", "--disable-usage-stats",
         "--block", f"--temp-dir={temp_dir}"], stdout=log, stderr=subprocess.STDOUT, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while True:
            if head.poll() is not None:
                pytest.skip(f"Ray cannot start on this machine: 'ray start --head' exited ({head.returncode})")
            try:
                socket.create_connection(("127.0.0.1", port), timeout=1).close()
                break
            except OSError:
                if time.monotonic() > deadline:
                    pytest.skip("Ray cannot start on this machine: its head never listened")
                time.sleep(0.2)
        yield f"127.0.0.1:{port}"
    finally:
        os.killpg(head.pid, signal.SIGKILL)  # the head's whole process group, and only it
        head.wait()
        log.close()
        shutil.rmtree(temp_dir, ignore_errors=True)


@pytest.mark.parametrize("joined", [False, True], ids=["own-cluster", "joined-cluster"])
def test_a_ray_actor_killed_mid_run_stops_it_in_one_line_and_it_resumes_exactly(tmp_path, slow, joined):
    """kill -9 of one evaluation actor during generation 2 (of a run that starts its own local
    cluster, and of one that joins a head started beforehand on loopback): one line naming the
    dead actor, the checkpoint of the last finished generation whole, and a resume equal to an
    undisturbed local run: on the joined head, on two actors again (so the run two actors give is
    the local run's, generation by generation), and without Ray for the run with its own cluster."""
    config, undisturbed = slow
    with contextlib.ExitStack() as stack:
        address = stack.enter_context(_ray_head(tmp_path)) if joined else None
        extra = ["--ray-address", address] if joined else []
        run = tmp_path / "run"
        before = set(_actor_pids())
        process = subprocess.Popen([*DECLOCO, "train", "--preset", "smoke", "--config", str(config), "--actors", "2",
                                    *extra, "--out", str(run)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                   text=True)
        wait_for_checkpoint(run, 1, process)
        time.sleep(1.0)  # well inside generation 2
        actor = _new_actor(before, process)
        assert actor is not None, "no evaluation actor of this run found"
        assert read_checkpoint(run / "checkpoint.pkl").generation == 1, "generation 2 finished before the kill"
        os.kill(actor, 9)
        stdout, stderr = process.communicate(timeout=300)
        where = f"Ray cluster at {address}" if joined else "2 actors on the local Ray cluster"
        assert where in stdout, stdout
        lines = [line for line in stderr.strip().splitlines() if not RAY_NATIVE_INFO.match(line)]
        assert process.returncode == 1, stderr[-3000:]
        assert len(lines) == 1 and "Ray actor" in lines[0] and "--resume" in lines[0], stderr[-3000:]
        assert read_checkpoint(run / "checkpoint.pkl").generation == 1
        # On the joined head, resumed on two actors again: then every generation comes from actors.
        # The run with its own cluster resumes without Ray (one Ray start less).
        again = ["--actors", "2", *extra] if joined else ["--actors", "0"]
        resumed = subprocess.run([*DECLOCO, "train", "--resume", str(run), *again], capture_output=True, text=True)
        assert resumed.returncode == 0, resumed.stderr[-3000:]
        assert (where in resumed.stdout) == joined, resumed.stdout
    assert rows(run) == rows(undisturbed)
    assert read_checkpoint(run / "checkpoint.pkl").generation == 2 and (run / "best_gen2.json").exists()
    for name in ("best.json", "best_gen2.json"):
        assert comparable(run, name) == comparable(undisturbed, name)
