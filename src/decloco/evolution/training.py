"""A training run: PGPE with ClipUp stepping a LocomotionProblem, one generation at a time.

The search knows nothing of MuJoCo and the problem nothing of PGPE; before each generation a
``BodySchedule`` decides its ``GenerationPlan`` (the bodies every solution of it runs on) and
hands it to the problem; observers (the run directory, a progress display) get a
``GenerationStats`` after each generation. The state that makes a run continue exactly — the
search distribution, the ClipUp velocity, the last population with its evaluations (PGPE's
next step follows its gradient), the step count, the random generators, the body schedule's
generator and the best solution so far — is captured by ``Training.state`` and put back by
``Training.restore``: a resumed run samples the same solutions as one never stopped.
"""

from __future__ import annotations

import logging
import random
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch
from evotorch import SolutionBatch
from evotorch.algorithms import PGPE

from decloco.evolution.config import Config
from decloco.evolution.problem import EVAL_DATA_TERMS, GenerationPlan, LocomotionProblem
from decloco.evolution.records import LOGGED_TERMS, GenerationStats, Solution

STATE_VERSION = 1
BODY_DRAW_STREAM = 0x626F6479  # the body schedule's own stream of the run's seed ("body")

# EvoTorch logs every constructor decision at INFO; a training run has its own progress display.
logging.getLogger("evotorch").setLevel(logging.WARNING)


class BodySchedule:
    """Which of the pool's bodies each generation runs on: all of them, or ``per_generation`` drawn
    without replacement, fresh each generation, from the run's seed (its own stream, so the
    search's random numbers do not depend on it)."""

    def __init__(self, pool: list[str], per_generation: int | None, seed: int):
        if per_generation is not None and not 1 <= per_generation <= len(pool):
            raise ValueError(f"bodies per generation must be in 1..{len(pool)}, got {per_generation}")
        self.pool = list(pool)
        self.per_generation = per_generation
        self._rng = np.random.default_rng([seed, BODY_DRAW_STREAM])

    @property
    def slots(self) -> int:
        return len(self.pool) if self.per_generation is None else self.per_generation

    def next_bodies(self) -> tuple[str, ...]:
        if self.per_generation is None:
            return tuple(self.pool)
        drawn = self._rng.choice(len(self.pool), size=self.per_generation, replace=False)
        return tuple(self.pool[index] for index in drawn)

    def state(self) -> dict:
        return self._rng.bit_generator.state

    def restore(self, state: dict) -> None:
        self._rng.bit_generator.state = state


