"""``decloco view`` (docs/video.md): MuJoCo's viewer running the controller live, under Xvfb as a
person sees it; without a display, one line."""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).parent.parent
MODEL = ROOT / "models" / "decloco.json"
DECLOCO = [sys.executable, "-m", "decloco"]


def test_without_a_display_view_says_so_in_one_line(run_cli, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    code, out, err = run_cli("view", str(MODEL), "--body", "spider")
    assert code == 1 and out == ""
    assert err.count("\n") == 1 and "needs a display" in err and "decloco render" in err


def test_view_refuses_a_bad_body_before_opening_anything(run_cli, monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    code, _, err = run_cli("view", str(MODEL), "--body", "nosuchbody")
    assert code == 1 and err.count("\n") == 1 and "nosuchbody" in err


@pytest.fixture
def display():
    """A virtual screen (Xvfb) for the test's processes; skipped where Xvfb or xdotool is missing."""
    for program in ("Xvfb", "xdotool"):
        if shutil.which(program) is None:
            pytest.skip(f"{program} is not installed (.ci/run installs Debian's xvfb and xdotool)")
    read, write = os.pipe()
    server = subprocess.Popen(["Xvfb", "-displayfd", str(write), "-screen", "0", "800x600x24", "-nolisten", "tcp"],
                              pass_fds=(write,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    try:
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(10)


def _wait_for(predicate, seconds: float, what: str):
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.2)
    raise AssertionError(f"no {what} within {seconds:g} s")


def _screenshot(display: str) -> np.ndarray:
    from PIL import ImageGrab

    return np.asarray(ImageGrab.grab(xdisplay=display).convert("RGB"), dtype=np.int16)


def test_view_shows_the_gait_live_and_answers_its_keys(display, tmp_path, run_cli):
    environment = {**os.environ, "DISPLAY": display}
    log = tmp_path / "view.log"
    with log.open("w") as out:
        viewer = subprocess.Popen([*DECLOCO, "view", str(MODEL), "--body", "spider", "--seconds", "0.5"],
                                  stdout=out, stderr=subprocess.STDOUT, env=environment, cwd=tmp_path)
    try:
        window = _wait_for(lambda: subprocess.run(["xdotool", "search", "--name", "MuJoCo"], env=environment,
                                                  capture_output=True, text=True).stdout.split(), 120, "viewer window")[0]
        # The episode runs to its end by itself and says where the robot got to.
        ended = _wait_for(lambda: [line for line in log.read_text().splitlines() if line.startswith("end of")],
                          120, "end of the episode")[0]
        first = _screenshot(display)
        assert first.std() > 10 and len(np.unique(first.reshape(-1, 3), axis=0)) > 200  # a scene, not a blank
        for key, said in (("space", "paused at"), ("space", "resumed at"), ("p", "micro-perturbed episode 1"),
                          ("r", "restarted: unperturbed")):
            subprocess.run(["xdotool", "key", "--window", window, key], env=environment, check=True)
            _wait_for(lambda: said in log.read_text(), 30, f"answer to {key}")
        viewer.send_signal(signal.SIGTERM)
        assert viewer.wait(30) == 128 + signal.SIGTERM
    finally:
        if viewer.poll() is None:
            viewer.kill()
    text = log.read_text()
    assert "Traceback" not in text and "decloco: terminated" in text
    # The distance on screen at the end is the engine's for the unperturbed episode of that length.
    code, out, _ = run_cli("evaluate", str(MODEL), "--bodies", "spider", "--deterministic", "--seconds", "0.5",
                           "--threads", "1", "--json")
    measured = json.loads(out)["bodies"]["spider"]["median"]["displacement_x"][0]
    assert f"dx {measured:+.3f} m" in ended


def test_view_picks_the_first_body_of_a_run_trained_on_a_body_set(run_cli, monkeypatch, tmp_path):
    """Without --body, the first training body, also where the run named its bodies by a set."""
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    document = json.loads(MODEL.read_text())
    document["config"]["run"]["bodies"] = ["generated:3:1"]
    pooled = tmp_path / "pooled.json"
    pooled.write_text(json.dumps(document))
    code, _, err = run_cli("view", str(pooled))
    assert code == 1 and "needs a display" in err  # got as far as the window: the body was found
    code, _, err = run_cli("view", str(MODEL), "--seed", "-1")
    assert code != 0 and err.count("\n") == 1 and "--seed" in err
