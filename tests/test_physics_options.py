"""[simulation] integrator and timestep: a choice of physics, RK4 at 1 ms staying the default."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from decloco.bodies import build_model, standard_body
from decloco.controllers import make_controller, random_params
from decloco.errors import UserError
from decloco.evolution import load_config
from decloco.fitness import evaluate
from decloco.simulation import SimulationConfig, make_engine


def test_the_default_is_rk4_at_one_millisecond():
    model = build_model(standard_body("spider")).model
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4 and model.opt.timestep == 0.001
    config = load_config(preset="paper").simulation
    assert (config.integrator, config.timestep) == ("rk4", 0.001)


def test_another_integrator_and_timestep_are_other_physics():
    controller = make_controller("decloco")
    params = random_params(controller, 2, 4)
    results = {}
    for integrator, timestep in (("rk4", 0.001), ("implicitfast", 0.001), ("implicitfast", 0.002)):
        simulation = SimulationConfig(seconds=0.5, integrator=integrator, timestep=timestep)
        robot = build_model(standard_body("spider"), **simulation.model_options())
        assert robot.model.opt.timestep == timestep
        with make_engine([robot], simulation, 1) as engine:
            results[integrator, timestep] = evaluate(engine, controller, params)
    assert simulation.steps == 250 and simulation.num_controls == 15  # control_period counts physics steps
    rk4 = results["rk4", 0.001].bodies["spider"]["displacement_x"]
    implicit = results["implicitfast", 0.001].bodies["spider"]["displacement_x"]
    coarse = results["implicitfast", 0.002].bodies["spider"]["displacement_x"]
    assert np.all(np.isfinite(implicit)) and not np.array_equal(rk4, implicit)
    assert np.all(np.isfinite(coarse)) and not np.array_equal(coarse, implicit)


def test_an_engine_refuses_models_compiled_for_another_timestep():
    robot = build_model(standard_body("spider"), timestep=0.002)
    with pytest.raises(ValueError, match="compiled with timestep 0.002"):
        make_engine([robot], SimulationConfig(), 1)


@pytest.mark.parametrize("section, message", [
    ({"integrator": "leapfrog"}, "unknown integrator 'leapfrog'"),
    ({"timestep": 0.0}, "[simulation] timestep must be positive"),
    ({"timestep": 0.5}, "[simulation] timestep must be at most 0.01"),
])
def test_bad_physics_settings_are_refused(tmp_path, section, message):
    path = tmp_path / "c.toml"
    path.write_text("[simulation]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in section.items()))
    with pytest.raises(UserError) as error:
        load_config(preset="smoke", config_file=path)
    assert message in str(error.value)


# --- [judge]: search on cheaper physics, judge on RK4 -------------------------------------------

JUDGED = """
[run]
generations = 3
read_best_at = 2
[simulation]
integrator = "implicitfast"
[judge]
integrator = "rk4"
"""


def test_a_run_trained_on_implicitfast_selects_on_rk4_and_resumes_exactly(tmp_path, run_cli):
    import json

    from decloco.controllers import read_params
    from decloco.evolution import config_from_params_metadata
    from decloco.evolution.rundir import read_checkpoint
    from decloco.fitness import FitnessConfig
    from decloco.simulation.perturbation import DEFAULT_SIGMA, episode_perturbations
    from decloco.evolution.training import SELECTION_STREAM

    config_file = tmp_path / "judged.toml"
    config_file.write_text(JUDGED)
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    assert run_cli("train", "--preset", "smoke", "--config", str(config_file), "--out", str(whole))[0] == 0
    assert run_cli("train", "--preset", "smoke", "--config", str(config_file), "--generations", "2",
                   "--out", str(resumed))[0] == 0
    code, _, stderr = run_cli("train", "--resume", str(resumed), "--generations", "3")
    assert code == 0, stderr
    assert [line.split(",")[:-2] for line in (whole / "generations.csv").read_text().splitlines()] == \
        [line.split(",")[:-2] for line in (resumed / "generations.csv").read_text().splitlines()]
    best = json.loads((whole / "best.json").read_text())
    assert best == json.loads((resumed / "best.json").read_text())
    assert best["physics"] == {"training": "implicitfast, 1 ms", "judge": "rk4, 1 ms"}
    assert best["perturbed"]["physics"] == "rk4, 1 ms"
    assert all(candidate["physics"] == "rk4, 1 ms" for candidate in best["candidates"])
    assert read_checkpoint(whole / "checkpoint.pkl").config.judge.integrator == "rk4"

    # The selection's numbers are RK4's: re-measure the chosen candidate on both physics.
    controller, params, metadata = read_params(whole / "best.json")
    config = config_from_params_metadata(metadata)
    fitness = {}
    for simulation in (config.judge_simulation, config.simulation):
        robots = [build_model(standard_body(name), **simulation.model_options()) for name in config.run.bodies]
        noise = [episode_perturbations(r.body.name, r.num_hinges, simulation.num_controls, config.simulation.perturbation
                                       or DEFAULT_SIGMA, (config.run.seed, SELECTION_STREAM), config.run.select_repeats, 1)
                 for r in robots]
        with make_engine(robots, simulation, 1) as engine:
            fitness[simulation.integrator] = evaluate(engine, controller, params[None], config.fitness,
                                                      repeats=config.run.select_repeats, target_noise=noise).fitness[0]
    assert fitness["rk4"] == best["fitness"] != fitness["implicitfast"]
    assert FitnessConfig(**metadata["config"]["fitness"]) == config.fitness

    # evaluate judges it on RK4 and says so, in the table and in its JSON
    code, stdout, stderr = run_cli("evaluate", str(whole / "best.json"), "--bodies", "spider", "--repeats", "2")
    assert code == 0, stderr
    assert "trained on implicitfast, 1 ms, judged on rk4, 1 ms" in " ".join(stdout.split())
    code, stdout, _ = run_cli("evaluate", str(whole / "best.json"), "--bodies", "spider", "--repeats", "2", "--json")
    assert json.loads(stdout)["physics"] == "rk4, 1 ms"


def test_presets_judge_on_rk4_and_an_old_run_without_a_judge_keeps_its_own_physics():
    from decloco.evolution.config import config_from_dict

    for preset in ("paper", "quick", "study", "demo"):
        assert load_config(preset=preset).judge_simulation.integrator == "rk4"
    settings = load_config(preset="smoke").as_dict()
    settings["simulation"]["integrator"] = "implicitfast"
    del settings["judge"]  # a config.toml written before [judge] existed
    assert config_from_dict(settings).judge_simulation.integrator == "implicitfast"


@pytest.mark.parametrize("section, message", [
    ({"integrator": "leapfrog"}, "[judge] integrator: unknown integrator 'leapfrog'"),
    ({"backend": "opengl"}, "[judge] backend: unknown backend 'opengl'"),
    ({"timestep": -0.001}, "[judge] timestep must not be negative"),
    ({"timestep": 0.5}, "[judge] timestep must be at most 0.01"),
    ({"timestep": 0.0025}, "[judge] timestep 0.0025 s does not divide the control period of 17 ms"),
    ({"timestep": 0.0004}, "[judge] timestep 0.0004 s does not divide the control period of 17 ms"),
])
def test_bad_judge_settings_are_refused(tmp_path, section, message):
    path = tmp_path / "c.toml"
    path.write_text("[judge]\n" + "".join(f"{k} = {v!r}\n".replace("'", '"') for k, v in section.items()))
    with pytest.raises(UserError) as error:
        load_config(preset="smoke", config_file=path)
    assert message in str(error.value)


@pytest.mark.parametrize("timestep, period, judge, steps", [(0.00425, 4, 0.001, 17), (0.002125, 8, 0.001, 17),
                                                            (0.001, 17, 0.0005, 34), (0.002, 17, 0.001, 34)])
def test_the_judge_keeps_the_control_period_in_seconds(tmp_path, timestep, period, judge, steps):
    """Search at a coarser step, judged at a finer one: the controller is called as often in
    simulated time (control_period x timestep the same), so each episode has as many control
    steps, and the judge's episode is as long."""
    path = tmp_path / "c.toml"
    path.write_text(f'[simulation]\nintegrator = "implicitfast"\ntimestep = {timestep}\ncontrol_period = {period}\n'
                    f'seconds = 1.0\n[judge]\nintegrator = "rk4"\ntimestep = {judge}\n')
    config = load_config(preset="smoke", config_file=path)
    judged = config.judge_simulation
    assert (judged.control_period, judged.timestep, judged.integrator) == (steps, judge, "rk4")
    assert judged.control_period * judged.timestep == pytest.approx(period * timestep, rel=1e-12)
    assert judged.num_controls == config.simulation.num_controls and judged.seconds == 1.0
