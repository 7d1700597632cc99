"""Training (docs/training.md): presets, the run directory, exact resume, refusals, Ray actors.

Every run here is the smoke preset (8 solutions, 2 bodies, 0.25 s episodes) or a variant of it
with 3 generations, so the whole file stays within a few minutes on 2 cores.
"""

from __future__ import annotations

import csv
import json
import pickle
import shutil
import signal
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

from decloco.controllers import read_params
from decloco.evolution import config_from_params_metadata, load_config
from decloco.evolution.cluster import cluster_address
from decloco.evolution.config import config_from_dict
from decloco.evolution.rundir import read_checkpoint
from decloco.fitness import FitnessConfig
from decloco.simulation import SimulationConfig
from test_faults import kill_at_checkpoint

DECLOCO = [str(Path(sys.executable).with_name("decloco"))]  # the console script of this venv
# EvoTorch still calls torch.jit.script, which this torch deprecates: not ours to fix.
pytestmark = pytest.mark.filterwarnings("ignore:`torch.jit.script` is deprecated:DeprecationWarning")

# The variant most tests use: smoke, 3 generations, the best of generation 2 kept as the paper's 150th.
SMOKE3 = """
[run]
generations = 3
read_best_at = 2
"""


def csv_rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "generations.csv", newline="") as stream:
        return list(csv.DictReader(stream))


def without_wall_time(rows: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in row.items() if k != "wall_seconds"} for row in rows]


@pytest.fixture(scope="module")
def smoke3_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("config") / "smoke3.toml"
    path.write_text(SMOKE3)
    return path


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory, smoke3_file) -> Path:
    """A 3-generation run that nothing stopped: what every other way of getting there must equal."""
    from decloco.cli import main

    out = tmp_path_factory.mktemp("runs") / "uninterrupted"
    main(["train", "--preset", "smoke", "--config", str(smoke3_file), "--out", str(out)])
    return out


# --- presets and config -------------------------------------------------------------------------


def test_paper_preset_is_the_papers_table():
    config = load_config(preset="paper")
    assert (config.run.popsize, config.run.generations, config.run.read_best_at) == (254, 400, 150)
    assert config.run.bodies == ("babya", "insect", "spider", "ant")
    assert (config.run.neighbours, config.run.sinusoids) == (4, 16)
    optimizer = config.optimizer
    assert optimizer.radius_init == 2.5
    assert optimizer.max_speed == pytest.approx(2.5 / 15, rel=1e-15)
    assert optimizer.center_learning_rate == pytest.approx(optimizer.max_speed / 2, rel=1e-15)
    assert (optimizer.momentum, optimizer.stdev_learning_rate, optimizer.ranking) == (0.9, 0.1, "centered")
    assert optimizer.symmetric and (optimizer.init_low, optimizer.init_high) == (-1.0, 1.0)
    assert config.simulation == SimulationConfig() and config.fitness == FitnessConfig()


def test_quick_and_smoke_presets_are_small():
    quick, smoke, study = load_config(preset="quick"), load_config(preset="smoke"), load_config(preset="study")
    assert (study.run.popsize, study.run.generations, study.simulation.integrator) == (32, 20, "rk4")
    assert (quick.run.popsize, quick.run.generations) == (32, 60)
    assert quick.fitness != load_config(preset="paper").fitness
    assert (smoke.run.popsize, smoke.run.generations, smoke.simulation.seconds) == (8, 2, 0.25)
    assert smoke.run.bodies == ("spider", "gecko") and smoke.run.checkpoint_every == 1


