"""Fitness terms against hand computations on synthetic target sequences (docs/training.md, "Fitness formulations")."""

from __future__ import annotations

import numpy as np
import pytest

from decloco.errors import UserError
from decloco.fitness import FITNESS_FLOOR, FitnessConfig, episode_terms, solution_fitness

# One episode, 3 control steps, 2 hinges: changes (1, 0) then (0, 2), so m = (1, 4).
TARGETS = np.array([[[0.0, 0.0], [1.0, 0.0], [1.0, 2.0]]])
NOT_DIVERGED = np.array([False])


def test_paper_fitness_equals_a_hand_computation():
    terms = episode_terms(TARGETS, np.array([0.5]), NOT_DIVERGED)
    assert terms["distance"][0] == pytest.approx(3 * 0.5**2)
    assert terms["movement"][0] == pytest.approx((1 + 4) / 2)
    assert terms["asymmetry"][0] == pytest.approx(1.5)  # std of (1, 4), ddof 0
    assert terms["fitness"][0] == pytest.approx(0.75 - 2.5 - 1.5)


def test_a_robot_that_never_moves_its_joints_has_movement_one_half():
    still = np.full((1, 4, 3), 0.2)
    terms = episode_terms(still, np.array([0.0]), NOT_DIVERGED)
    assert terms["movement"][0] == 0.5
    assert terms["asymmetry"][0] == 0.0
    assert terms["fitness"][0] == -0.5


def test_signed_forward_distance_and_weights():
    config = FitnessConfig(distance="forward", distance_weight=2.0, movement_weight=0.1, asymmetry_weight=0.0)
    terms = episode_terms(TARGETS, np.array([-0.5]), NOT_DIVERGED, config)
    assert terms["distance"][0] == pytest.approx(-1.0)
    assert terms["fitness"][0] == pytest.approx(-1.0 - 0.1 * 2.5)


def test_straight_distance_pays_forward_progress_less_the_sideways_drift():
    """Three episodes of the same gait terms, going straight, curving off to +y and to -y: w_d = 2,
    D = 2 (dx - |dy|); the curving ones earn less than the straight one of the same dx."""
    config = FitnessConfig(distance="straight", distance_weight=2.0, movement_weight=0.1, asymmetry_weight=0.0)
    targets = np.repeat(TARGETS, 3, axis=0)
    terms = episode_terms(targets, np.array([0.5, 0.5, -0.2]), np.array([False] * 3), config,
                          displacement_y=np.array([0.0, 0.3, -0.1]))
    assert terms["distance"].tolist() == pytest.approx([2 * 0.5, 2 * (0.5 - 0.3), 2 * (-0.2 - 0.1)])
    assert terms["fitness"].tolist() == pytest.approx([1.0 - 0.25, 0.4 - 0.25, -0.6 - 0.25])
    with pytest.raises(ValueError, match="displacement_y"):
        episode_terms(TARGETS, np.array([0.5]), NOT_DIVERGED, config)


def test_the_straight_distance_reads_the_engines_sideways_displacement():
    """Through the engine: the episode's D is w_d (dx - |dy|) of its own core displacement."""
    from decloco.bodies import build_model, standard_body
    from decloco.controllers import make_controller, random_params
    from decloco.fitness import evaluate
    from decloco.simulation import SimulationConfig, make_engine

    controller = make_controller("decloco")
    params = random_params(controller, 3, seed=2) * 2.0
    with make_engine([build_model(standard_body("gecko"))], SimulationConfig(seconds=1.0), 1) as engine:
        evaluation = evaluate(engine, controller, params, FitnessConfig(distance="straight"))
    episodes = evaluation.episodes["gecko"]
    dx, dy = episodes.core_end[:, 0] - episodes.core_start[:, 0], episodes.core_end[:, 1] - episodes.core_start[:, 1]
    assert np.abs(dy).max() > 0  # the gaits drift sideways, so the test tells the forms apart
    np.testing.assert_allclose(evaluation.bodies["gecko"]["distance"], 3.0 * (dx - np.abs(dy)), rtol=0, atol=1e-15)


def test_movement_warmup_skips_the_first_control_steps():
    terms = episode_terms(TARGETS, np.array([0.0]), NOT_DIVERGED, FitnessConfig(movement_warmup=1))
    # Only the change from step 1 to step 2 counts: m = (0, 4).
    assert terms["movement"][0] == pytest.approx(2.0)
    assert terms["asymmetry"][0] == pytest.approx(2.0)


def test_diverged_episode_gets_the_floor():
    terms = episode_terms(np.repeat(TARGETS, 2, axis=0), np.array([1.0, 1.0]), np.array([False, True]))
    assert terms["fitness"][1] == FITNESS_FLOOR and terms["fitness"][0] > FITNESS_FLOOR


def test_solution_fitness_is_the_min_or_mean_over_bodies():
    per_body = np.array([[1.0, -2.0], [3.0, 0.0], [-1.0, 4.0]])  # bodies x solutions
    assert solution_fitness(per_body).tolist() == [-1.0, -2.0]
    assert solution_fitness(per_body, FitnessConfig(aggregate="mean")).tolist() == pytest.approx([1.0, 2.0 / 3])


def test_unknown_formulations_are_refused():
    with pytest.raises(UserError, match="fitness.distance"):
        FitnessConfig(distance="euclidean")
    with pytest.raises(UserError, match="fitness.aggregate"):
        FitnessConfig(aggregate="max")
