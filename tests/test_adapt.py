"""``decloco adapt`` (docs/adaptation.md): the search spaces around a trained controller, checked
against hand computations, and the command as a user meets it: an ordinary run directory that
starts where its source is, resumes exactly, never hands back less than its start, and refuses
bad input in one line with nothing written."""

from __future__ import annotations

import csv
import dataclasses
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import mujoco
import numpy as np
import pytest

import decloco
from decloco.api import adaptation_config
from decloco.bodies import build_model, hinge_layout, standard_body
from decloco.controllers import CONTROLLERS, Observation, make_controller, random_params, read_params
from decloco.controllers.adaptation import SPACES, search_space
from decloco.errors import UserError
from decloco.models import shipped_names, shipped_path

ROOT = Path(__file__).resolve().parents[1]
TINY = {"simulation": {"seconds": 0.5}, "run": {"select_repeats": 2, "candidates": 2}}


def turned_observation(observation: Observation, angle: float) -> Observation:
    """Every hinge's pose read in a frame turned by ``angle`` about z, by MuJoCo's own quaternion
    product: position Rz(angle)ᵀ p, orientation r⁻¹ ⊗ q (the paper's [x, y, z, w] order)."""
    c, s = np.cos(angle), np.sin(angle)
    rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    inverse = np.array([np.cos(angle / 2), 0.0, 0.0, -np.sin(angle / 2)])  # w x y z
    hinges = observation.hinges.copy()
    for index in np.ndindex(hinges.shape[:2]):
        hinges[index][:3] = rotation.T @ observation.hinges[index][:3]
        x, y, z, w = observation.hinges[index][3:]
        product = np.empty(4)
        mujoco.mju_mulQuat(product, inverse, np.array([w, x, y, z]))
        hinges[index][3:] = [*product[1:], product[0]]
    return dataclasses.replace(observation, hinges=hinges)


def random_observation(episodes: int, hinges: int, seed: int = 0) -> Observation:
    rng = np.random.default_rng(seed)
    quaternions = rng.normal(size=(episodes, hinges, 4))
    quaternions /= np.linalg.norm(quaternions, axis=-1, keepdims=True)
    positions = rng.uniform(-0.3, 0.3, (episodes, hinges, 3))
    return Observation(np.concatenate([positions, quaternions], -1), rng.uniform(-1, 1, (episodes, 7)),
                       rng.uniform(-1, 1, (episodes, 6)))


@pytest.mark.parametrize("name", ["decloco", "scn0", "mlp4"])
def test_turned_params_read_the_world_as_the_start_reads_a_turned_frame(name):
    controller = make_controller(name)
    layout = hinge_layout(build_model(standard_body("spider")))
    params = random_params(controller, 3, seed=1) * 0.5
    angle = np.array([0.7, -2.1, 3.0])
    observation = random_observation(3, layout.num_hinges)
    prepared, state = controller.prepare(controller.turned(params, angle), layout, 4)
    got, _ = controller.targets(prepared, state, observation, 1)
    for episode in range(3):
        one = dataclasses.replace(observation, hinges=observation.hinges[episode:episode + 1],
                                  core=observation.core[episode:episode + 1],
                                  core_velocity=observation.core_velocity[episode:episode + 1])
        prepared, state = controller.prepare(params[episode:episode + 1], layout, 4)
        want, _ = controller.targets(prepared, state, turned_observation(one, angle[episode]), 1)
        np.testing.assert_allclose(got[episode], want[0], rtol=1e-12, atol=1e-12)


