"""Evaluating solutions per body, with repeats, for the paper's §3.4 tests (docs/evaluation.md).

Every (solution, repeat) is one row of one batch: the parameters are tiled and the engine runs
them all in one call per body, never a Python loop over episodes. A result is a distribution:
by default the repeats are micro-perturbed episodes (``simulation.perturbation``) and a body's
numbers are their median with p10-p90. Without perturbation an episode is a pure function of
(body, parameters, config), so repeats are identical and their spread, 0, is the determinism
check the paper reports. With noise (a random initial yaw and Gaussian joint-target noise, a
robustness test) repeats differ too. The draws of a (repeat, body) depend only on the seed,
the repeat index and the body's name, so every solution meets the same draws (a fair
comparison) and a body's numbers do not depend on which other bodies were evaluated.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from decloco import portable
from decloco.bodies import TRAIN_BODIES, Body, body_set, build_model, role
from decloco.bodies.sets import body_names
from decloco.controllers import Controller
from decloco.errors import UserError
from decloco.fitness import FITNESS_TERMS, FitnessConfig, evaluate, solution_fitness
from decloco.limits import check_batch
from decloco.reporting.episode_cache import EpisodeCache
from decloco.reporting.statistics import GroupComparison, compare_groups, generalisation_ratio
from decloco.simulation import SimulationConfig, make_engine
from decloco.simulation.perturbation import episode_perturbations

GROUPS = ("train", "test", "other")
GROUP_TITLES = {"train": "training", "test": "test", "other": "other"}
REPORTED_TERMS = (*FITNESS_TERMS, "displacement_x")  # per body, with their spread over repeats
EXTRA_TERMS = ("speed", "displacement_xy", "net_turn")  # net_turn: rad, counter-clockwise positive
DISTRIBUTION_TERMS = ("displacement_x", "fitness")
TRANSFER_THRESHOLDS_M = (0.15, 0.25)  # a body "walks" when its median dx reaches this  # reported as median, p10, p90 and every episode


def select_bodies(selection: str, training: Sequence[str] = TRAIN_BODIES) -> list[Body]:
    """Bodies named by ``--bodies``: a body set (``decloco.bodies.sets``: standard, train, test,
    others, all, generated:N:S, a folder, names or files, -NAME), ``train`` being the run's."""
    return body_set(selection, training)