def test_study_preset_is_the_studys_walking_formulation_and_the_paper_config_restores_the_paper():
    """study = studies/configs/walk.toml (what the study's scripts train); study + paper.toml = the
    paper preset's method; quick = study searched on implicitfast for three times the generations,
    judged on RK4 (docs/fitness-study.md §10), and nothing else."""
    studies = Path(__file__).parent.parent / "studies" / "configs"
    study = load_config(preset="study")
    assert load_config(preset="study", config_file=studies / "walk.toml") == study
    paper, restored = load_config(preset="paper"), load_config(preset="study", config_file=studies / "paper.toml")
    assert (restored.fitness, restored.optimizer) == (paper.fitness, paper.optimizer)
    quick = load_config(preset="quick")
    assert quick.simulation.integrator == "implicitfast" and quick.judge_simulation.integrator == "rk4"
    assert quick.run.generations == 3 * study.run.generations
    assert quick.run.generations // quick.run.center_every == study.run.generations // study.run.center_every
    assert load_config(preset="study", overrides={
        "run": {"generations": quick.run.generations, "center_every": quick.run.center_every},
        "simulation": {"integrator": "implicitfast"}}) == quick


def test_a_config_file_overrides_only_the_keys_it_names(tmp_path):
    path = tmp_path / "mine.toml"
    path.write_text("[fitness]\naggregate = \"mean\"\n[run]\nseed = 7\n")
    config = load_config(preset="smoke", config_file=path)
    smoke = load_config(preset="smoke")
    assert config.fitness.aggregate == "mean" and config.run.seed == 7
    assert config.fitness.distance_weight == smoke.fitness.distance_weight
    assert config.run.popsize == smoke.run.popsize and config.simulation == smoke.simulation


def test_run_bodies_take_mirrored_tokens_and_record_what_they_mirror_by_absolute_path(tmp_path, monkeypatch):
    """``mirrored:TOKEN`` and ``NAME-mirror`` are body-set tokens in ``[run] bodies`` as on the
    command line; a file or folder inside them is recorded by absolute path, so a resumed run
    finds it from anywhere (they were once taken for file names and refused)."""
    from decloco.bodies import generate_bodies
    from decloco.bodies.generator import write_body_files

    folder = tmp_path / "mine"
    write_body_files(generate_bodies(1, 4), folder)  # one body file, gen-4-0000.json
    monkeypatch.chdir(tmp_path)
    config = load_config(preset="smoke", overrides={"run": {"bodies": [
        "mirrored:generated:3:2", "spider-mirror", "mirrored:mine", "mirrored:gecko"]}})
    assert config.run.bodies == ("mirrored:generated:3:2", "spider-mirror", f"mirrored:{folder}", "mirrored:gecko")
    names = [body.name for body in config.bodies()]
    assert names[:6] == ["gen-2-0000", "gen-2-0000-mirror", "gen-2-0001", "gen-2-0001-mirror", "gen-2-0002",
                         "gen-2-0002-mirror"]
    assert names[6:] == ["spider-mirror", "gen-4-0000", "gen-4-0000-mirror", "gecko", "gecko-mirror"]
    monkeypatch.chdir(folder)  # read back elsewhere: the same bodies
    assert [body.name for body in config_from_dict(tomllib.loads(config.to_toml())).bodies()] == names


def test_scn0_always_has_no_neighbours():
    config = load_config(preset="smoke", overrides={"run": {"controller": "scn0"}})
    assert config.run.neighbours == 0 and config.controller().num_params == 56


def test_resolved_config_reads_back_identical():
    config = load_config(preset="quick", overrides={"run": {"controller": "mlp4", "seed": 3}})
    assert config_from_dict(tomllib.loads(config.to_toml())) == config


def test_ray_address_comes_from_the_flag_then_the_environment(monkeypatch):
    monkeypatch.setenv("RAY_ADDRESS", "10.0.0.1:6379")
    assert cluster_address(None) == "10.0.0.1:6379"
    assert cluster_address("10.0.0.2:6379") == "10.0.0.2:6379"
    monkeypatch.delenv("RAY_ADDRESS")
    assert cluster_address(None) is None


# --- a run directory ----------------------------------------------------------------------------


