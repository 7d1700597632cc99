"""The seams new features plug into: the controller registry, the engine factory and its checks,
per-generation body plans, and the run directory as an observer."""

from __future__ import annotations

import numpy as np
import pytest

from decloco.bodies import build_model, standard_body
from decloco.controllers import CONTROLLERS, controller_names, make_controller, random_params
from decloco.errors import UserError
from decloco.fitness import evaluate
from decloco.simulation import BACKENDS, SimulationConfig, make_engine

SHORT = SimulationConfig(seconds=0.1)


@pytest.fixture(scope="module")
def robots():
    return [build_model(standard_body(name)) for name in ("spider", "gecko")]


def test_the_registry_drives_sizes_and_rules():
    assert {"decloco", "scn0", "mlp4"} <= set(controller_names())  # the paper's three, whatever else is added
    for name, kind in CONTROLLERS.items():
        controller = make_controller(name)
        assert isinstance(controller, kind.build)
        slices = list(controller.parameter_slices().values())
        assert slices[0].start == 0 and all(a.stop == b.start for a, b in zip(slices, slices[1:]))
        assert slices[-1].stop == controller.num_params
    assert make_controller("scn0").neighbours == 0
    with pytest.raises(UserError, match="decloco needs at least 1 neighbour"):
        make_controller("decloco", neighbours=0)


def test_the_cli_offers_exactly_the_registrys_controllers(run_cli):
    code, _, err = run_cli("evaluate", "--random", "1", "--controller", "nosuch")
    assert code != 0
    assert all(name in err for name in controller_names())


def test_the_factory_refuses_an_unknown_backend(robots):
    assert "mujoco" in BACKENDS
    with pytest.raises(UserError, match="unknown simulation backend 'nosuch'"):
        make_engine(robots, SHORT, 1, backend="nosuch")


def test_engine_run_checks_its_inputs_before_running(robots):
    controller = make_controller("decloco")
    params = random_params(controller, 2, 0)
    with make_engine(robots, SHORT, 1) as engine:
        with pytest.raises(ValueError, match="target_noise for spider must be"):
            engine.run(controller, params, target_noise=[np.zeros((2, 3, 8)), np.zeros((2, 6, 6))])
        with pytest.raises(ValueError, match="one array per robot"):
            engine.run(controller, params, initial_states=[robots[0].initial_state()[None].repeat(2, 0)])
        with pytest.raises(ValueError, match=r"params must be \(episodes x 84\)"):
            engine.run(controller, params[:, :10])
        with pytest.raises(ValueError, match="no robot 'ant'"):
            engine.run(controller, params, bodies=["ant"])
    with pytest.raises(ValueError, match="closed"):
        engine.run(controller, params)


def test_running_a_subset_of_bodies_equals_running_them_all(robots):
    controller = make_controller("decloco")
    params = random_params(controller, 3, 1)
    with make_engine(robots, SHORT, 2) as engine:
        everything = evaluate(engine, controller, params)
        gecko_only = evaluate(engine, controller, params, bodies=["gecko"])
    assert list(gecko_only.bodies) == ["gecko"]
    np.testing.assert_array_equal(gecko_only.bodies["gecko"]["fitness"], everything.bodies["gecko"]["fitness"])


def test_repeats_are_solution_major_and_average_into_the_fitness(robots):
    controller = make_controller("decloco")
    params = random_params(controller, 2, 2)
    noise = np.random.default_rng(0).normal(0, 1e-3, (6, SHORT.num_controls, 8))
    with make_engine(robots[:1], SHORT, 1) as engine:
        repeated = evaluate(engine, controller, params, repeats=3, target_noise=[noise])
        one = evaluate(engine, controller, params[1:], target_noise=[noise[4:5]])
    episodes = repeated.per_episode["spider"]["fitness"]
    assert episodes.shape == (2, 3)
    assert episodes[1, 1] == one.bodies["spider"]["fitness"][0]  # row 1 * 3 + 1 met noise row 4
    np.testing.assert_allclose(repeated.fitness, episodes.mean(axis=1))


