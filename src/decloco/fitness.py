"""Fitness of (parameters, body) episodes and of a solution over several bodies (docs/training.md, "Fitness formulations").

With a_{t,j} the target of hinge j at control step t, n_J the number of hinges and dx the
core's forward (x) displacement:

- distance  D = w_d · dx²  (``distance = "squared"``, the paper's), w_d · dx (``"forward"``), or
  w_d · (dx − |dy|) (``"straight"``: forward progress less the sideways drift, so a gait that
  curves off +x earns less than one that goes straight as far; dy the core's displacement along y)
- movement  M = Σ_{t>w} Σ_j (a_{t,j} − a_{t−1,j})² / n_J, and M = 0.5 if it is 0
- asymmetry σ_A = standard deviation over hinges of m_j = Σ_{t>w} (a_{t,j} − a_{t−1,j})²
- F = D − w_m · M − w_a · σ_A

where w (``movement_warmup``, in control steps, default 0) lets the first steps go unpenalised.
A solution's fitness is the min (the paper) or the mean over its bodies of F, averaged over
``repeats`` micro-perturbed episodes per body (1: the paper's single deterministic episode). A
diverged episode scores ``FITNESS_FLOOR``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from decloco.errors import UserError

if TYPE_CHECKING:
    from decloco.controllers import Controller
    from decloco.simulation import BodyEpisodes, EpisodeEngine

FITNESS_FLOOR = -1000.0
STILL_MOVEMENT = 0.5  # the movement of a robot that never moves its joints
FITNESS_TERMS = ("fitness", "distance", "movement", "asymmetry")  # what episode_terms returns
DISTANCE_FORMS = ("squared", "forward", "straight")
AGGREGATES = ("min", "mean")


def _finite(number: int | float) -> bool:
    """True for a finite number, False for nan, infinity and an integer beyond any float."""
    try:
        return bool(np.isfinite(float(number)))
    except OverflowError:
        return False


@dataclass(frozen=True)
class FitnessConfig:
    """The fitness formulation; the defaults are the paper's."""

    distance_weight: float = 3.0
    movement_weight: float = 1.0
    asymmetry_weight: float = 1.0
    distance: str = "squared"
    aggregate: str = "min"
    movement_warmup: int = 0
    repeats: int = 1  # episodes per (solution, body); a body's fitness is their mean

    def __post_init__(self):
        for name in ("distance_weight", "movement_weight", "asymmetry_weight"):
            weight = getattr(self, name)
            if isinstance(weight, bool) or not isinstance(weight, (int, float)) or not _finite(weight):
                raise UserError(f"fitness.{name} must be a finite number, got {weight!r}")
        if self.distance not in DISTANCE_FORMS:
            raise UserError(f"fitness.distance must be one of {', '.join(DISTANCE_FORMS)}, got {self.distance!r}")
        if self.aggregate not in AGGREGATES:
            raise UserError(f"fitness.aggregate must be one of {', '.join(AGGREGATES)}, got {self.aggregate!r}")
        if isinstance(self.movement_warmup, bool) or not isinstance(self.movement_warmup, int) or self.movement_warmup < 0:
            raise UserError(f"fitness.movement_warmup must be a whole number of control steps >= 0, got {self.movement_warmup!r}")
        if isinstance(self.repeats, bool) or not isinstance(self.repeats, int) or self.repeats < 1:
            raise UserError(f"fitness.repeats must be a whole number of episodes >= 1, got {self.repeats!r}")

    def as_dict(self) -> dict:
        return asdict(self)


