"""The Python API at the top (docs/python-api.md): decloco.bodies, train, resume, load, evaluate
return what the commands print, and the example notebook runs as written."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import decloco
from decloco.reporting.runs import Run, SavedSolution

ROOT = Path(__file__).parent.parent
MODEL = ROOT / "models" / "decloco.json"


def test_import_decloco_loads_neither_the_engine_nor_torch():
    code = "import sys, decloco; print(sorted(m for m in ('torch', 'mujoco', 'evotorch') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"
    assert {"train", "resume", "evaluate", "load", "bodies", "UserError"} <= set(dir(decloco))


def test_bodies_is_the_body_set_users_type():
    named = decloco.bodies("train,gecko,generated:3:1,-insect")
    assert [body.name for body in named[:4]] == ["babya", "spider", "ant", "gecko"]
    assert len(named) == 7 and len(decloco.bodies()) == 22  # standard by default
    assert repr(named[0]) == f"Body('babya': {named[0].num_hinges} hinges, {named[0].num_bricks} bricks)"
    assert decloco.bodies.standard_names() == decloco.bodies.standard.standard_names()  # still the package
    with pytest.raises(decloco.UserError, match="nosuchbody"):
        decloco.bodies("nosuchbody")


def test_load_tells_a_run_directory_from_a_params_file(tmp_path):
    solution = decloco.load(MODEL)
    assert isinstance(solution, SavedSolution) and solution.controller.name == "decloco"
    assert solution.params.shape == (solution.controller.num_params,)
    with pytest.raises(decloco.UserError, match="no such run directory or params file"):
        decloco.load(tmp_path / "missing.json")
    with pytest.raises(decloco.UserError, match="not a run directory"):
        decloco.load(tmp_path)


def test_evaluate_gives_the_numbers_of_decloco_evaluate(run_cli):
    args = [str(MODEL), "--bodies", "spider,gecko", "--repeats", "3", "--seconds", "1", "--threads", "1", "--json"]
    code, out, err = run_cli("evaluate", *args)
    assert code == 0, err
    printed = json.loads(out)
    report = decloco.evaluate(MODEL, "spider,gecko", repeats=3, seconds=1.0, threads=1)
    assert list(report.bodies) == ["spider", "gecko"]
    for name in ("spider", "gecko"):
        assert report.bodies[name].median("displacement_x").tolist() == printed["bodies"][name]["median"]["displacement_x"]
        assert report.bodies[name].mean("fitness").tolist() == printed["bodies"][name]["fitness"]
    assert report.fitness.tolist() == printed["fitness"]
    assert "gecko" in repr(report) and "dx" in repr(report)
    # the same solution as an object, and as an array with its controller
    solution = decloco.load(MODEL)
    again = decloco.evaluate(solution.params[None], "spider", controller="decloco", repeats=3, threads=1,
                             simulation=solution.simulation, seconds=1.0)
    assert np.array_equal(again.bodies["spider"].terms["displacement_x"], report.bodies["spider"].terms["displacement_x"])
    listed = decloco.evaluate(solution, ["spider"], repeats=3, threads=1, seconds=1.0)  # names as a list
    assert np.array_equal(listed.bodies["spider"].terms["displacement_x"], report.bodies["spider"].terms["displacement_x"])
    with pytest.raises(decloco.UserError, match="controller="):
        decloco.evaluate(solution.params[None], "spider")
    with pytest.raises(decloco.UserError, match="holds decloco parameters, not scn0"):
        decloco.evaluate(solution, "spider", controller="scn0")
    with pytest.raises(decloco.UserError, match="seconds"):
        decloco.evaluate(solution, "spider", seconds=0.001)


def test_train_and_resume_return_the_run_as_the_command_writes_it(tmp_path, run_cli):
    run = decloco.train(tmp_path / "api", preset="smoke", generations=1, threads=1, progress=False,
                        log=["tensorboard"])
    assert isinstance(run, Run) and run.generations["generation"].tolist() == [1]
    run = decloco.resume(run.path, generations=2, progress=False)  # with the trackers it was started with
    assert run.generations["generation"].tolist() == [1, 2]
    from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

    events = EventAccumulator(str(run.path / "tensorboard"))
    events.Reload()
    assert [event.step for event in events.Scalars("fitness/best")] == [1, 2]
    code, _, err = run_cli("train", "--preset", "smoke", "--threads", "1", "--out", str(tmp_path / "cli"))
    assert code == 0, err
    cli = decloco.load(tmp_path / "cli")
    assert np.array_equal(cli.best.params, run.best.params)  # the same run, bit for bit
    assert np.array_equal(cli.generations["best"], run.generations["best"])
    with pytest.raises(decloco.UserError, match=r"\[run\] popsize"):
        decloco.train(tmp_path / "bad", preset="smoke", popsize=-2, progress=False)
    assert not (tmp_path / "bad").exists()


def test_the_example_notebook_runs(tmp_path):
    nbformat = pytest.importorskip("nbformat", reason="the test extra installs nbformat")
    nbclient = pytest.importorskip("nbclient", reason="the test extra installs nbclient")
    notebook = nbformat.read(ROOT / "examples" / "first-steps.ipynb", as_version=4)
    nbclient.NotebookClient(notebook, timeout=300, kernel_name="python3",
                            resources={"metadata": {"path": str(ROOT / "examples")}}).execute()
    outputs = "".join(output.get("text", "") + json.dumps(output.get("data", {}))
                      for cell in notebook.cells if cell.cell_type == "code" for output in cell.get("outputs", []))
    assert "Error" not in outputs and "Traceback" not in outputs
    assert "Body('gecko'" in outputs and "dx" in outputs and "generation" in outputs


def test_the_command_line_starts_without_torch_or_evotorch():
    """`decloco --help`, `view`, `report`, `evaluate` start in a second, not after importing the
    optimiser (and the trackers EvoTorch imports when they are installed)."""
    code = ("import sys, decloco.cli; print(sorted(m for m in ('torch', 'evotorch', 'mlflow', 'wandb', 'tensorboard')"
            " if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_training_imports_evotorch_without_its_optional_loggers_and_leaves_them_importable():
    code = ("import importlib, importlib.util, sys, decloco.evolution.training, evotorch.logging as l, "
            "evotorch.algorithms.pycmaes as p\n"
            "print(sorted(m for m in ('mlflow', 'wandb', 'cma', 'pandas') if m in sys.modules), l.mlflow, p.cma)\n"
            "found = [m for m in ('mlflow', 'wandb', 'cma', 'pandas') if importlib.util.find_spec(m) is not None]\n"
            "print(all(importlib.import_module(m) is not None for m in found), len(found))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    assert out[0] == "[] None None"
    assert out[1].startswith("True")  # whichever of them is installed still imports afterwards


def test_an_observer_that_fails_to_start_closes_the_ones_started_before_it(tmp_path):
    """A tracker that cannot open its store stops the run in its own words, and the observers
    already started (another tracker, the progress display) hear that the run finished."""
    from decloco.evolution import Observer

    class Recording(Observer):
        def __init__(self):
            self.events = []

        def started(self, info):
            self.events.append("started")

        def finished(self, info, completed):
            self.events.append(("finished", completed))

    class Broken(Observer):
        def started(self, info):
            raise decloco.UserError("the tracker's store is gone")

    recording, after = Recording(), Recording()
    with pytest.raises(decloco.UserError, match="store is gone"):
        decloco.train(tmp_path / "run", preset="smoke", generations=1, threads=1, progress=False,
                      observers=(recording, Broken(), after))
    assert recording.events == ["started", ("finished", False)] and after.events == []
