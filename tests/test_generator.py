"""Generated bodies: deterministic, independent of the count, within the limits, valid and at rest."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pytest

from decloco.bodies import build_model, generate_bodies, load_body_file, standard_body, standard_names
from decloco.bodies.generator import body_depth, body_file_text, vertical_hinge_share
from decloco.bodies.tree import grid_cells
from decloco.controllers import make_controller
from decloco.errors import UserError
from decloco.simulation import Engine, SimulationConfig


@pytest.fixture(scope="module")
def two_hundred():
    return generate_bodies(200, 0)


def test_same_seed_writes_the_same_bytes_and_another_seed_other_bodies(run_cli, tmp_path):
    for folder in ("a", "b"):
        code, _, err = run_cli("bodies", "generate", "--count", "6", "--seed", "7", "--out", str(tmp_path / folder))
        assert code == 0, err
    names = sorted(path.name for path in (tmp_path / "a").iterdir())
    assert names == [f"gen-7-{index:04d}.json" for index in range(6)]
    for name in names:
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    other = generate_bodies(6, 8)
    assert all(a.root != b.root for a, b in zip(generate_bodies(6, 7), other))


def test_the_first_bodies_do_not_depend_on_how_many_are_asked_for():
    many = generate_bodies(30, 3)
    assert generate_bodies(4, 3) == many[:4]
    assert generate_bodies(1, 3, max_hinges=8) == generate_bodies(9, 3, max_hinges=8)[:1]


def test_limits_hold_on_200_bodies(two_hundred):
    assert [body.name for body in two_hundred] == [f"gen-0-{index:04d}" for index in range(200)]
    for body in two_hundred:
        assert 4 <= body.num_hinges <= 12, body.name
        assert 12 <= len(body.modules()) <= 20, body.name
    tight = generate_bodies(200, 1, min_hinges=6, max_hinges=7, max_modules=10)
    assert {body.num_hinges for body in tight} <= {6, 7}
    assert all(len(body.modules()) == 10 for body in tight)  # --min-modules defaults to at most the max


def test_generated_bodies_are_flat_with_right_angle_rotations(two_hundred):
    for body in two_hundred:
        assert {cell[2] for _, cell in grid_cells(body)} == {0}, body.name
        assert {module.rotation_deg for _, module in body.modules()} <= {0.0, 90.0, -90.0}


def test_body_files_load_back_equal_with_their_counts(run_cli, tmp_path):
    code, out, err = run_cli("bodies", "generate", "--count", "5", "--seed", "2", "--out", str(tmp_path))
    assert code == 0, err
    for body in generate_bodies(5, 2):
        path = tmp_path / f"{body.name}.json"
        document = json.loads(path.read_text())
        assert (document["name"], document["hinges"], document["bricks"]) == (body.name, body.num_hinges, body.num_bricks)
        assert load_body_file(path) == body
        assert path.read_text() == body_file_text(body)
        row = next(line for line in out.splitlines() if body.name in line)
        cells = [cell.strip() for cell in row.strip("│ ").split("│")]
        assert cells == [body.name, str(body.num_hinges), str(body.num_bricks), str(body_depth(body)), f"{body.mass:.3f}"]
    assert "wrote 5 body files" in out


@pytest.mark.parametrize("args, message", [
    (["--count", "0"], "--count must be between 1 and 10000"),
    (["--count", "10001"], "--count must be between 1 and 10000"),
    (["--seed", "-1"], "--seed must be at least 0"),
    (["--min-hinges", "0"], "--min-hinges must be at least 1"),
    (["--min-hinges", "8", "--max-hinges", "6"], "--max-hinges (6) must be at least --min-hinges (8)"),
    (["--min-hinges", "12", "--max-modules", "12"], "--max-modules (12) must leave room for the core"),
    (["--max-modules", "129"], "--max-modules must be at most 128"),
    (["--min-modules", "1"], "--min-modules must be between 2 and --max-modules (20)"),
    (["--min-modules", "21"], "--min-modules must be between 2 and --max-modules (20)"),
    (["--min-hinges", "1", "--max-hinges", "1"], "too tight, widen the hinge or module limits"),
])
def test_bad_options_are_refused_with_one_line_and_nothing_written(run_cli, tmp_path, args, message):
    out = tmp_path / "out"
    code, stdout, err = run_cli("bodies", "generate", "--count", "3", "--out", str(out), *args)
    assert code == 1
    assert len(err.strip().splitlines()) == 1 and message in err, err
    assert not out.exists() and stdout == ""


def test_the_library_refuses_bad_limits_too():
    with pytest.raises(UserError, match="--count"):
        generate_bodies(0, 0)
    with pytest.raises(UserError, match="--max-modules"):
        generate_bodies(1, 0, min_hinges=5, max_modules=5)


def test_out_folder_is_one_body_set_and_never_half_written(run_cli, tmp_path):
    args = ("bodies", "generate", "--seed", "4", "--out", str(tmp_path))
    assert run_cli(*args, "--count", "3")[0] == 0
    first = {path.name: path.read_bytes() for path in tmp_path.iterdir()}
    assert run_cli(*args, "--count", "3")[0] == 0  # the same generation again changes nothing
    assert run_cli(*args, "--count", "5")[0] == 0  # and more of it adds the next ones
    assert len(list(tmp_path.iterdir())) == 5
    assert all((tmp_path / name).read_bytes() == data for name, data in first.items())

    code, _, err = run_cli(*args, "--count", "2")
    assert code == 1 and "already holds 3 other body file(s) (e.g. gen-4-0002.json)" in err
    (tmp_path / "notes.txt").write_text("not a body file\n")
    (tmp_path / "gen-4-0001.json").write_text("{}\n")
    code, _, err = run_cli(*args, "--count", "5")
    assert code == 1 and "gen-4-0001.json exists and differs" in err
    assert (tmp_path / "gen-4-0001.json").read_text() == "{}\n"

    other = tmp_path / "other"
    other.mkdir()
    (other / "mine.toml").write_text("")
    code, _, err = run_cli("bodies", "generate", "--count", "2", "--out", str(other))
    assert code == 1 and "mine.toml" in err and sorted(p.name for p in other.iterdir()) == ["mine.toml"]
    assert run_cli("bodies", "generate", "--count", "1", "--out", str(tmp_path / "notes.txt"))[0] != 0


def test_generated_bodies_build_and_never_press_on_themselves(two_hundred):
    """At rest no two modules of a robot touch (modules are not one grid cell long)."""
    for body in two_hundred[:60]:
        model = build_model(body).model
        assert model.nu == body.num_hinges
        data = mujoco.MjData(model)
        mujoco.mj_forward(model, data)
        robot_contacts = [
            (model.geom(contact.geom1).name, model.geom(contact.geom2).name)
            for contact in data.contact[: data.ncon]
            if model.geom_bodyid[contact.geom1] and model.geom_bodyid[contact.geom2]
        ]
        assert robot_contacts == [], body.name


def test_generated_bodies_rest_stably_with_zero_targets(two_hundred):
    robots = [build_model(body) for body in two_hundred[:6]]
    controller = make_controller("decloco")
    with Engine(robots, config=SimulationConfig(seconds=1.0), threads=2) as engine:
        results = engine.run(controller, np.zeros((1, controller.num_params)), record_states=True)
    for episodes in results:
        assert not episodes.diverged.any(), episodes.body_name
        heights = episodes.states[0, :, 3]  # core z at every control step
        assert np.ptp(heights) < 0.005, episodes.body_name
        assert abs(episodes.displacement_x[0]) < 0.005, episodes.body_name


def test_generated_bodies_are_shaped_like_the_standard_ones(two_hundred):
    standard = [standard_body(name) for name in standard_names()]
    for measure, slack in ((lambda b: b.num_hinges, 1), (lambda b: b.num_bricks, 1), (body_depth, 1.5),
                           (lambda b: b.mass, 0.1), (vertical_hinge_share, 0.05)):
        generated = np.median([measure(body) for body in two_hundred])
        assert abs(generated - np.median([measure(body) for body in standard])) <= slack


def test_a_generated_set_drawn_again_is_the_same_bodies_in_a_list_of_its_own():
    """generate_bodies draws a set once per process (a report names it in many evaluations):
    drawn again it gives equal bodies, and a caller's list is its own to change."""
    first = generate_bodies(3, 21)
    first.append("not a body")
    again = generate_bodies(3, 21)
    assert len(again) == 3 and again == first[:3]
    assert generate_bodies(3, 21, max_hinges=6) != again  # other arguments: another draw
