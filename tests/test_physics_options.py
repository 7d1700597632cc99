"""[simulation] integrator, timestep and the solver's settings: a choice of physics, RK4 at 1 ms
with MuJoCo's solver defaults staying the default."""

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


def test_the_solver_settings_reach_the_model_and_the_defaults_compile_the_papers_model():
    body = standard_body("spider")
    paper = build_model(body, **SimulationConfig().model_options()).model
    plain = build_model(body).model
    assert (paper.opt.iterations, paper.opt.ls_iterations, paper.opt.cone) == (100, 50, mujoco.mjtCone.mjCONE_PYRAMIDAL)
    assert _model_bytes(paper) == _model_bytes(plain)  # the defaults are no setting at all: the cache keeps hitting
    cheap = SimulationConfig(iterations=4, ls_iterations=8, cone="elliptic", collisions="floor")
    model = build_model(body, **cheap.model_options()).model
    assert (model.opt.iterations, model.opt.ls_iterations, model.opt.cone) == (4, 8, mujoco.mjtCone.mjCONE_ELLIPTIC)
    floor = model.geom("floor").id
    robot = [geom for geom in range(model.ngeom) if geom != floor]
    assert model.geom_conaffinity[floor] == 1 and not model.geom_conaffinity[robot].any()
    assert model.geom_contype[robot].all() and paper.geom_conaffinity[robot].all()
    assert cheap.physics == "rk4, 1 ms, 4 iterations, 8 line-search iterations, elliptic cone, floor contacts only"
    assert SimulationConfig().physics == "rk4, 1 ms"


def _model_bytes(model: mujoco.MjModel) -> bytes:
    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return buffer.tobytes()


def test_floor_contacts_only_finds_no_contact_between_modules_and_the_floor_contacts_of_the_paper():
    """A body folded onto itself: with every contact its modules touch each other; with floor
    contacts only those contacts are gone and the floor's remain, pair for pair."""
    from decloco.bodies.geometry import HINGE_RANGE

    body = standard_body("gecko")
    counts = {}
    for collisions in ("all", "floor"):
        model = build_model(body, collisions=collisions).model
        data = mujoco.MjData(model)
        data.qpos[7:] = HINGE_RANGE  # every hinge at its limit: the gecko's modules fold into each other
        mujoco.mj_forward(model, data)
        floor = model.geom("floor").id
        pairs = {tuple(sorted((int(c.geom1), int(c.geom2)))) for c in data.contact[:data.ncon]}
        counts[collisions] = ({pair for pair in pairs if floor in pair}, {pair for pair in pairs if floor not in pair})
    assert counts["all"][1] and not counts["floor"][1]
    assert counts["floor"][0] == counts["all"][0]


