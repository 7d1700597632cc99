"""Evaluating solutions per body, with repeats, for the paper's §3.4 tests (SPEC §6).

Every (solution, repeat) is one row of one batch: the parameters are tiled and the engine runs
them all in one call per body, never a Python loop over episodes. Without noise an episode is
a pure function of (body, parameters, config), so repeats are identical and their spread, 0,
is the determinism check the paper reports. With noise (a random initial yaw and Gaussian
joint-target noise) repeats differ; the noise of a (repeat, body) depends only on the seed,
the repeat index and the body's name, so every solution meets the same noise (a fair
comparison) and a body's numbers do not depend on which other bodies were evaluated.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from decloco.bodies import TEST_BODIES, TRAIN_BODIES, Body, build_model, resolve_body, standard_names
from decloco.bodies.mjcf import TIMESTEP
from decloco.controllers import Controller
from decloco.errors import UserError
from decloco.fitness import FitnessConfig, episode_terms, solution_fitness
from decloco.limits import check_batch
from decloco.reporting.statistics import GroupComparison, compare_groups, generalisation_ratio
from decloco.simulation import Engine, SimulationConfig

GROUPS = ("train", "test", "other")
GROUP_TITLES = {"train": "training", "test": "test", "other": "other"}
TERMS = ("fitness", "distance", "movement", "asymmetry", "displacement_x")
EXTRA_TERMS = ("speed", "displacement_xy")


def select_bodies(selection: str, training: Sequence[str] = TRAIN_BODIES) -> list[Body]:
    """Bodies named by ``--bodies``: comma-separated ``train``, ``test``, ``all`` or body names/files.

    ``train`` is the run's training set, ``test`` the paper's test set, ``all`` both plus every
    standard body. A body named twice is kept once, at its first mention; two different bodies
    with one name (body files in two folders) are refused.
    """
    names: list[str] = []
    tokens = [token.strip() for token in str(selection).split(",")]
    if not any(tokens):
        raise UserError("--bodies: give train, test, all or body names, separated by commas")
    for token in tokens:
        if not token:
            raise UserError(f"--bodies {selection!r}: an empty name between commas")
        if token == "train":
            names.extend(training)
        elif token == "test":
            names.extend(TEST_BODIES)
        elif token == "all":
            names.extend([*training, *TEST_BODIES, *standard_names()])
        else:
            names.append(token)
    bodies: list[Body] = []
    seen: dict[str, tuple[str, Body]] = {}
    for name in names:
        body = resolve_body(name)
        if body.name not in seen:
            seen[body.name] = (name, body)
            bodies.append(body)
        elif seen[body.name][1] != body:
            raise UserError(f"--bodies: {name!r} and {seen[body.name][0]!r} are different bodies both called "
                            f"{body.name!r}")
    return bodies


def body_group(name: str, training: Sequence[str] = TRAIN_BODIES) -> str:
    """'train' for a body the run trained on, 'test' for the paper's test bodies, else 'other'."""
    if name in training:
        return "train"
    if name in TEST_BODIES:
        return "test"
    return "other"


def random_params(controller: Controller, count: int, seed: int) -> np.ndarray:
    """(count x num_params) uniform in (−1, 1), row by row from default_rng(seed): the first k
    rows are those of ``random_params(controller, k, seed)``."""
    if count < 1:
        raise UserError(f"random parameters: at least 1 solution, got {count}")
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-1.0, 1.0, controller.num_params) for _ in range(count)])


@dataclass
class BodyReport:
    """One body's episodes. terms: name -> (solutions x repeats) array (TERMS, EXTRA_TERMS, diverged)."""

    name: str
    group: str
    num_hinges: int
    terms: dict[str, np.ndarray]

    def mean(self, term: str) -> np.ndarray:
        """(solutions,) mean over repeats."""
        return self.terms[term].mean(axis=1)

    def spread(self, term: str) -> np.ndarray:
        """(solutions,) standard deviation over repeats (ddof 0), exactly 0 for identical repeats.

        Measured from the first repeat: the mean of n equal floats need not round back to them,
        and a plain std would then report ~1e-16 for a deterministic controller."""
        values = self.terms[term]
        return (values - values[:, :1]).std(axis=1)