@dataclass
class BodyReport:
    """One body's episodes. terms: name -> (solutions x repeats) array (REPORTED_TERMS, EXTRA_TERMS, diverged)."""

    name: str
    group: str
    num_hinges: int
    terms: dict[str, np.ndarray]
    # (term, q) -> quantile: a report asks each body's median many times (every table and figure);
    # the terms are not changed once the body is reported
    _quantiles: dict = field(default_factory=dict, init=False, repr=False, compare=False)

    def mean(self, term: str) -> np.ndarray:
        """(solutions,) mean over repeats."""
        return self.terms[term].mean(axis=1)

    def quantile(self, term: str, q: float) -> np.ndarray:
        """(solutions,) the q-quantile over repeats (0.5: the median; linear interpolation)."""
        key = (term, q)
        if key not in self._quantiles:
            self._quantiles[key] = np.quantile(self.terms[term], q, axis=1)
            self._quantiles[key].flags.writeable = False  # a caller's edit cannot reach the next caller
        return self._quantiles[key]

    def median(self, term: str) -> np.ndarray:
        return self.quantile(term, 0.5)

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
    perturb: float | None = None

    @property
    def solutions(self) -> int:
        return len(self.fitness)

    def __repr__(self) -> str:  # what a notebook shows: each body's median dx [p10, p90], as the table does
        episodes = f"{self.repeats} episodes per body on {self.simulation.physics}"
        rows = [f"  {body.name:<16} dx {body.median('displacement_x').mean():+.3f} m "
                f"[{body.quantile('displacement_x', 0.1).mean():+.3f}, {body.quantile('displacement_x', 0.9).mean():+.3f}]"
                for body in self.bodies.values()]
        return "\n".join([f"Report({self.controller.name}, {self.solutions} solution{'s' * (self.solutions > 1)}, "
                          f"{episodes}; fitness {np.round(self.fitness, 4).tolist()})", *rows])

    def group(self, group: str) -> list[BodyReport]:
        return [body for body in self.bodies.values() if body.group == group]

    def only(self, names: Sequence[str]) -> "Report":
        """The same report restricted to the bodies ``names`` (its statistics do not change)."""
        return replace(self, bodies={name: self.bodies[name] for name in names})

    def transfer(self) -> dict[str, dict]:
        """Per group (train, test, other): over its bodies, the median of each body's median dx,
        the share of bodies whose median dx reaches each of ``TRANSFER_THRESHOLDS_M``, the median
        of each body's median planar distance |xy| (Revolve2's usual measure) and the share that
        move at least the first threshold in the plane and go forward (median dx > 0); one number
        per solution, lists."""
        summary = {}
        for group in GROUPS:
            members = self.group(group)
            if not members:
                continue
            medians = np.stack([body.median("displacement_x") for body in members])  # bodies x solutions
            planar = np.stack([body.median("displacement_xy") for body in members])
            summary[group] = {
                "bodies": len(members),
                "median_displacement_x": np.median(medians, axis=0).tolist(),
                **{f"share_at_least_{threshold:g}_m": (medians >= threshold).mean(axis=0).tolist()
                   for threshold in TRANSFER_THRESHOLDS_M},
                "median_displacement_xy": np.median(planar, axis=0).tolist(),
                # moves (median planar distance >= 0.15 m) and goes forward (median dx > 0)
                "share_moving_forward": ((planar >= TRANSFER_THRESHOLDS_M[0]) & (medians > 0)).mean(axis=0).tolist(),
            }
            if all("net_turn" in body.terms for body in members):  # (not where a cache file predates the term)
                # how far each body turns: the median over bodies of each body's median |net turn| (degrees)
                summary[group]["median_abs_net_turn_deg"] = np.degrees(np.median(np.stack([
                    np.median(np.abs(body.terms["net_turn"]), axis=1) for body in members]), axis=0)).tolist()
        return summary

    def to_json(self) -> dict:
        """The ``evaluate --json`` document (docs/evaluation.md), NaN as null; extra keys beside the fixed ones."""
        bodies = {}
        for name, body in self.bodies.items():
            entry = {term: body.mean(term).tolist() for term in REPORTED_TERMS + EXTRA_TERMS if term in body.terms}
            entry["diverged"] = body.terms["diverged"].sum(axis=1).astype(int).tolist()
            entry["spread"] = {term: body.spread(term).tolist() for term in REPORTED_TERMS}
            entry["group"] = body.group
            entry["hinges"] = body.num_hinges
            for key, q in (("median", 0.5), ("p10", 0.1), ("p90", 0.9)):
                entry[key] = {term: body.quantile(term, q).tolist() for term in DISTRIBUTION_TERMS}
            entry["episodes"] = {term: body.terms[term].tolist() for term in DISTRIBUTION_TERMS}
            bodies[name] = entry
        document = {
            "solutions": self.solutions,
            "fitness": self.fitness.tolist(),
            "bodies": bodies,
            "controller": self.controller.name,
            "aggregate": self.fitness_config.aggregate,
            "repeats": self.repeats,
            "seconds": self.simulation.seconds,
            "physics": self.simulation.physics,
            "noise": self.noise,
            "perturb": self.perturb,
            "seed": self.seed,
            "groups": {group: [b.name for b in self.group(group)] for group in GROUPS},
            "effect_size": {term: comparison.as_dict() for term, comparison in self.effect_sizes.items()},
            "generalisation_ratio": self.generalisation,
            "transfer": self.transfer(),
        }
        return _finite_or_none(document)