def test_fewer_solver_iterations_are_other_physics_and_cost_fewer_iterations():
    controller = make_controller("decloco")
    params = random_params(controller, 2, 4)
    results, iterations = {}, {}
    for count in (100, 2):
        simulation = SimulationConfig(seconds=0.5, integrator="implicitfast", iterations=count)
        robot = build_model(standard_body("gecko"), **simulation.model_options())
        with make_engine([robot], simulation, 1) as engine:
            results[count] = evaluate(engine, controller, params).bodies["gecko"]["displacement_x"]
        data = mujoco.MjData(robot.model)
        iterations[count] = 0
        for step in range(500):  # servos flipping between their limits every 17 ms, as a flailing controller's do
            data.ctrl[:] = 1.0 if (step // 17) % 2 else -1.0
            mujoco.mj_step(robot.model, data)
            iterations[count] = max(iterations[count], int(data.solver_niter[0]))
    assert np.all(np.isfinite(results[2])) and not np.array_equal(results[2], results[100])
    assert iterations[2] <= 2 < iterations[100]


@pytest.mark.parametrize("compiled, message", [
    ({"timestep": 0.002}, "compiled with timestep 0.002, the episodes need 0.001"),
    ({"integrator": "implicitfast"}, "compiled with integrator implicitfast, the episodes need rk4"),
    ({"iterations": 5}, "compiled with iterations 5, the episodes need 100"),
    ({"cone": "elliptic"}, "compiled with cone elliptic, the episodes need pyramidal"),
    ({"collisions": "floor"}, "compiled with collisions floor, the episodes need all"),
])
def test_an_engine_refuses_models_compiled_for_other_physics(compiled, message):
    """An engine never steps other physics than its episodes name (and report)."""
    robot = build_model(standard_body("spider"), **compiled)
    with pytest.raises(ValueError, match=message):
        make_engine([robot], SimulationConfig(), 1)
    make_engine([robot], SimulationConfig(**compiled), 1).close()  # the episodes that name it run


@pytest.mark.parametrize("section, message", [
    ({"integrator": "leapfrog"}, "unknown integrator 'leapfrog'"),
    ({"timestep": 0.0}, "[simulation] timestep must be positive"),
    ({"timestep": 0.5}, "[simulation] timestep must be at most 0.01"),
    ({"iterations": 0}, "[simulation] iterations must be at least 1"),
    ({"ls_iterations": 0}, "[simulation] ls_iterations must be at least 1"),
    ({"cone": "round"}, "[simulation] cone: unknown cone setting 'round' (known: pyramidal, elliptic)"),
    ({"collisions": "none"}, "[simulation] collisions: unknown collisions setting 'none' (known: all, floor)"),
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

    for preset in ("paper", "quick", "study", "demo", "adapt"):
        judged = load_config(preset=preset).judge_simulation
        assert judged.paper_physics() == judged  # RK4 at 1 ms, MuJoCo's solver, every contact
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
    ({"iterations": -1}, "[judge] iterations must be at least 0"),
    ({"collisions": "floors"}, "[judge] collisions: unknown collisions setting 'floors' (known: all, floor, or \"\" "
                               "for the training's own)"),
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


def test_a_search_on_cheap_solver_settings_is_judged_on_the_papers_physics_by_every_preset_that_judges(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[simulation]\nintegrator = "implicitfast"\niterations = 3\nls_iterations = 4\ncone = "elliptic"\n'
                    'collisions = "floor"\n')
    for preset in ("paper", "quick", "study", "demo", "adapt"):
        config = load_config(preset=preset, config_file=path)
        assert config.simulation.physics.endswith("elliptic cone, floor contacts only")
        assert config.judge_simulation.physics == "rk4, 1 ms", preset


def test_the_judge_restores_each_solver_setting_it_names_and_keeps_the_rest(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[simulation]\niterations = 3\nls_iterations = 5\ncollisions = "floor"\ncone = "elliptic"\n'
                    '[judge]\niterations = 100\ncollisions = "all"\n')
    config = load_config(preset="smoke", config_file=path)
    judged = config.judge_simulation
    assert (judged.iterations, judged.collisions) == (100, "all")  # named: the judge's
    assert (judged.ls_iterations, judged.cone) == (5, "elliptic")  # 0 / "": the training's own
    assert config.simulation.physics == "rk4, 1 ms, 3 iterations, 5 line-search iterations, elliptic cone, floor contacts only"
    assert judged.physics == "rk4, 1 ms, 5 line-search iterations, elliptic cone"


def test_the_judge_can_name_every_physics_setting_and_the_papers_physics_resets_them_all():
    from dataclasses import fields

    from decloco.evolution.config import JudgeConfig
    from decloco.simulation.engine import PHYSICS

    assert {field.name for field in fields(JudgeConfig)} == {*PHYSICS, "backend"}
    cheap = SimulationConfig(seconds=2.0, integrator="implicitfast", timestep=0.002125, control_period=8,
                             iterations=3, ls_iterations=4, cone="elliptic", collisions="floor", perturbation=1e-4)
    paper = cheap.paper_physics()
    assert all(getattr(paper, name) == getattr(SimulationConfig(), name) for name in PHYSICS)
    assert (paper.control_period, paper.seconds, paper.perturbation) == (17, 2.0, 1e-4)  # the same episodes otherwise