@dataclass
class Training:
    """A PGPE search on a LocomotionProblem, ``generation`` steps done, ``best`` the best so far."""

    config: Config
    problem: LocomotionProblem
    searcher: PGPE
    schedule: BodySchedule
    generation: int = 0
    best: Solution | None = None
    plan: GenerationPlan | None = None  # of the last generation evaluated

    @classmethod
    def start(cls, config: Config, *, threads: int | None = None, actors: int | None = None) -> "Training":
        """A fresh search seeded from ``[run] seed``. With actors, Ray must be initialised already.

        threads, actors: override ``[run]`` (they change where the work runs, never the result).
        """
        run = config.run
        seed = run.seed
        random.seed(seed)
        np.random.seed(seed % 2**32)
        torch.manual_seed(seed)
        bodies = config.bodies()
        schedule = BodySchedule([body.name for body in bodies], None, seed)
        problem = LocomotionProblem(
            controller=config.controller(), bodies=bodies, slots=schedule.slots, simulation=config.simulation,
            fitness=config.fitness, initial_bounds=(config.optimizer.init_low, config.optimizer.init_high),
            seed=seed, threads=run.threads if threads is None else threads,
            num_actors=run.actors if actors is None else actors,
        )
        optimizer = config.optimizer
        searcher = PGPE(
            problem,
            popsize=run.popsize,
            radius_init=optimizer.radius_init,
            center_learning_rate=optimizer.center_learning_rate,
            stdev_learning_rate=optimizer.stdev_learning_rate,
            optimizer="clipup",
            optimizer_config={"max_speed": optimizer.max_speed, "momentum": optimizer.momentum},
            ranking_method=optimizer.ranking,
            symmetric=optimizer.symmetric,
        )
        if problem.num_actors >= 2:
            # Creating the actors draws their seeds from the problem's generator; put it back so
            # that a run samples the same solutions with or without actors, and when resumed.
            generator_state = problem.generator.get_state()
            problem.all_remote_problems()
            problem.generator.set_state(generator_state)
        return cls(config=config, problem=problem, searcher=searcher, schedule=schedule)

    def close(self) -> None:
        if self.problem.actors:
            self.problem.kill_actors()
        self.problem.close()

    def __enter__(self) -> "Training":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def step(self) -> GenerationStats:
        """Run one generation (PGPE update from the last population, then sample and evaluate)."""
        started = time.perf_counter()
        perturbed = self.config.simulation.perturbation > 0
        key = (self.config.run.seed, self.generation + 1) if perturbed else None  # fresh draws each generation
        self.plan = GenerationPlan(self.schedule.next_bodies(), perturbation_key=key)
        self.problem.set_plan(self.plan)
        self.searcher.step()
        self.generation += 1
        return self._stats(time.perf_counter() - started)

    def run(self, generations: int, on_generation: Callable[[GenerationStats], None]) -> None:
        """Step until ``generations`` are done, calling ``on_generation`` after each."""
        while self.generation < generations:
            on_generation(self.step())

    def _stats(self, seconds: float) -> GenerationStats:
        evals = self.searcher.population.access_evals().detach().cpu().numpy()
        fitness, data = evals[:, 0], evals[:, 1:]
        index = int(np.argmax(fitness))
        values = self.searcher.population.access_values(keep_evals=True)
        best = Solution(self.generation, float(fitness[index]), values[index].detach().cpu().numpy().copy(),
                        self._terms(data[index]))
        new_best = None
        if self.best is None or best.fitness > self.best.fitness:
            self.best = new_best = best
        diverged = data.reshape(len(fitness), len(self.plan.bodies), len(EVAL_DATA_TERMS))[
            :, :, EVAL_DATA_TERMS.index("diverged")]
        return GenerationStats(
            generation=self.generation,
            best=best.fitness,
            median=float(np.median(fitness)),
            mean=float(np.mean(fitness)),
            worst=float(np.min(fitness)),
            best_ever=self.best.fitness,
            stdev_norm=float(torch.linalg.vector_norm(self.searcher.status["stdev"])),
            best_solution=best,
            new_best=new_best,
            wall_seconds=seconds,
            floor_episodes=int(diverged.sum()),
            physics_steps=len(fitness) * len(self.plan.bodies) * self.config.fitness.repeats * self.config.simulation.steps,
        )

    def _terms(self, row: np.ndarray) -> dict[str, dict[str, float]]:
        per_body = row.reshape(len(self.plan.bodies), len(EVAL_DATA_TERMS))
        return {
            name: {term: float(per_body[slot, EVAL_DATA_TERMS.index(term)]) for term in LOGGED_TERMS}
            for slot, name in enumerate(self.plan.bodies)
        }

    def state(self) -> dict:
        """Everything needed to continue exactly (tensors cloned: pickle it right away or keep it)."""
        searcher = self.searcher
        population = searcher.population
        return {
            "version": STATE_VERSION,
            "generation": self.generation,
            "best": self.best,
            "distribution": searcher._distribution,
            "optimizer": searcher._optimizer,
            "first_iter": searcher._first_iter,
            "steps_count": searcher._steps_count,
            "population_values": None if population is None else population.access_values(keep_evals=True).clone(),
            "population_evals": None if population is None else population.access_evals().clone(),
            "problem_generator": self.problem.generator.get_state(),
            "body_schedule": self.schedule.state(),
            "plan": self.plan,
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": np.random.get_state(),
            "python_rng": random.getstate(),
        }

    def restore(self, state: dict) -> None:
        """Put back a ``state()`` taken from a run with the same config."""
        if state.get("version") != STATE_VERSION:
            raise ValueError(f"checkpoint state version {state.get('version')!r}, expected {STATE_VERSION}")
        searcher = self.searcher
        searcher._distribution = state["distribution"]
        searcher._optimizer = state["optimizer"]
        searcher._first_iter = state["first_iter"]
        searcher._steps_count = state["steps_count"]
        values, evals = state["population_values"], state["population_evals"]
        if values is not None:
            population = SolutionBatch(self.problem, popsize=len(values), device="cpu", empty=True)
            population.set_values(values)
            population.set_evals(evals)
            searcher._population = population
        self.problem.generator.set_state(state["problem_generator"])
        if "body_schedule" in state:  # checkpoints from before body schedules drew nothing
            self.schedule.restore(state["body_schedule"])
            self.plan = state["plan"]
        torch.set_rng_state(state["torch_rng"])
        np.random.set_state(state["numpy_rng"])
        random.setstate(state["python_rng"])
        self.generation = state["generation"]
        self.best = state["best"]
