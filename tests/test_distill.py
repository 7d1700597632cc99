"""Distillation (decloco.evolution.distill): a specialist's episode recorded, replayed to other
parameters of any kind, and a shared controller fitted to it by SNES."""

from __future__ import annotations

import numpy as np
import pytest

from conftest import needs_training
from decloco.bodies import build_model, standard_body
from decloco.controllers import controller_names, make_controller
from decloco.errors import UserError
from decloco.evolution.distill import distil, imitation_loss, record
from decloco.simulation import Engine, SimulationConfig

SHORT = SimulationConfig(seconds=0.3)  # 18 control periods (17 ms each)


@pytest.fixture(scope="module")
def spider():
    return build_model(standard_body("spider"))


def _params(controller, seed, scale=0.4):
    return np.random.default_rng(seed).uniform(-scale, scale, controller.num_params)


@pytest.mark.parametrize("name", controller_names())
def test_every_kind_replays_its_own_episode_exactly_and_another_does_not(spider, name):
    """What the specialist saw and sent, step by step: replayed to its own parameters (a stateful
    kind carrying its state along), its targets come out bit for bit (loss 0); other parameters
    of the kind miss them. The recorded targets are the episode's."""
    controller = make_controller(name)
    params = _params(controller, 1)
    trajectory = record(controller, params, spider, SHORT)
    assert trajectory.targets.shape == (SHORT.num_controls, spider.num_hinges)
    assert trajectory.hinges.shape == (SHORT.num_controls, spider.num_hinges, 7)
    with Engine([spider], config=SHORT, threads=1) as engine:
        (episodes,) = engine.run(controller, params[None])
    np.testing.assert_array_equal(trajectory.targets, episodes.targets[0])
    other = _params(controller, 2)
    loss = imitation_loss(controller, np.stack([params, other, params]), [trajectory])
    assert loss[0] == 0.0 and loss[2] == 0.0 and loss[1] > 1e-4


def test_bodies_weigh_alike_whatever_their_hinges_and_steps(spider):
    """The loss is the mean over trajectories of each one's mean squared difference."""
    controller = make_controller("wave")
    gecko = build_model(standard_body("gecko"))
    teacher, student = _params(controller, 3), _params(controller, 4)
    on_spider = record(controller, teacher, spider, SHORT)
    on_gecko = record(controller, teacher, gecko, SimulationConfig(seconds=0.5))
    both = imitation_loss(controller, student, [on_spider, on_gecko])[0]
    alone = [imitation_loss(controller, student, [t])[0] for t in (on_spider, on_gecko)]
    assert both == pytest.approx(np.mean(alone), rel=1e-12)
    by_hand = np.mean([np.mean((sent - on_spider.targets[t]) ** 2) for t, sent in enumerate(_replayed(
        controller, student, on_spider))])
    assert alone[0] == pytest.approx(by_hand, rel=1e-12)


def _replayed(controller, params, trajectory):
    from decloco.controllers import Observation

    controller = controller.at_period(trajectory.control_seconds)
    prepared, state = controller.prepare(params[None], trajectory.layout, trajectory.num_controls)
    for t in range(trajectory.num_controls):
        sent, state = controller.targets(prepared, state, Observation(
            trajectory.hinges[t][None], trajectory.core[t][None], trajectory.core_velocity[t][None]), t)
        yield sent[0]


@needs_training
def test_distil_fits_a_student_to_its_teachers_and_returns_its_best_centre(spider):
    """Teachers near a start (as specialists adapted from it are): SNES from the start lowers the
    imitation loss, and what it returns is the centre with the curve's lowest loss."""
    controller = make_controller("scn0")
    start = _params(controller, 5)
    teacher = start + np.random.default_rng(6).normal(0.0, 0.05, start.size)
    trajectories = [record(controller, teacher, spider, SHORT)]
    fitted, curve = distil(controller, start, trajectories, generations=25, popsize=16, radius=0.3)
    assert len(curve) == 26 and curve[0] == imitation_loss(controller, start, trajectories)[0]
    assert min(curve) < 0.5 * curve[0]
    assert imitation_loss(controller, fitted, trajectories)[0] == min(curve)


@needs_training
def test_distil_refuses_nothing_to_imitate_and_a_start_of_another_size(spider):
    controller = make_controller("wave")
    with pytest.raises(UserError, match="at least one specialist"):
        distil(controller, _params(controller, 0), [])
    trajectory = record(controller, _params(controller, 0), spider, SHORT)
    with pytest.raises(UserError, match="parameters, the start has 3"):
        distil(controller, np.zeros(3), [trajectory])


def test_imitating_nothing_is_refused_in_one_line():
    controller = make_controller("wave")
    with pytest.raises(UserError, match="no trajectories to imitate"):
        imitation_loss(controller, np.zeros(controller.num_params), [])