def test_smoke_training_writes_every_artefact(tmp_path, run_cli):
    out = tmp_path / "run"
    code, stdout, stderr = run_cli("train", "--preset", "smoke", "--out", str(out))
    assert code == 0, stderr
    assert "generation 2/2" in stdout  # not a terminal: one plain line per generation

    config = config_from_dict(tomllib.loads((out / "config.toml").read_text()))
    assert config == load_config(preset="smoke")

    rows = csv_rows(out)
    assert [row["generation"] for row in rows] == ["1", "2"]
    columns = list(rows[0])
    assert columns[:7] == ["generation", "best", "median", "mean", "worst", "best_ever", "stdev_norm"]
    for body in ("spider", "gecko"):
        for term in ("fitness", "distance", "movement", "asymmetry", "displacement_x"):
            assert f"{body}_{term}" in columns
    assert columns[-2:] == ["wall_seconds", "floor_episodes"]
    for row in rows:
        assert float(row["worst"]) <= float(row["median"]) <= float(row["best"]) <= float(row["best_ever"])
        # the generation's best is the min over its bodies (the paper's aggregate)
        assert float(row["best"]) == min(float(row["spider_fitness"]), float(row["gecko_fitness"]))

    controller, params, metadata = read_params(out / "best_sample.json")
    assert controller.name == "decloco" and params.shape == (controller.num_params,)
    assert metadata["fitness"] == max(float(row["best"]) for row in rows)
    assert read_params(out / "best.json")[2]["kind"] == "selected"  # chosen on perturbed episodes
    assert (out / "center.json").exists()
    assert metadata["seed"] == 0 and metadata["generation"] in (1, 2)
    assert set(metadata["terms"]) == {"spider", "gecko"}
    rebuilt = config_from_params_metadata(metadata)  # reporting needs nothing but best.json
    assert rebuilt == config
    assert SimulationConfig(**metadata["config"]["simulation"]) == config.simulation
    assert FitnessConfig(**metadata["config"]["fitness"]) == config.fitness

    checkpoint = read_checkpoint(out / "checkpoint.pkl")
    assert checkpoint.generation == 2 and checkpoint.config == config
    assert not (out / "best_gen150.json").exists()  # generation 150 not reached


def test_best_of_the_generation_read_at_is_kept(uninterrupted):
    rows = csv_rows(uninterrupted)
    _, params, metadata = read_params(uninterrupted / "best_gen2.json")
    assert metadata["generation"] == 2 and metadata["fitness"] == float(rows[1]["best"])
    assert float(rows[1]["spider_fitness"]) == metadata["terms"]["spider"]["fitness"]


def test_best_sample_json_reproduces_its_fitness(uninterrupted):
    from decloco.bodies import build_model, resolve_body
    from decloco.fitness import evaluate
    from decloco.simulation import Engine
    from decloco.simulation.perturbation import episode_perturbations

    controller, params, metadata = read_params(uninterrupted / "best_sample.json")
    config = config_from_params_metadata(metadata)
    robots = [build_model(resolve_body(b), torque_limited=config.simulation.torque_limited) for b in config.run.bodies]
    # The episodes it was scored on: its generation's micro-perturbation draws, from the run's seed.
    simulation, repeats = config.simulation, config.fitness.repeats
    assert simulation.perturbation > 0 and repeats == 2  # the smoke preset trains on perturbed episodes
    key = (config.run.seed, metadata["generation"])
    noise = [episode_perturbations(r.body.name, r.num_hinges, simulation.num_controls, simulation.perturbation, key,
                                   repeats, 1) for r in robots]
    with Engine(robots, config=simulation, threads=1) as engine:
        evaluation = evaluate(engine, controller, params[None], config.fitness, repeats=repeats, target_noise=noise)
        unperturbed = evaluate(engine, controller, params[None], config.fitness)
    assert evaluation.fitness[0] == metadata["fitness"]
    assert unperturbed.fitness[0] != metadata["fitness"]


def test_an_existing_run_directory_is_never_overwritten(uninterrupted, run_cli):
    before = (uninterrupted / "generations.csv").read_text()
    code, _, stderr = run_cli("train", "--preset", "smoke", "--out", str(uninterrupted))
    assert code == 1 and "--resume" in stderr and "Traceback" not in stderr
    assert (uninterrupted / "generations.csv").read_text() == before


