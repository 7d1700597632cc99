"""``decloco render``: a headless video of the scored episode that decodes, with the right frames."""

from __future__ import annotations

import imageio.v2 as imageio
import imageio.v3 as iio
import numpy as np
import pytest

from decloco.bodies import resolve_body
from decloco.controllers import make_controller
from decloco.reporting.video import frame_count, frame_qpos, render_video
from decloco.simulation import SimulationConfig

from test_reporting import make_run

SIZE = (96, 72)


@pytest.fixture(scope="module")
def solution():
    controller = make_controller("decloco")
    return controller, np.random.default_rng(3).uniform(-1, 1, controller.num_params)


def _decoded(path):
    # Iterate: list(reader) would ask len(), and ffmpeg's reader says inf frames.
    return [frame for frame in imageio.get_reader(path)]


def _changes(frames):
    return [float(np.abs(frame.astype(int) - frames[0]).mean()) for frame in frames]


def test_an_mp4_decodes_with_one_frame_per_1_over_fps_and_the_robot_moves(tmp_path, solution):
    controller, params = solution
    path = tmp_path / "spider.mp4"
    written = render_video(controller, params, resolve_body("spider"), path,
                           simulation=SimulationConfig(seconds=0.5), size=SIZE, fps=12)
    frames = _decoded(path)
    assert written["frames"] == len(frames) == frame_count(0.5, 12) == 6
    assert imageio.get_reader(path).get_meta_data()["fps"] == pytest.approx(12)
    assert frames[0].shape == (SIZE[1], SIZE[0], 3)
    assert frames[0].mean() > 30  # lit, not black
    assert max(_changes(frames)) > 1.0  # frames change over time


def test_a_gif_decodes_with_the_expected_frames(tmp_path, solution):
    controller, params = solution
    path = tmp_path / "gecko.gif"
    render_video(controller, params, resolve_body("gecko"), path, simulation=SimulationConfig(seconds=0.4),
                 size=SIZE, fps=10)
    frames = iio.imread(path, index=None)
    assert frames.shape[:3] == (4, SIZE[1], SIZE[0])
    assert frames[0][..., :3].mean() > 30
    assert max(_changes(frames[..., :3])) > 0.5


def test_the_render_command_writes_the_video_and_says_so(run_cli, tmp_path):
    run = make_run(tmp_path / "run", seconds=0.2)
    code, out, err = run_cli("render", str(run), "--body", "babya", "-o", str(tmp_path / "v.mp4"),
                             "--size", "64x48", "--fps", "10")
    assert code == 0, err
    assert "2 frames at 10 fps, 64x48, 0.2 s" in out
    assert len(_decoded(tmp_path / "v.mp4")) == 2
    assert not list(tmp_path.glob(".v.mp4*"))  # no temporary file left behind


def test_median_of_films_the_perturbed_episode_evaluate_puts_in_the_middle(run_cli, tmp_path):
    import json

    run = make_run(tmp_path / "run", seconds=0.3)
    code, out, _ = run_cli("evaluate", str(run), "--bodies", "spider", "--repeats", "5", "--json")
    assert code == 0
    episodes = json.loads(out)["bodies"]["spider"]["episodes"]["displacement_x"][0]
    code, out, err = run_cli("render", str(run), "--body", "spider", "-o", str(tmp_path / "v.gif"),
                             "--size", "32x24", "--fps", "5", "--median-of", "5")
    assert code == 0, err
    assert "the median of 5 perturbed episodes (σ 0.0001)" in out
    filmed = float(out.split("forward displacement ", 1)[1].split(" m", 1)[0])
    ranked = sorted(episodes)
    assert len(set(np.round(episodes, 6))) > 1
    # The printed 4 decimals are within 5e-5 of the filmed episode: it is the median, and no other is as near.
    assert filmed == pytest.approx(ranked[2], abs=5e-5)
    assert int(np.argmin([abs(filmed - dx) for dx in ranked])) == 2
    code, _, err = run_cli("render", str(run), "--body", "spider", "-o", str(tmp_path / "w.gif"), "--perturb", "1e-3")
    assert code != 0 and "--perturb needs --median-of" in err and not (tmp_path / "w.gif").exists()


def test_frames_are_interpolated_between_the_recorded_states():
    times = np.array([0.0, 0.017, 0.034])
    quat_a, quat_b = np.array([1.0, 0, 0, 0]), np.array([np.cos(0.1), 0, 0, np.sin(0.1)])
    states = np.zeros((3, 1 + 8))
    states[:, 0] = times
    states[:, 1:4] = [[0, 0, 0.1], [0.2, 0, 0.1], [0.4, 0, 0.1]]
    states[:, 4:8] = [quat_a, quat_b, quat_b]
    states[:, 8] = [0.0, 0.5, 1.0]  # a hinge angle
    qpos = frame_qpos(states, 8, np.array([0.0, 0.0085, 0.017, 0.0255]))
    assert qpos[0] == pytest.approx(states[0, 1:])
    assert qpos[2] == pytest.approx(states[1, 1:])
    assert qpos[1, 0] == pytest.approx(0.1) and qpos[1, 7] == pytest.approx(0.25)
    assert qpos[3, 0] == pytest.approx(0.3) and qpos[3, 7] == pytest.approx(0.75)
    assert np.linalg.norm(qpos[1, 3:7]) == pytest.approx(1.0)
