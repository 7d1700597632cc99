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
    assert np.all(np.isfinite(implicit)) and not np.array_equal(rk4, implicit)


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