# --- resuming -----------------------------------------------------------------------------------


def test_stop_and_resume_equals_uninterrupted(tmp_path, smoke3_file, uninterrupted, run_cli):
    out = tmp_path / "resumed"
    assert run_cli("train", "--preset", "smoke", "--config", str(smoke3_file), "--generations", "2",
                   "--out", str(out))[0] == 0
    assert len(csv_rows(out)) == 2
    # another thread count on the way: it changes where episodes run, never what they give
    code, _, stderr = run_cli("train", "--resume", str(out), "--generations", "3", "--threads", "1")
    assert code == 0, stderr
    assert without_wall_time(csv_rows(out)) == without_wall_time(csv_rows(uninterrupted))
    for name in ("best.json", "best_sample.json", "center.json", "best_gen2.json"):
        resumed, reference = (json.loads((run / name).read_text()) for run in (out, uninterrupted))
        assert resumed["config"]["run"].pop("threads") == 1
        reference["config"]["run"].pop("threads")
        assert resumed == reference


def test_resume_of_a_finished_run_does_nothing(uninterrupted, run_cli):
    before = (uninterrupted / "generations.csv").read_text()
    code, stdout, _ = run_cli("train", "--resume", str(uninterrupted))
    assert code == 0 and "nothing to do" in stdout
    assert (uninterrupted / "generations.csv").read_text() == before


def test_kill_9_mid_run_then_resume_equals_uninterrupted(tmp_path, smoke3_file, uninterrupted, run_cli):
    out = tmp_path / "killed"
    process = subprocess.Popen(
        [*DECLOCO, "train", "--preset", "smoke", "--config", str(smoke3_file), "--out", str(out)],
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True,
    )
    kill_at_checkpoint(process, out, 1)
    assert process.returncode == -signal.SIGKILL, process.stderr.read().decode()
    done = read_checkpoint(out / "checkpoint.pkl").generation
    assert 1 <= done < 3
    with open(out / "generations.csv", "a") as stream:
        stream.write("3,-1.5,-2")  # as if the kill had torn a row in half

    code, _, stderr = run_cli("train", "--resume", str(out))
    assert code == 0, stderr
    assert without_wall_time(csv_rows(out)) == without_wall_time(csv_rows(uninterrupted))
    assert read_params(out / "best.json")[1].tolist() == read_params(uninterrupted / "best.json")[1].tolist()


# --- refusals -----------------------------------------------------------------------------------

BAD_CONFIGS = {
    "unknown key": ("[run]\npopsise = 8\n", "[run] popsise"),
    "unknown section": ("[runn]\nseed = 1\n", "[runn]"),
    "wrong type": ("[run]\ngenerations = \"many\"\n", "[run] generations"),
    "odd popsize": ("[run]\npopsize = 9\n", "[run] popsize"),
    "non-positive count": ("[simulation]\ncontrol_period = 0\n", "[simulation] control_period"),
    "unknown controller": ("[run]\ncontroller = \"cppn\"\n", "[run] controller"),
    "unknown body": ("[run]\nbodies = [\"spider\", \"dragon\"]\n", "dragon"),
    "bad fitness form": ("[fitness]\ndistance = \"cubed\"\n", "fitness.distance"),
    "bad momentum": ("[optimizer]\nmomentum = 1.5\n", "[optimizer] momentum"),
    "not TOML": ("[run\n", "not valid TOML"),
}


@pytest.mark.parametrize("case", sorted(BAD_CONFIGS))
def test_a_bad_config_file_is_refused_in_one_line(case, tmp_path, run_cli):
    text, named = BAD_CONFIGS[case]
    path = tmp_path / "bad.toml"
    path.write_text(text)
    code, _, stderr = run_cli("train", "--preset", "smoke", "--config", str(path), "--out", str(tmp_path / "run"))
    assert code == 1
    assert stderr.startswith("decloco: error:") and stderr.count("\n") == 1 and named in stderr
    assert not (tmp_path / "run").exists()  # refused before anything ran