def episode_terms(targets: np.ndarray, displacement_x: np.ndarray, diverged: np.ndarray,
                  config: FitnessConfig = FitnessConfig(), *, displacement_y: np.ndarray | None = None
                  ) -> dict[str, np.ndarray]:
    """Per-episode terms for one body: distance, movement, asymmetry, fitness (each (episodes,)).

    targets: (episodes x controls x hinges); displacement_x, diverged, displacement_y: (episodes,);
    displacement_y is needed by ``distance = "straight"`` only.
    """
    changes = np.diff(targets[:, config.movement_warmup:], axis=1) ** 2
    per_hinge = changes.sum(axis=1)  # m_j: (episodes x hinges)
    movement = per_hinge.sum(axis=1) / targets.shape[2]
    movement = np.where(movement == 0.0, STILL_MOVEMENT, movement)
    asymmetry = per_hinge.std(axis=1)
    dx = np.asarray(displacement_x, dtype=np.float64)
    if config.distance == "straight":
        if displacement_y is None:
            raise ValueError('distance = "straight" needs each episode\'s displacement_y')
        distance = config.distance_weight * (dx - np.abs(np.asarray(displacement_y, dtype=np.float64)))
    else:
        distance = config.distance_weight * (dx**2 if config.distance == "squared" else dx)
    fitness = distance - config.movement_weight * movement - config.asymmetry_weight * asymmetry
    fitness = np.where(diverged, FITNESS_FLOOR, fitness)
    return {"distance": distance, "movement": movement, "asymmetry": asymmetry, "fitness": fitness}


def solution_fitness(per_body_fitness: np.ndarray, config: FitnessConfig = FitnessConfig()) -> np.ndarray:
    """(solutions,) fitness over bodies from (bodies x solutions) episode fitness."""
    per_body_fitness = np.asarray(per_body_fitness, dtype=np.float64)
    if config.aggregate == "min":
        return per_body_fitness.min(axis=0)
    return per_body_fitness.mean(axis=0)


@dataclass
class Evaluation:
    """Fitness of a batch of solutions on a set of bodies, with every term per body.

    fitness: (solutions,) the aggregate over bodies of each body's fitness averaged over repeats.
    bodies: body name -> term -> (solutions,) mean over repeats (``diverged``: how many of the
    solution's episodes diverged); per_episode: the same terms as (solutions x repeats);
    episodes: what the engine returned per body, row s * repeats + r for solution s, repeat r.
    """

    fitness: np.ndarray
    bodies: dict[str, dict[str, np.ndarray]]
    per_episode: dict[str, dict[str, np.ndarray]] = field(default_factory=dict)
    episodes: dict[str, BodyEpisodes] = field(default_factory=dict)

    @property
    def floor_episodes(self) -> int:
        """Episodes that diverged and got the fitness floor."""
        return int(sum(terms["diverged"].sum() for terms in self.per_episode.values()))


def evaluate(engine: EpisodeEngine, controller: Controller, params: np.ndarray,
             config: FitnessConfig = FitnessConfig(), *, repeats: int = 1, **run_options) -> Evaluation:
    """Run every solution (row of ``params``) ``repeats`` times on the engine's bodies and score it.

    run_options go to ``engine.run`` (``bodies``, ``initial_states``, ``target_noise``, ...);
    their per-episode arrays have ``solutions × repeats`` rows, solution-major.
    """
    params = np.atleast_2d(np.asarray(params, dtype=np.float64))
    if repeats < 1:
        raise ValueError(f"repeats must be at least 1, got {repeats}")
    names = list(run_options.get("bodies") or [robot.body.name for robot in engine.robots])
    if len(set(names)) != len(names):
        raise ValueError(f"bodies must have distinct names, got {names}")
    solutions = len(params)
    tiled = np.repeat(params, repeats, axis=0) if repeats > 1 else params
    means, per_episode, returned = {}, {}, {}
    for episodes in engine.run(controller, tiled, **run_options):
        name = episodes.body_name
        terms = episode_terms(episodes.targets, episodes.displacement_x, episodes.diverged, config,
                              displacement_y=episodes.displacement_y)
        terms["displacement_x"] = episodes.displacement_x
        terms["diverged"] = episodes.diverged
        shaped = {term: np.asarray(values).reshape(solutions, repeats) for term, values in terms.items()}
        means[name] = {term: values.mean(axis=1) for term, values in shaped.items() if term != "diverged"}
        means[name]["diverged"] = shaped["diverged"][:, 0] if repeats == 1 else shaped["diverged"].sum(axis=1)
        per_episode[name], returned[name] = shaped, episodes
    fitness = solution_fitness([terms["fitness"] for terms in means.values()], config)
    return Evaluation(fitness=fitness, bodies=means, per_episode=per_episode, episodes=returned)