@dataclass
class Report:
    """Every body's terms for a batch of solutions, the aggregated fitness and the group statistics.

    fitness: (solutions,) the fitness config's aggregate (the paper's min) over bodies of each
    body's fitness averaged over repeats, so that it is the min of the per-body numbers
    reported beside it; without noise, exactly the training fitness on these bodies.
    """

    controller: Controller
    simulation: SimulationConfig
    fitness_config: FitnessConfig
    repeats: int
    noise: float | None
    seed: int
    fitness: np.ndarray
    bodies: dict[str, BodyReport]
    effect_sizes: dict[str, GroupComparison] = field(default_factory=dict)
    generalisation: float = math.nan

    @property
    def solutions(self) -> int:
        return len(self.fitness)

    def group(self, group: str) -> list[BodyReport]:
        return [body for body in self.bodies.values() if body.group == group]

    def only(self, names: Sequence[str]) -> "Report":
        """The same report restricted to the bodies ``names`` (its statistics do not change)."""
        return replace(self, bodies={name: self.bodies[name] for name in names})

    def to_json(self) -> dict:
        """The ``evaluate --json`` document (SPEC §7), NaN as null; extra keys beside the fixed ones."""
        bodies = {}
        for name, body in self.bodies.items():
            entry = {term: body.mean(term).tolist() for term in TERMS + EXTRA_TERMS}
            entry["diverged"] = body.terms["diverged"].sum(axis=1).astype(int).tolist()
            entry["spread"] = {term: body.spread(term).tolist() for term in TERMS}
            entry["group"] = body.group
            entry["hinges"] = body.num_hinges
            bodies[name] = entry
        document = {
            "solutions": self.solutions,
            "fitness": self.fitness.tolist(),
            "bodies": bodies,
            "controller": self.controller.name,
            "aggregate": self.fitness_config.aggregate,
            "repeats": self.repeats,
            "seconds": self.simulation.seconds,
            "noise": self.noise,
            "seed": self.seed,
            "groups": {group: [b.name for b in self.group(group)] for group in GROUPS},
            "effect_size": {term: comparison.as_dict() for term, comparison in self.effect_sizes.items()},
            "generalisation_ratio": self.generalisation,
        }
        return _finite_or_none(document)


