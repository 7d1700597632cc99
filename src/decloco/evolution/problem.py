"""The EvoTorch problem: maximise a controller's fitness over the bodies of each generation.

The problem holds a pool of bodies and, for the generation being evaluated, a
``GenerationPlan``: which of them every solution of that generation runs on. The training
hands it the plan before each generation; with Ray actors, EvoTorch's sync hooks
(``_make_sync_data_for_actors`` / ``_use_sync_data_from_main``) carry it to every actor before
the batch is split, so all actors evaluate on the same bodies.

``_evaluate_batch`` hands the whole batch (or, with Ray actors, the actor's slice) to ONE
engine, which simulates every (solution, body) episode of the plan together. A pool of up to
``WHOLE_POOL`` bodies is compiled once per process, whole; a larger one (bodies drawn fresh
from thousands, ``[run] bodies_per_generation``) only as each plan names its bodies, the last
few plans' models kept. An episode does not depend on the other bodies of its engine, so either
way gives the same bits. (On the Warp backend each new plan also puts its models on the device
again: a large pool costs that once per generation.) Besides the fitness, every per-body term of every solution goes
back as EvoTorch evaluation data, so the terms reach the main process whether the batch was
evaluated here or by actors.

With ``[fitness] repeats`` K and ``[simulation] perturbation`` σ > 0, every solution runs K
micro-perturbed episodes per body, the draws keyed by the plan (the same for every solution of
the generation, fresh each generation); a body's terms are their means.

Evaluation data columns, per body slot i of the plan (its i-th body): that body's
``EVAL_DATA_TERMS`` (fitness, distance, movement, asymmetry, displacement_x, diverged
episodes).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch
import decloco.evolution.evotorch_import  # noqa: F401  (EvoTorch without its loggers' imports: before it)
from evotorch import Problem, SolutionBatch

from decloco.bodies import Body, build_model
from decloco.controllers import Controller
from decloco.controllers.adaptation import SearchSpace
from decloco.fitness import FitnessConfig, evaluate
from decloco.simulation import EpisodeEngine, SimulationConfig, default_threads, make_engine
from decloco.simulation.perturbation import episode_perturbations

EVAL_DATA_TERMS = ("fitness", "distance", "movement", "asymmetry", "displacement_x", "diverged")
WHOLE_POOL = 64  # bodies: a pool up to this size is compiled whole; a larger one plan by plan
KEPT_PLANS = 4  # a large pool keeps the compiled models of this many plans' worth of bodies


@dataclass(frozen=True)
class GenerationPlan:
    """What one generation is evaluated on, the same for every solution of it: body names of the
    pool, and the key of its micro-perturbation draws (None: unperturbed episodes)."""

    bodies: tuple[str, ...]
    perturbation_key: tuple[int, ...] | None = None


class LocomotionProblem(Problem):
    """Fitness of (num_params,) controller parameter vectors on the plan's bodies, maximised.

    bodies: the pool; slots: bodies per generation (default: the whole pool, every generation).
    threads: simulation threads of the engine that evaluates; 0 means every core of the machine
    it runs on, shared among the ``num_actors`` actors (each gets max(1, cores // num_actors)).
    space: with ``decloco adapt``, the solutions are offsets in this space around a trained
    controller (``controllers.adaptation``), expanded to the controller's parameters here.
    """

    def __init__(self, *, controller: Controller, bodies: Sequence[Body], simulation: SimulationConfig,
                 fitness: FitnessConfig, initial_bounds: tuple[float, float], seed: int, threads: int = 0,
                 num_actors: int = 0, slots: int | None = None, space: SearchSpace | None = None):
        self.controller = controller
        self.space = space
        self.bodies = list(bodies)
        self.slots = len(self.bodies) if slots is None else int(slots)
        self.plan = GenerationPlan(tuple(body.name for body in self.bodies[: self.slots]))
        self.simulation = simulation
        self.fitness_config = fitness
        self.threads = int(threads)
        self._engine: EpisodeEngine | None = None
        self._engine_bodies: tuple[str, ...] | None = None  # the bodies the engine was built for (None: the pool)
        self._robots: dict | None = {}  # a large pool's compiled models by body name, the most recent last
        self._by_name = {body.name: body for body in self.bodies}
        super().__init__(
            "max",
            solution_length=controller.num_params if space is None else space.size,
            initial_bounds=initial_bounds,
            dtype=torch.float64,  # the engine computes in float64: evaluate exactly what is stored
            device="cpu",
            seed=seed,
            eval_data_length=len(EVAL_DATA_TERMS) * self.slots,
            num_actors=num_actors if num_actors >= 2 else None,
            # Asking for GPUs that are not there makes Ray wait for them forever (EvoTorch 0.6.1).
            num_gpus_per_actor=0 if num_actors >= 2 else None,
            store_solution_stats=False,
        )

    def seed(self, seed: int | None = None) -> None:
        """EvoTorch 0.6.1's actors call ``problem.seed(...)``, a method its Problem does not have
        (it is ``manual_seed``): without this alias ``Problem(seed=...)`` with actors crashes."""
        self.manual_seed(seed)

    @property
    def _nonserialized_attribs(self) -> list[str]:
        # The engine (MuJoCo models, thread pool) is built where the problem evaluates, not shipped.
        return [*super()._nonserialized_attribs, "_engine", "_robots"]

    def set_plan(self, plan: GenerationPlan) -> None:
        """Evaluate the next batches on ``plan``'s bodies (``slots`` of the pool's names)."""
        pool = {body.name for body in self.bodies}
        if len(plan.bodies) != self.slots or not set(plan.bodies) <= pool or len(set(plan.bodies)) != self.slots:
            raise ValueError(f"a plan needs {self.slots} distinct bodies of the pool, got {plan.bodies}")
        self.plan = plan

    def _make_sync_data_for_actors(self) -> GenerationPlan:
        return self.plan

    def _use_sync_data_from_main(self, received: GenerationPlan) -> None:
        self.plan = received

    @property
    def engine_threads(self) -> int:
        """Threads for this process's engine: ``threads``, or this machine's cores shared by the actors."""
        if self.threads > 0:
            return self.threads
        sharing = self._num_actors if self.is_remote and self._num_actors >= 2 else 1
        return max(1, default_threads() // sharing)

    @property
    def whole_pool(self) -> bool:
        """The engine holds the whole pool (``WHOLE_POOL``), not only the plan's bodies."""
        return len(self.bodies) <= WHOLE_POOL

    def engine(self) -> EpisodeEngine:
        """This process's engine: for the whole pool, built on first use and kept; for a pool of
        more than ``WHOLE_POOL`` bodies, for the plan's bodies, built again when the plan changes."""
        whole = self.whole_pool
        wanted = None if whole else tuple(self.plan.bodies)
        if self._engine is not None and self._engine_bodies != wanted:
            self._engine.close()
            self._engine = None
        if self._engine is None:
            if whole:
                robots = [build_model(body, **self.simulation.model_options()) for body in self.bodies]
            else:
                robots = [self._robot(name) for name in wanted]
            self._engine = make_engine(robots, self.simulation, self.engine_threads)
            self._engine_bodies = wanted
        return self._engine

    def _robot(self, name: str):
        """A large pool's body ``name`` compiled, from the models of the last ``KEPT_PLANS`` plans."""
        if self._robots is None:  # a copy (a Ray actor's): EvoTorch ships none of them
            self._robots = {}
        robot = self._robots.pop(name, None) or build_model(self._by_name[name], **self.simulation.model_options())
        self._robots[name] = robot  # the most recent last
        while len(self._robots) > KEPT_PLANS * self.slots:
            self._robots.pop(next(iter(self._robots)))
        return robot

    def close(self) -> None:
        if self._engine is not None:
            self._engine.close()
            self._engine = None
            self._engine_bodies = None

    def parameters(self, values: np.ndarray) -> np.ndarray:
        """(N x num_params) the controller's parameters of solutions (N x solution_length)."""
        values = np.asarray(values, dtype=np.float64)
        return values if self.space is None else self.space.expand(values)

    def _evaluate_batch(self, batch: SolutionBatch) -> None:
        params = self.parameters(batch.values.detach().cpu().numpy().astype(np.float64, copy=False))
        engine, plan, repeats = self.engine(), self.plan, self.fitness_config.repeats
        options = {}
        if plan.perturbation_key is not None:
            hinges = {robot.body.name: robot.num_hinges for robot in engine.robots}
            options["target_noise"] = [
                episode_perturbations(name, hinges[name], self.simulation.num_controls, self.simulation.perturbation,
                                      plan.perturbation_key, repeats, len(params))
                for name in plan.bodies
            ]
        evaluation = evaluate(engine, self.controller, params, self.fitness_config, repeats=repeats,
                              bodies=plan.bodies, **options)
        data = np.empty((len(params), len(EVAL_DATA_TERMS) * self.slots))
        for slot, name in enumerate(self.plan.bodies):
            terms = evaluation.bodies[name]
            for offset, term in enumerate(EVAL_DATA_TERMS):
                data[:, slot * len(EVAL_DATA_TERMS) + offset] = terms[term]
        batch.set_evals(torch.as_tensor(evaluation.fitness, dtype=torch.float64),
                        torch.as_tensor(data, dtype=torch.float64))