def test_a_body_schedule_draws_without_replacement_reproducibly_and_resumes():
    from decloco.evolution.schedule import BodySchedule

    pool = [f"b{i}" for i in range(10)]
    first, second = BodySchedule(pool, 4, seed=5), BodySchedule(pool, 4, seed=5)
    plans = [first.next_bodies() for _ in range(3)]
    assert plans == [second.next_bodies() for _ in range(3)]
    assert all(len(set(plan)) == 4 and set(plan) <= set(pool) for plan in plans)
    assert len(set(plans)) > 1  # fresh draws each generation
    saved = first.state()
    expected = first.next_bodies()
    resumed = BodySchedule(pool, 4, seed=99)
    resumed.restore(saved)
    assert resumed.next_bodies() == expected
    assert BodySchedule(pool, None, seed=5).next_bodies() == tuple(pool)
    with pytest.raises(ValueError):
        BodySchedule(pool, 11, seed=0)


def test_the_problem_evaluates_its_plan_and_ships_it_to_actors():
    from decloco.evolution.problem import GenerationPlan, LocomotionProblem
    from decloco.fitness import FitnessConfig

    bodies = [standard_body(name) for name in ("spider", "gecko", "babya")]
    problem = LocomotionProblem(controller=make_controller("scn0"), bodies=bodies, slots=2, simulation=SHORT,
                                fitness=FitnessConfig(), initial_bounds=(-0.1, 0.1), seed=0, threads=1)
    try:
        plan = GenerationPlan(("babya", "spider"))
        problem.set_plan(plan)
        assert problem._make_sync_data_for_actors() == plan  # what EvoTorch sends each actor
        remote = LocomotionProblem(controller=make_controller("scn0"), bodies=bodies, slots=2, simulation=SHORT,
                                   fitness=FitnessConfig(), initial_bounds=(-0.1, 0.1), seed=0, threads=1)
        remote._use_sync_data_from_main(problem._make_sync_data_for_actors())
        assert remote.plan == plan
        batch = problem.generate_batch(2)
        problem.evaluate(batch)
        data = batch.access_evals()[:, 1:].numpy()
        with make_engine([build_model(standard_body("babya"))], SHORT, 1) as engine:
            expected = evaluate(engine, problem.controller, batch.values.numpy())
        np.testing.assert_array_equal(data[:, 0], expected.bodies["babya"]["fitness"])  # slot 0 is babya
        with pytest.raises(ValueError, match="2 distinct bodies of the pool"):
            problem.set_plan(GenerationPlan(("spider", "ant")))
    finally:
        problem.close()


def test_training_on_a_pool_draws_bodies_per_generation_logs_them_and_resumes_exactly(run_cli, tmp_path):
    from decloco.reporting.runs import read_generations

    config = tmp_path / "pool.toml"
    config.write_text('[run]\nbodies = ["spider", "gecko", "babya", "snake"]\nbodies_per_generation = 2\n'
                      'generations = 3\n[simulation]\nseconds = 0.3\n')
    whole, halves = tmp_path / "whole", tmp_path / "halves"
    assert run_cli("train", "--preset", "smoke", "--config", str(config), "--out", str(whole))[0] == 0
    assert run_cli("train", "--preset", "smoke", "--config", str(config), "--generations", "2",
                   "--out", str(halves))[0] == 0
    assert run_cli("train", "--resume", str(halves), "--generations", "3")[0] == 0
    drawn = read_generations(whole / "generations.csv")["drawn"]
    assert all(len(set(bodies)) == 2 and set(bodies) <= {"spider", "gecko", "babya", "snake"} for bodies in drawn)
    assert len(set(drawn)) > 1  # fresh draws

    def without_wall_time(run):
        lines = [line.split(",") for line in (run / "generations.csv").read_text().splitlines()]
        wall = lines[0].index("wall_seconds")
        return [line[:wall] + line[wall + 1:] for line in lines]

    assert without_wall_time(whole) == without_wall_time(halves)
    (tmp_path / "bad.toml").write_text("[run]\nbodies_per_generation = 3\n")
    code, _, err = run_cli("train", "--preset", "smoke", "--bodies", "spider,gecko", "--out", str(tmp_path / "x"),
                           "--config", str(tmp_path / "bad.toml"))
    assert code == 1 and "bodies_per_generation (3) must not exceed the 2 bodies" in err