def evaluate_solutions(controller: Controller, params: np.ndarray, bodies: Sequence[Body], *,
                       simulation: SimulationConfig = SimulationConfig(),
                       fitness: FitnessConfig = FitnessConfig(),
                       training: Sequence[str] = TRAIN_BODIES, repeats: int = 1,
                       noise: float | None = None, seed: int = 0, threads: int | None = None) -> Report:
    """Run every row of ``params`` (solutions x num_params) ``repeats`` times on every body.

    noise: None for the deterministic episodes of training; a σ ≥ 0 adds a uniform random
    initial yaw in [−π, π) and N(0, σ) noise on every joint target, different per repeat.
    """
    params = np.atleast_2d(np.asarray(params, dtype=np.float64))
    if params.shape[1] != controller.num_params:
        raise UserError(
            f"{controller.name} takes {controller.num_params} parameters, the solution has {params.shape[1]}"
        )
    if repeats < 1:
        raise UserError(f"repeats must be at least 1, got {repeats}")
    if noise is not None and not (noise >= 0 and math.isfinite(noise)):
        raise UserError(f"noise must be a finite σ >= 0, got {noise}")
    if not bodies:
        raise UserError("no bodies to evaluate")
    check_batch(len(params) * repeats, simulation.num_controls, [body.num_hinges for body in bodies],
                copies=1 if noise is None else 2)
    solutions = len(params)
    tiled = np.repeat(params, repeats, axis=0)  # row s * repeats + r
    robots = [build_model(body, torque_limited=simulation.torque_limited) for body in bodies]
    options = {}
    if noise is not None:
        inputs = [_noise_inputs(robot, simulation, repeats, solutions, noise, seed) for robot in robots]
        options = {"initial_states": [i[0] for i in inputs], "target_noise": [i[1] for i in inputs]}
    with Engine(robots, config=simulation, threads=threads) as engine:
        results = engine.run(controller, tiled, **options)

    seconds = simulation.steps * TIMESTEP
    reports: dict[str, BodyReport] = {}
    for robot, episodes in zip(robots, results):
        terms = episode_terms(episodes.targets, episodes.displacement_x, episodes.diverged, fitness)
        terms["displacement_x"] = episodes.displacement_x
        moved = episodes.core_end - np.broadcast_to(episodes.core_start, episodes.core_end.shape)
        terms["displacement_xy"] = np.hypot(moved[:, 0], moved[:, 1])
        terms["speed"] = episodes.displacement_x / seconds
        terms["diverged"] = episodes.diverged
        shaped = {name: np.asarray(value).reshape(solutions, repeats) for name, value in terms.items()}
        name = robot.body.name
        reports[name] = BodyReport(name, body_group(name, training), robot.num_hinges, shaped)

    aggregated = solution_fitness([body.mean("fitness") for body in reports.values()], fitness)
    report = Report(controller, simulation, fitness, repeats, noise, seed, aggregated, reports)
    train, test = report.group("train"), report.group("test")
    if train and test:
        for term in ("fitness", "displacement_x"):
            report.effect_sizes[term] = compare_groups(
                [b.mean(term) for b in train], [b.mean(term) for b in test]
            )
        report.generalisation = generalisation_ratio(
            [b.mean("displacement_x") for b in train], [b.mean("displacement_x") for b in test]
        )
    return report


def yawed_state(state: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(len(yaw) x nstate) copies of a full physics state [time, qpos, ...] turned by ``yaw``
    (radians) about the world z axis through the core: the free joint (first in qpos) keeps its
    position and its quaternion (qpos[3:7], w x y z) is pre-multiplied by the yaw, so every
    height, and hence the contact with the ground, is unchanged."""
    out = np.tile(state, (len(yaw), 1))
    half = np.asarray(yaw, dtype=np.float64) / 2
    w1, z1 = np.cos(half), np.sin(half)
    w2, x2, y2, z2 = (state[4 + i] for i in range(4))
    out[:, 4] = w1 * w2 - z1 * z2
    out[:, 5] = w1 * x2 - z1 * y2
    out[:, 6] = w1 * y2 + z1 * x2
    out[:, 7] = w1 * z2 + z1 * w2
    return out


def _noise_inputs(robot, simulation: SimulationConfig, repeats: int, solutions: int, sigma: float,
                  seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(initial states (E x nstate), target noise (E x controls x hinges)) for E = solutions × repeats."""
    controls, hinges = simulation.num_controls, robot.num_hinges
    yaw = np.empty(repeats)
    noise = np.empty((repeats, controls, hinges))
    for repeat in range(repeats):
        rng = np.random.default_rng([seed, repeat, zlib.crc32(robot.body.name.encode())])
        yaw[repeat] = rng.uniform(-math.pi, math.pi)
        noise[repeat] = rng.normal(0.0, sigma, (controls, hinges)) if sigma > 0 else 0.0
    states = yawed_state(robot.initial_state(), yaw)
    return np.tile(states, (solutions, 1)), np.tile(noise, (solutions, 1, 1))


def _finite_or_none(value):
    """JSON has no NaN or infinity: write null."""
    if isinstance(value, dict):
        return {key: _finite_or_none(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite_or_none(item) for item in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