def evaluate_solutions(controller: Controller, params: np.ndarray, bodies: Sequence[Body], *,
                       simulation: SimulationConfig = SimulationConfig(),
                       fitness: FitnessConfig = FitnessConfig(),
                       training: Sequence[str] = TRAIN_BODIES, repeats: int = 1,
                       noise: float | None = None, perturb: float | None = None, seed: int = 0,
                       threads: int | None = None, cache: EpisodeCache | None = None,
                       require: Sequence[str] = ()) -> Report:
    """Run every row of ``params`` (solutions x num_params) ``repeats`` times on every body.

    perturb: a σ > 0 makes the repeats micro-perturbed episodes (``simulation.perturbation``:
    N(0, σ) on every joint target, draws from (seed, repeat, body)); None or 0 keeps the
    deterministic episodes of the paper. noise (a robustness test, not combined with perturb):
    a σ ≥ 0 adds a uniform random initial yaw in [−π, π) and N(0, σ) noise on every joint target.
    cache: bodies it already holds for these settings are read, not simulated; the rest are
    simulated in one engine call and added to it. require: terms the caller reads beyond those
    every cached file holds (``net_turn``, added since): a file without them is simulated again.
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
    if perturb is not None and not (perturb >= 0 and math.isfinite(perturb)):
        raise UserError(f"the perturbation must be a finite σ >= 0, got {perturb}")
    if noise is not None and perturb:
        raise UserError("noise and perturbation are two measures: choose one")
    perturb = perturb or None
    if not bodies:
        raise UserError("no bodies to evaluate")
    check_batch(len(params) * repeats, simulation.num_controls, [body.num_hinges for body in bodies],
                copies=1 if noise is None and perturb is None else 2)
    key = cache.key(controller, params, simulation, fitness, repeats=repeats, noise=noise, perturb=perturb,
                    seed=seed) if cache is not None else ""

    def check(body: Body) -> dict[str, np.ndarray]:
        """The cache's check of a stored file: the last solution's first repeat, simulated again."""
        return _simulate(controller, params[-1:], [body], simulation, fitness, 1, noise, perturb, seed, 1)[body.name]

    stored = cache.load(key, list(bodies), simulation, check, require=require) if cache is not None else {}
    simulated = _simulate(controller, params, [body for body in bodies if body.name not in stored],
                          simulation, fitness, repeats, noise, perturb, seed, threads)
    if cache is not None:
        cache.store(key, [(body, simulated[body.name]) for body in bodies if body.name in simulated], simulation,
                    require=require)
    training = body_names(training)
    reports = {}
    for body in bodies:
        terms = stored.get(body.name) or simulated[body.name]
        reports[body.name] = BodyReport(body.name, role(body.name, training), body.num_hinges, terms)
    aggregate = solution_fitness([body.mean("fitness") for body in reports.values()], fitness)
    report = Report(controller, simulation, fitness, repeats, noise, seed, aggregate, reports, perturb=perturb)
    train, test = report.group("train"), report.group("test")
    if train and test:
        # One sample per body: its median over the repeats (the value itself without perturbation).
        for term in ("fitness", "displacement_x"):
            report.effect_sizes[term] = compare_groups(
                [b.median(term) for b in train], [b.median(term) for b in test]
            )
        report.generalisation = generalisation_ratio(
            [b.median("displacement_x") for b in train], [b.median("displacement_x") for b in test]
        )
    return report


def _simulate(controller: Controller, params: np.ndarray, bodies: Sequence[Body], simulation: SimulationConfig,
              fitness: FitnessConfig, repeats: int, noise: float | None, perturb: float | None, seed: int,
              threads: int | None) -> dict[str, dict[str, np.ndarray]]:
    """Body name -> term -> (solutions x repeats): every episode of ``bodies`` in one engine call."""
    if not bodies:
        return {}
    solutions = len(params)
    robots = [build_model(body, **simulation.model_options()) for body in bodies]
    options = {}
    if noise is not None:
        inputs = [_noise_inputs(robot, simulation, repeats, solutions, noise, seed) for robot in robots]
        options = {"initial_states": [i[0] for i in inputs], "target_noise": [i[1] for i in inputs]}
    elif perturb is not None:
        options = {"target_noise": [
            episode_perturbations(robot.body.name, robot.num_hinges, simulation.num_controls, perturb, (seed,),
                                  repeats, solutions) for robot in robots]}
    with make_engine(robots, simulation, threads) as engine:
        evaluation = evaluate(engine, controller, params, fitness, repeats=repeats, **options)
    seconds = simulation.steps * simulation.timestep
    simulated = {}
    for robot in robots:
        name = robot.body.name
        episodes, shaped = evaluation.episodes[name], dict(evaluation.per_episode[name])
        moved = episodes.core_end - np.broadcast_to(episodes.core_start, episodes.core_end.shape)
        shaped["displacement_xy"] = portable.hypot(moved[:, 0], moved[:, 1]).reshape(solutions, repeats)
        shaped["speed"] = shaped["displacement_x"] / seconds
        shaped["net_turn"] = episodes.net_turn.reshape(solutions, repeats)
        simulated[name] = shaped
    return simulated


def yawed_state(state: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(len(yaw) x nstate) copies of a full physics state [time, qpos, ...] turned by ``yaw``
    (radians) about the world z axis through the core: the free joint (first in qpos) keeps its
    position and its quaternion (qpos[3:7], w x y z) is pre-multiplied by the yaw, so every
    height, and hence the contact with the ground, is unchanged."""
    out = np.tile(state, (len(yaw), 1))
    half = np.asarray(yaw, dtype=np.float64) / 2
    w1, z1 = portable.cos(half), portable.sin(half)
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