BAD_FLAGS = {
    "odd popsize": (["--popsize", "7"], "--popsize"),
    "no generations": (["--generations", "0"], "--generations"),
    "negative threads": (["--threads", "-1"], "--threads"),
    "negative seed": (["--seed", "-1"], "--seed"),
    "negative actors": (["--actors", "-2"], "--actors"),
    "unknown body": (["--bodies", "spider,dragon"], "dragon"),
    "no bodies": (["--bodies", ","], "[run] bodies"),
    "missing config file": (["--config", "/nonexistent/mine.toml"], "/nonexistent/mine.toml"),
    "ray address without actors": (["--ray-address", "127.0.0.1:6379"], "--actors"),
    "more actors than solutions": (["--actors", "9"], "[run] actors"),
}


@pytest.mark.parametrize("case", sorted(BAD_FLAGS))
def test_a_bad_flag_is_refused_in_one_line(case, tmp_path, run_cli):
    flags, named = BAD_FLAGS[case]
    code, _, stderr = run_cli("train", "--preset", "smoke", *flags, "--out", str(tmp_path / "run"))
    assert code == 1
    assert stderr.startswith("decloco: error:") and stderr.count("\n") == 1 and named in stderr
    assert not (tmp_path / "run").exists()


def test_resume_refuses_a_missing_or_broken_run_directory(tmp_path, uninterrupted, run_cli):
    code, _, stderr = run_cli("train", "--resume", str(tmp_path / "nowhere"))
    assert code == 1 and "no such run directory" in stderr

    (tmp_path / "empty").mkdir()
    code, _, stderr = run_cli("train", "--resume", str(tmp_path / "empty"))
    assert code == 1 and "checkpoint.pkl" in stderr and "Traceback" not in stderr

    broken = tmp_path / "broken"
    shutil.copytree(uninterrupted, broken)
    data = (broken / "checkpoint.pkl").read_bytes()
    (broken / "checkpoint.pkl").write_bytes(data[: len(data) // 2])
    code, _, stderr = run_cli("train", "--resume", str(broken))
    assert code == 1 and "corrupt checkpoint" in stderr and stderr.count("\n") == 1

    (broken / "checkpoint.pkl").write_bytes(pickle.dumps({"something": "else"}))
    code, _, stderr = run_cli("train", "--resume", str(broken))
    assert code == 1 and "not a decloco checkpoint" in stderr


def test_resume_refuses_to_change_the_runs_settings(uninterrupted, run_cli):
    code, _, stderr = run_cli("train", "--resume", str(uninterrupted), "--popsize", "16")
    assert code == 1 and "--popsize" in stderr
    code, _, stderr = run_cli("train", "--resume", str(uninterrupted), "--generations", "2")
    assert code == 1 and "already has 3 generations" in stderr


# --- Ray ----------------------------------------------------------------------------------------


# Ray: test_faults_ray trains on two actors of a cluster of its own and of a head on loopback, kills
# an actor, and resumes (on the head, on two actors again) to the local run's bytes.


def test_a_folder_left_with_only_its_lock_takes_a_new_run_and_a_held_lock_refuses_one(tmp_path, run_cli):
    """A process stopped between taking a run directory's lock and writing its config leaves only
    ``.lock``: no run to resume, so --out takes the folder. A lock a live process holds refuses
    train and adapt in one line, and writes nothing; a lock beside any other file is a used folder."""
    import fcntl

    stale = tmp_path / "stale"
    stale.mkdir()
    (stale / ".lock").touch()
    code, _, err = run_cli("train", "--preset", "smoke", "--threads", "1", "--out", str(stale))
    assert code == 0, err
    assert read_checkpoint(stale / "checkpoint.pkl").generation == 2 and (stale / "best.json").is_file()

    held = tmp_path / "held"
    held.mkdir()
    with open(held / ".lock", "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        for args in (["train", "--preset", "smoke", "--out", str(held)],
                     ["adapt", str(stale), "--body", "spider", "--out", str(held)]):
            code, _, err = run_cli(*args)
            assert code == 1 and err.count("\n") == 1 and "is in use by another decloco train process" in err, err
            assert [path.name for path in held.iterdir()] == [".lock"]

    odd = tmp_path / "odd"
    (odd / ".lock").mkdir(parents=True)  # a lock that cannot be opened: one line, not a traceback
    code, _, err = run_cli("train", "--preset", "smoke", "--out", str(odd))
    assert code == 1 and err.count("\n") == 1 and "cannot open the run directory's lock" in err, err

    used = tmp_path / "used"
    used.mkdir()
    (used / ".lock").touch()
    (used / "notes.txt").write_text("mine\n")
    for args, hint in ((["train", "--preset", "smoke", "--out", str(used)], "or continue that run with --resume"),
                       (["adapt", str(stale), "--body", "spider", "--out", str(used)],
                        "or continue a stopped adaptation with decloco train --resume")):
        code, _, err = run_cli(*args)
        assert code == 1 and "already exists and is not empty" in err and hint in err, err
        assert sorted(path.name for path in used.iterdir()) == [".lock", "notes.txt"]


def test_a_folder_left_before_its_first_checkpoint_takes_a_new_run_and_resume_says_so(tmp_path, run_cli):
    """A training stopped after writing its config and the header of generations.csv, but before
    the checkpoint of generation 0, leaves what RunDirectory.create writes: nothing to resume, so
    resume says to train again (one line), and --out takes the folder. With one generation in its
    CSV, or a file of the user's beside it, the folder is a used one and is refused."""
    from decloco.evolution.rundir import RunDirectory

    config = load_config(preset="smoke")
    early = tmp_path / "early"
    RunDirectory.create(early, config).close()  # what the window leaves: lock, config, CSV header
    assert sorted(path.name for path in early.iterdir()) == [".lock", "config.toml", "generations.csv"]
    code, _, err = run_cli("train", "--resume", str(early))
    assert code == 1 and err.count("\n") == 1 and "stopped before its first checkpoint" in err, err
    assert f"decloco train --out {early}" in err, err
    assert sorted(path.name for path in early.iterdir()) == [".lock", "config.toml", "generations.csv"]
    code, _, err = run_cli("train", "--preset", "smoke", "--threads", "1", "--out", str(early))
    assert code == 0, err
    assert read_checkpoint(early / "checkpoint.pkl").generation == 2 and (early / "best.json").is_file()

    for name, extra in (("row", None), ("mine", "notes.txt")):
        used = tmp_path / name
        RunDirectory.create(used, config).close()
        if extra is None:
            with open(used / "generations.csv", "a") as stream:
                stream.write("1,0.1\n")  # a generation was written: not a start to throw away
        else:
            (used / extra).write_text("mine\n")
        before = {path.name: path.read_bytes() for path in used.iterdir()}
        code, _, err = run_cli("train", "--preset", "smoke", "--out", str(used))
        assert code == 1 and "already exists and is not empty" in err, err
        assert {path.name: path.read_bytes() for path in used.iterdir()} == before
        code, _, err = run_cli("train", "--resume", str(used))
        assert code == 1 and "nothing to resume (is it a decloco run directory?)" in err, err


def test_a_run_directory_that_fails_to_write_its_config_lets_go_of_its_lock(tmp_path, monkeypatch):
    """A full disk at the config: the error, and the lock released, so that the same process (a
    notebook) can try the same folder again, and finds it free."""
    from decloco.errors import UserError
    from decloco.evolution import rundir

    config, path = load_config(preset="smoke"), tmp_path / "run"

    def full(*args, **kwargs):
        raise UserError("no space left on device")

    with monkeypatch.context() as patch:
        patch.setattr(rundir, "atomic_write_text", full)
        with pytest.raises(UserError, match="no space left") as failed:
            rundir.RunDirectory.create(path, config)
    assert [entry.name for entry in path.iterdir()] == [".lock"]
    # the failure's traceback is still held (as a notebook holds its last one), and with it its frames
    with rundir.RunDirectory.create(path, config) as run:
        assert (run.path / "config.toml").is_file() and failed.traceback
