"""The EvoTorch problem: maximise a controller's fitness over the training bodies.

``_evaluate_batch`` hands the whole batch (or, with Ray actors, the actor's slice) to ONE
decloco ``Engine``, which simulates every (solution, body) episode together. Besides the
fitness, every per-body term of every solution goes back as EvoTorch evaluation data, so the
terms reach the main process whether the batch was evaluated here or by actors.

Evaluation data columns, per training body B in order: ``B``'s ``TERMS`` (fitness, distance,
movement, asymmetry, displacement_x, diverged (0 or 1)).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from evotorch import Problem, SolutionBatch

from decloco.bodies import Body, build_model
from decloco.controllers import Controller
from decloco.fitness import FitnessConfig, evaluate
from decloco.simulation import Engine, SimulationConfig, default_threads

TERMS = ("fitness", "distance", "movement", "asymmetry", "displacement_x", "diverged")


class LocomotionProblem(Problem):
    """Fitness of (num_params,) controller parameter vectors on ``bodies``, maximised.

    threads: simulation threads of the engine that evaluates; 0 means every core of the machine
    it runs on, shared among the ``num_actors`` actors (each gets max(1, cores // num_actors)).
    """

    def __init__(self, *, controller: Controller, bodies: Sequence[Body], simulation: SimulationConfig,
                 fitness: FitnessConfig, initial_bounds: tuple[float, float], seed: int, threads: int = 0,
                 num_actors: int = 0):
        self.controller = controller
        self.bodies = list(bodies)
        self.simulation = simulation
        self.fitness_config = fitness
        self.threads = int(threads)
        self._engine: Engine | None = None
        super().__init__(
            "max",
            solution_length=controller.num_params,
            initial_bounds=initial_bounds,
            dtype=torch.float64,  # the engine computes in float64: evaluate exactly what is stored
            device="cpu",
            seed=seed,
            eval_data_length=len(TERMS) * len(self.bodies),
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
        return [*super()._nonserialized_attribs, "_engine"]

    @property
    def engine_threads(self) -> int:
        """Threads for this process's engine: ``threads``, or this machine's cores shared by the actors."""
        if self.threads > 0:
            return self.threads
        sharing = self._num_actors if self.is_remote and self._num_actors >= 2 else 1
        return max(1, default_threads() // sharing)

    def engine(self) -> Engine:
        if self._engine is None:
            robots = [build_model(body, torque_limited=self.simulation.torque_limited) for body in self.bodies]
            self._engine = Engine(robots, config=self.simulation, threads=self.engine_threads)
        return self._engine

    def close(self) -> None:
        if self._engine is not None:
            self._engine.close()
            self._engine = None

    def _evaluate_batch(self, batch: SolutionBatch) -> None:
        params = batch.values.detach().cpu().numpy().astype(np.float64, copy=False)
        evaluation = evaluate(self.engine(), self.controller, params, self.fitness_config)
        data = np.empty((len(params), len(TERMS) * len(self.bodies)))
        for index, body in enumerate(self.bodies):
            terms = evaluation.bodies[body.name]
            for offset, term in enumerate(TERMS):
                data[:, index * len(TERMS) + offset] = terms[term]
        batch.set_evals(torch.as_tensor(evaluation.fitness, dtype=torch.float64),
                        torch.as_tensor(data, dtype=torch.float64))