def test_a_pool_compiled_plan_by_plan_trains_to_the_same_bits_as_one_compiled_whole(run_cli, tmp_path, monkeypatch):
    """A pool larger than WHOLE_POOL (bodies drawn fresh from thousands) compiles only each
    plan's bodies: the run is the whole-pool run bit for bit, and no engine holds another body."""
    import decloco.evolution.problem as problem_module
    from decloco.simulation import factory

    config = tmp_path / "pool.toml"
    config.write_text('[run]\nbodies = ["spider", "gecko", "babya", "snake"]\nbodies_per_generation = 2\n'
                      'generations = 3\ncenter_every = 2\n[simulation]\nseconds = 0.3\n')
    whole, planned = tmp_path / "whole", tmp_path / "planned"
    assert run_cli("train", "--preset", "smoke", "--config", str(config), "--out", str(whole))[0] == 0
    monkeypatch.setattr(problem_module, "WHOLE_POOL", 3)
    built = []
    make_engine = factory.make_engine
    monkeypatch.setattr(problem_module, "make_engine",
                        lambda robots, *args, **kwargs: built.append([r.body.name for r in robots])
                        or make_engine(robots, *args, **kwargs))
    assert run_cli("train", "--preset", "smoke", "--config", str(config), "--out", str(planned))[0] == 0
    assert built and all(len(names) == 2 for names in built)  # each plan's two bodies, never the pool
    assert len({tuple(names) for names in built}) > 1 and len(built) <= 3  # built again only for a new plan
    for name in ("generations.csv", "best.json", "center.json"):
        lines = (whole / name).read_text().splitlines()
        other = (planned / name).read_text().splitlines()
        if name == "generations.csv":
            wall = lines[0].split(",").index("wall_seconds")
            lines, other = ([",".join(v for i, v in enumerate(line.split(",")) if i != wall) for line in text]
                            for text in (lines, other))
        assert lines == other, name


def test_a_copy_of_a_problem_on_a_large_pool_compiles_its_own_plan_and_evaluates_the_same(monkeypatch):
    """What a Ray actor gets: a copy without the engine or the compiled models; it compiles the
    plan's bodies itself and gives the bits the original gives."""
    import copy

    import decloco.evolution.problem as problem_module
    from decloco.evolution.problem import GenerationPlan, LocomotionProblem
    from decloco.fitness import FitnessConfig

    monkeypatch.setattr(problem_module, "WHOLE_POOL", 2)
    problem = LocomotionProblem(controller=make_controller("scn0"), slots=2, simulation=SHORT, fitness=FitnessConfig(),
                                bodies=[standard_body(name) for name in ("spider", "gecko", "babya", "snake")],
                                initial_bounds=(-0.1, 0.1), seed=0, threads=1)
    try:
        problem.set_plan(GenerationPlan(("snake", "gecko")))
        batch = problem.generate_batch(4)
        problem.evaluate(batch)
        engine = problem._engine
        problem.evaluate(problem.generate_batch(2))
        assert problem._engine is engine  # the same plan: the same engine
        remote = copy.deepcopy(problem)
        assert remote._engine is None and not remote._robots
        again = remote.generate_batch(4)
        again.set_values(batch.values.clone())
        remote.evaluate(again)
        assert [r.body.name for r in remote.engine().robots] == ["snake", "gecko"]
        np.testing.assert_array_equal(again.evals.numpy(), batch.evals.numpy())
        remote.close()
    finally:
        problem.close()


def test_a_large_pool_is_named_by_its_sets_when_training_starts(run_cli, tmp_path):
    config = tmp_path / "pool.toml"
    config.write_text('[run]\nbodies = ["generated:12:1", "gecko"]\nbodies_per_generation = 2\ngenerations = 1\n'
                      '[simulation]\nseconds = 0.2\n')
    code, out, _ = run_cli("train", "--preset", "smoke", "--config", str(config), "--out", str(tmp_path / "run"))
    assert code == 0 and "on 13 bodies (generated:12:1, gecko, 2 per generation): popsize" in out
    assert "gen-1-0000" not in out.splitlines()[0]