def test_a_turned_wave_travels_as_the_start_on_turned_rest_positions():
    controller = make_controller("wave")
    layout = hinge_layout(build_model(standard_body("gecko")))
    params = random_params(controller, 2, seed=2)
    angle = np.array([0.4, 1.9])
    got, _ = controller.prepare(controller.turned(params, angle), layout, 5)
    for episode in range(2):
        c, s = np.cos(angle[episode]), np.sin(angle[episode])
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        turned = dataclasses.replace(layout, position=layout.position @ rotation)  # each row Rᵀ p
        want, _ = controller.prepare(params[episode:episode + 1], turned, 5)
        np.testing.assert_allclose(got["fourier"][episode], want["fourier"][0], rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("space", SPACES)
@pytest.mark.parametrize("name", sorted(CONTROLLERS))
def test_zero_offsets_are_the_start_to_the_bit(name, space):
    controller = make_controller(name)
    start = random_params(controller, 1, seed=3)[0]
    try:
        searched = search_space(space, controller, start)
    except UserError:
        from decloco.controllers import CPG

        assert space == "body" and isinstance(controller, CPG)  # Revolve2's CPGs: no frame to turn, no sinusoids
        return
    assert np.array_equal(searched.expand(np.zeros((2, searched.size))), np.stack([start, start]))


def test_the_body_space_turns_shifts_phases_and_scales_amplitudes():
    controller = make_controller("scn0")
    start = random_params(controller, 1, seed=4)[0]
    searched = search_space("body", controller, start)
    assert searched.size == 1 + 16 + 1
    offsets = np.zeros((1, searched.size))
    offsets[0, 1:17] = np.linspace(-1, 1, 16)
    offsets[0, 17] = np.log(2.0)
    expanded = searched.expand(offsets)[0]
    parts = controller.parameter_slices()
    np.testing.assert_allclose(expanded[parts["phase"]], start[parts["phase"]] + np.linspace(-1, 1, 16))
    np.testing.assert_allclose(expanded[parts["amplitude"]], 2.0 * start[parts["amplitude"]])
    np.testing.assert_array_equal(expanded[parts["frequency"]], start[parts["frequency"]])
    np.testing.assert_array_equal(expanded[parts["w"]], start[parts["w"]])  # no turn
    offsets[0, 0] = 0.3
    assert not np.allclose(searched.expand(offsets)[0][parts["w"]], start[parts["w"]])


def test_kinds_without_body_level_parameters_say_so():
    with pytest.raises(UserError, match="cpg has no body-level parameters"):
        search_space("body", make_controller("cpg"), np.zeros(make_controller("cpg").num_params))
    for name in ("steer", "global"):  # steer's steering reads y alone; global reads its heading frame
        controller = make_controller(name)
        assert list(search_space("body", controller, np.zeros(controller.num_params)).parts) == ["phase", "scale"]


def test_the_shipped_models_are_in_the_package_by_name():
    assert {"decloco", "generalist", "scn0", "mlp4", "wave"} <= set(shipped_names())
    for name in shipped_names():
        path = shipped_path(name)
        assert path.is_file() and path.parent.name == "models" and path.parent.parent.name == "decloco"
        read_params(path)
    assert decloco.load("generalist").controller.name == "scn0"


def test_an_installed_wheel_reaches_the_shipped_models_by_name_without_a_clone(tmp_path):
    wheels, target, elsewhere = tmp_path / "wheels", tmp_path / "installed", tmp_path / "elsewhere"
    elsewhere.mkdir()
    subprocess.run([sys.executable, "-m", "pip", "wheel", str(ROOT), "--no-deps", "--no-build-isolation", "-q",
                    "-w", str(wheels)], check=True, capture_output=True)
    (wheel,) = wheels.glob("decloco-*.whl")
    subprocess.run([sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
                   check=True, capture_output=True)
    probe = ("import decloco, decloco.models as m; print(decloco.__file__); "
             "print(decloco.load('generalist').controller.name, m.shipped_names())")
    done = subprocess.run([sys.executable, "-c", probe], cwd=elsewhere, capture_output=True, text=True,
                          env={**os.environ, "PYTHONPATH": str(target)}, check=True)
    where, shipped = done.stdout.splitlines()
    assert Path(where).is_relative_to(target)  # the wheel's decloco, not the clone's
    assert shipped.startswith("scn0 (") and "'generalist'" in shipped and "'wave'" in shipped


def test_an_adaptation_records_its_start_and_begins_there():
    config = adaptation_config("generalist", "gen-9-0001", sections=TINY)
    start = read_params(shipped_path("generalist"))[1]
    assert config.adapt.source == "generalist" and config.adapt.space == "all" and config.optimizer.radius_init == 0.5
    assert np.array_equal(config.adapt.start, start)
    assert config.simulation.integrator == "implicitfast" and config.judge.integrator == "rk4"
    assert config.run.controller == "scn0" and config.run.bodies == ("gen-9-0001",)


def test_the_search_keeps_the_starts_control_step_in_seconds_whatever_its_timestep(tmp_path):
    """A start trained at 2 ms steps with a 17-step period (34 ms a control step) is searched on the
    preset's 1 ms steps with a 34-step period: its sinusoids keep their tempo. A period the search's
    timestep does not divide is refused in one line, naming the start."""
    document = json.loads(shipped_path("generalist").read_text())
    for timestep, period in ((0.002, 17), (0.0015, 17)):
        document["config"]["simulation"].update(timestep=timestep, control_period=period)
        source = tmp_path / f"start-{timestep}.json"
        source.write_text(json.dumps(document))
        if timestep == 0.002:
            config = adaptation_config(str(source), "spider")
            assert config.simulation.timestep == 0.001 and config.simulation.control_period == 34
            assert config.simulation.control_seconds == pytest.approx(0.034, abs=1e-12)
            assert config.judge_simulation.control_period == 34  # the judge's RK4 at 1 ms: the same step
            again = adaptation_config(str(source), "spider", sections={"simulation": {"timestep": 0.0005}})
            assert again.simulation.control_period == 68
        else:
            with pytest.raises(UserError, match=r"start-0\.0015\.json: the search's timestep 0\.001 s does not "
                                                r"divide the control period of 25\.5 ms"):
                adaptation_config(str(source), "spider")


@pytest.fixture(scope="module")
def adapted(tmp_path_factory):
    """One tiny adaptation (2 generations of 4, 0.5-s episodes) and the same stopped after 1 and resumed."""
    root = tmp_path_factory.mktemp("adapt")
    whole = decloco.adapt("scn0", "spider", root / "whole", generations=2, popsize=4, threads=2, sections=TINY,
                          progress=False)
    decloco.adapt("scn0", "spider", root / "part", generations=1, popsize=4, threads=2, sections=TINY,
                  progress=False)
    resumed = decloco.resume(root / "part", generations=2, progress=False)
    return whole, resumed


def _rows(path: Path) -> list[dict]:
    return [{key: value for key, value in row.items() if key != "wall_seconds"}
            for row in csv.DictReader((path / "generations.csv").open())]


def test_an_adaptation_is_an_ordinary_run_directory(adapted):
    whole, _ = adapted
    best = json.loads((whole.path / "best.json").read_text())
    assert best["controller"] == "scn0" and best["kind"] == "selected"
    assert [candidate["candidate"] for candidate in best["candidates"]][-1] == "start"
    config = tomllib.loads((whole.path / "config.toml").read_text())
    assert config["adapt"]["source"] == "scn0" and len(config["adapt"]["start"]) == 56
    report = decloco.evaluate(whole.path, "spider", repeats=2, seconds=0.5)
    assert np.isfinite(report.bodies["spider"].median("displacement_x")).all()


def test_an_adaptation_never_hands_back_less_than_its_start(adapted):
    whole, _ = adapted
    best = json.loads((whole.path / "best.json").read_text())
    start = next(c for c in best["candidates"] if c["candidate"] == "start")
    assert best["perturbed"]["fitness"] >= start["fitness"]
    assert best["perturbed"]["fitness"] == max(c["fitness"] for c in best["candidates"])


def test_a_resumed_adaptation_is_the_uninterrupted_one(adapted):
    whole, resumed = adapted
    assert _rows(whole.path) == _rows(resumed.path)
    assert np.array_equal(whole.best.params, resumed.best.params)


@pytest.mark.parametrize("args, message", [
    (["nosuch", "--body", "gecko"], "no such run directory or params file, nor a shipped model"),
    (["BODY", "--body", "gecko"], "not a params file"),
    (["generalist", "--body", "NOHINGE"], "the body has no hinge"),
    (["generalist", "--body", "gecko", "--generations", "0"], "--generations must be at least 1, got 0"),
    (["generalist", "--body", "gecko", "--radius", "0"], "--radius must be a finite number > 0"),
    (["cpg.json", "--body", "gecko", "--space", "body"], "--space: cpg has no body-level parameters"),
    (["", "--body", "gecko"], "SOURCE is empty"),
    (["generalist", "--body", "gecko,"], "--body: an empty name"),
    (["generalist", "--body", "nosuchbody"], "--body: unknown body 'nosuchbody'"),
])
def test_bad_input_gets_one_line_and_nothing_written(tmp_path, run_cli, args, message):
    body = {"tree": {"type": "core", "children": {"front": {"type": "hinge"}}}}
    (tmp_path / "body.json").write_text(json.dumps(body))
    (tmp_path / "nohinge.json").write_text(json.dumps({"tree": {"type": "core", "children": {}}}))
    cpg = make_controller("cpg")
    (tmp_path / "cpg.json").write_text(json.dumps({"controller": "cpg", "params": [0.1] * cpg.num_params}))
    names = {"BODY": str(tmp_path / "body.json"), "NOHINGE": str(tmp_path / "nohinge.json"),
             "cpg.json": str(tmp_path / "cpg.json")}
    before = sorted(tmp_path.rglob("*"))
    code, out, err = run_cli("adapt", *[names.get(arg, arg) for arg in args], "--out", str(tmp_path / "run"))
    assert code != 0
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("decloco: error: ") and message in lines[0], err
    assert sorted(tmp_path.rglob("*")) == before


# --- the study's report section (reporting/adaptation.py) -----------------------------------------


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A tiny adaptation study: scn0 adapted from the shipped model and from scratch on two bodies."""
    root = tmp_path_factory.mktemp("study")
    tiny = {"simulation": {"seconds": 0.5}, "run": {"select_repeats": 2, "candidates": 2, "center_every": 1}}
    for body in ("spider", "gen-9-0002"):
        decloco.adapt("scn0", body, root / "adapted" / f"{body}-s0", generations=2, popsize=4, threads=2,
                      sections=tiny, progress=False)
        decloco.train(root / "scratch" / f"{body}-s0", preset="adapt", controller="scn0", bodies=body,
                      generations=2, popsize=4, threads=2, progress=False,
                      sections={"simulation": tiny["simulation"]}, **{k: v for k, v in tiny["run"].items()})
    return root


def test_the_study_reads_each_runs_own_measures_at_its_steps(study):
    from decloco.reporting.adaptation import read_adaptation

    methods = read_adaptation(study)
    assert list(methods) == ["adapted", "scratch"] and methods["adapted"].adapted and not methods["scratch"].adapted
    run = methods["adapted"].runs[("spider", 0)]
    best = json.loads((study / "adapted" / "spider-s0" / "best.json").read_text())
    start = next(c for c in best["candidates"] if c["candidate"] == "start")
    per_generation = 4 * 2 * 500  # popsize x repeats x steps of a 0.5-s episode
    assert [steps for steps, _ in run.curve] == [0, per_generation, 2 * per_generation, 2 * per_generation]
    assert run.curve[0][1] == start["bodies"]["spider"]["displacement_x"]["median"]
    assert run.curve[-1][1] == run.final == best["perturbed"]["bodies"]["spider"]["displacement_x"]["median"]
    rows = list(csv.DictReader((study / "adapted" / "spider-s0" / "generations.csv").open()))
    assert run.curve[1][1] == float(rows[0]["center_displacement_x"])
    assert 0 not in [steps for steps, _ in methods["scratch"].runs[("spider", 0)].curve]


def test_the_curves_draw_each_method_in_its_kinds_colour_adapted_solid_and_scratch_dashed(study):
    """The study's figure: the adapted and the from-scratch search of one kind (scn0) in that
    kind's registry colour and a shade of it, never the same colour (the adapted one takes the
    colour itself, whatever the order); the legend beside the data."""
    from matplotlib.colors import to_hex

    from decloco.controllers import CONTROLLERS
    from decloco.reporting.adaptation import adaptation_curves, read_adaptation
    from test_plots import _legend_clear_of_every_axes

    methods = read_adaptation(study)
    assert list(methods) == ["adapted", "scratch"] and {method.controller for method in methods.values()} == {"scn0"}
    figure = adaptation_curves(dict(reversed(methods.items())))  # scratch first: the adapted one still takes the colour
    lines = {line.get_label(): line for line in figure.axes[0].get_lines() if not line.get_label().startswith("_")}
    assert set(lines) == {"adapted", "scratch"}
    colours = {name: to_hex(line.get_color()) for name, line in lines.items()}
    assert colours["adapted"] == CONTROLLERS["scn0"].colour.lower() and colours["scratch"] != colours["adapted"]
    assert (lines["adapted"].get_linestyle(), lines["scratch"].get_linestyle()) == ("-", "--")
    _legend_clear_of_every_axes(figure)


def test_the_comparison_is_at_equal_steps_and_its_section_says_so(study):
    from decloco.reporting.adaptation import compare, read_adaptation, section

    methods = read_adaptation(study)
    comparison = compare(methods["adapted"], methods["scratch"])
    assert comparison.bodies == 2 and comparison.budgets == (4000, 8000)
    ours = [methods["adapted"].at(8000)[key] for key in sorted(methods["adapted"].runs)]
    assert comparison.adapted_medians[-1] == pytest.approx(np.median(ours))
    lines = "\n".join(section(methods, [("adapted", "scratch")], None, ["gen-9-0002"], ["spider"], minutes=2))
    assert "## A body it has never seen, after 2 minutes" in lines and "**adapted against scratch** (2 bodies" in lines
    assert "of 1 held-out bodies" in lines


def test_each_budget_gives_the_shares_of_bodies_at_a_quarter_and_half_a_metre_adapted_and_from_scratch():
    """The pair's table, at each budget: the share of bodies whose last point so far is at 0.25 m
    and at 0.5 m or more, adapted / from scratch (hand-counted from the curves)."""
    from decloco.reporting.adaptation import AdaptedRun, Method, section

    M = 1_000_000
    curves = {"adapted": {"a": ((0, 0.0), (M, 0.3), (2 * M, 0.6)), "b": ((0, 0.0), (M, 0.1), (2 * M, 0.2)),
                          "c": ((0, 0.0), (M, 0.6), (2 * M, 0.7))},
              "scratch": {"a": ((M, 0.0), (2 * M, 0.3)), "b": ((M, 0.26), (2 * M, 0.5)), "c": ((M, 0.1), (2 * M, 0.1))}}
    methods = {name: Method(name, {(body, 0): AdaptedRun(body, 0, curve, curve[-1][1], 2 * M, 1.0,
                                                         "x" if name == "adapted" else "", "all")
                                   for body, curve in runs.items()}) for name, runs in curves.items()}
    rows = [line for line in section(methods, [("adapted", "scratch")], None, [], [], minutes=2)
            if line.startswith(("| 1.00 M", "| 2.00 M"))]
    assert [row.rsplit(" | ", 2)[1:] for row in rows] == [["67% / 33%", "33% / 0% |"], ["67% / 67%", "67% / 33% |"]]


def test_the_goal_counts_bodies_not_body_seed_pairs():
    """Two seeds a body: a held-out body is there when half its seeds are, and both test bodies
    count once each (with pairs, 3 of 6 held-out pairs and 4 test pairs for 2 bodies: 'not both')."""
    from decloco.reporting.adaptation import AdaptedRun, Method, goal

    finals = {"a": (0.6, 0.7), "b": (0.6, 0.1), "c": (0.2, 0.1), "babyb": (0.6, 0.9), "gecko": (0.5, 0.8)}
    method = Method("m", {(body, seed): AdaptedRun(body, seed, ((0, 0.0), (10, dx)), dx, 10, 1.0, "x", "all")
                          for body, values in finals.items() for seed, dx in enumerate(values)})
    share, tests, counted = goal(method, None, ["a", "b", "c"], ["babyb", "gecko"])
    assert (share, tests, counted) == (pytest.approx(2 / 3), True, 3)
    # a specialist below 0.5 m: 80 % of it is enough, for that body and seed
    ceiling = Method("s", {("c", 0): AdaptedRun("c", 0, ((10, 0.24),), 0.24, 10, 1.0, "", ""),
                           ("c", 1): AdaptedRun("c", 1, ((10, 0.1),), 0.1, 10, 1.0, "", "")})
    assert goal(method, ceiling, ["a", "b", "c"], ["babyb", "gecko"])[0] == pytest.approx(1.0)


def test_the_bootstrap_interval_holds_the_median_and_narrows_with_more_bodies():
    from decloco.reporting.adaptation import interval

    rng = np.random.default_rng(5)
    small, large = rng.normal(0.3, 0.2, 10), rng.normal(0.3, 0.2, 400)
    point, low, high = interval(small)
    assert point == np.median(small) and low <= point <= high
    _, large_low, large_high = interval(large)
    assert large_high - large_low < high - low
    assert abs(large_high - large_low - 2 * 1.96 * 1.2533 * 0.2 / np.sqrt(400)) < 0.02  # the median's normal width
    assert interval([0.4, 0.4, 0.4]) == (0.4, 0.4, 0.4)


@pytest.mark.parametrize("phase", ["pilot", "study"])
def test_the_manuals_adaptation_sections_are_the_committed_runs_own_numbers(phase):
    import importlib.util

    spec = importlib.util.spec_from_file_location("adaptation_study", ROOT / "studies" / "adaptation.py")
    driver = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(driver)
    page = (ROOT / "docs" / "adaptation.md").read_text()
    assert driver.docs_block(phase) in page  # regenerate with: studies/adaptation.py publish PHASE
    assert (ROOT / "docs" / "adaptation" / f"{phase}-curves.png").is_file()


def test_the_default_folder_is_one_plain_name_under_runs(tmp_path, monkeypatch):
    from decloco.cli.adapt import default_adapt_directory

    monkeypatch.chdir(tmp_path)
    path = default_adapt_directory("studies/x/best.json", ["my robot:v2", "gecko"])
    assert path.parent == Path("runs") and path.name.startswith("adapt-x-my-robot-v2-")
    path = default_adapt_directory("../models/.wave.json", [".hidden"])
    assert path.parent == Path("runs") and path.name.startswith("adapt-wave-hidden-")
