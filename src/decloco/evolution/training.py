"""A training run: a search algorithm (``searchers``) stepping a LocomotionProblem, one generation at a time.

The search knows nothing of MuJoCo and the problem nothing of PGPE; before each generation a
``BodySchedule`` decides its ``GenerationPlan`` (the bodies every solution of it runs on) and
hands it to the problem; observers (the run directory, a progress display) get a
``GenerationStats`` after each generation. The state that makes a run continue exactly — the
search distribution, the ClipUp velocity, the last population with its evaluations (PGPE's
next step follows its gradient), the step count, the random generators, the body schedule's
generator and the best solution so far — is captured by ``Training.state`` and put back by
``Training.restore``: a resumed run samples the same solutions as one never stopped.

Model selection is not a winner's curse: the best sample of a run is its luckiest draw, so
every ``[run] center_every`` generations the centre is measured on micro-perturbed episodes,
and at the end ``select`` measures the centre and the best samples seen the same way
(``[run] select_repeats`` episodes per body, the same draws for all) and picks the best.
"""

from __future__ import annotations

import logging
import math
import random
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import torch
import decloco.evolution.evotorch_import  # noqa: F401  (EvoTorch without its loggers' imports: before it)
from evotorch.algorithms.searchalgorithm import SearchAlgorithm

from decloco.evolution.config import Config
from decloco.evolution.problem import EVAL_DATA_TERMS, GenerationPlan, LocomotionProblem
from decloco.evolution.records import LOGGED_TERMS, GenerationStats, PerturbedMeasure, Selection, Solution
from decloco.evolution.schedule import SELECTION_STREAM, BodySchedule, measured_bodies
from decloco.evolution.searchers import center, make_searcher, restore_searcher, searcher_state, stdev_norm
from decloco.bodies.mjcf import build_model
from decloco.fitness import evaluate
from decloco.simulation import make_engine
from decloco.simulation.perturbation import DEFAULT_SIGMA, episode_perturbations

STATE_VERSION = 1

# EvoTorch logs every constructor decision at INFO; a training run has its own progress display.
logging.getLogger("evotorch").setLevel(logging.WARNING)


@dataclass
class Training:
    """A search (PGPE, SNES or CMA-ES) on a LocomotionProblem, ``generation`` steps done, ``best`` the best so far."""

    config: Config
    problem: LocomotionProblem
    searcher: SearchAlgorithm
    schedule: BodySchedule
    generation: int = 0
    best: Solution | None = None
    plan: GenerationPlan | None = None  # of the last generation evaluated
    top_samples: list[Solution] = field(default_factory=list)  # the best generation-bests, best first
    _judge: object | None = None  # the engine on the judge's physics, when it is not the training's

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
        schedule = BodySchedule([body.name for body in bodies], run.bodies_per_generation or None, seed)
        problem = LocomotionProblem(
            controller=config.controller(), bodies=bodies, slots=schedule.slots, simulation=config.simulation,
            fitness=config.fitness, initial_bounds=(config.optimizer.init_low, config.optimizer.init_high),
            seed=seed, threads=run.threads if threads is None else threads,
            num_actors=run.actors if actors is None else actors, space=config.search_space(),
        )
        searcher = make_searcher(problem, config)
        if problem.num_actors >= 2:
            # Creating the actors draws their seeds from the problem's generator; put it back so
            # that a run samples the same solutions with or without actors, and when resumed.
            generator_state = problem.generator.get_state()
            problem.all_remote_problems()
            problem.generator.set_state(generator_state)
        return cls(config=config, problem=problem, searcher=searcher, schedule=schedule)

    def close(self) -> None:
        if self._judge is not None:
            self._judge.close()
            self._judge = None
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
        stats = self._stats(time.perf_counter() - started)
        every = self.config.run.center_every
        if every and self.generation % every == 0:
            stats.center_measure = self.measure(stats.center[None])
        return stats

    def run(self, generations: int, on_generation: Callable[[GenerationStats], None]) -> None:
        """Step until ``generations`` are done, calling ``on_generation`` after each."""
        while self.generation < generations:
            on_generation(self.step())

    def _stats(self, seconds: float) -> GenerationStats:
        evals = self.searcher.population.access_evals().detach().cpu().numpy()
        fitness, data = evals[:, 0], evals[:, 1:]
        index = int(np.argmax(fitness))
        values = self.searcher.population.access_values(keep_evals=True)
        best = Solution(self.generation, float(fitness[index]),
                        self.problem.parameters(values[index].detach().cpu().numpy()[None])[0].copy(),
                        self._terms(data[index]))
        new_best = None
        if self.best is None or best.fitness > self.best.fitness:
            self.best = new_best = best
        self._keep_top(best)
        diverged = data.reshape(len(fitness), len(self.plan.bodies), len(EVAL_DATA_TERMS))[
            :, :, EVAL_DATA_TERMS.index("diverged")]
        return GenerationStats(
            generation=self.generation,
            best=best.fitness,
            median=float(np.median(fitness)),
            mean=float(np.mean(fitness)),
            worst=float(np.min(fitness)),
            best_ever=self.best.fitness,
            stdev_norm=stdev_norm(self.searcher),
            best_solution=best,
            new_best=new_best,
            wall_seconds=seconds,
            floor_episodes=int(diverged.sum()),
            physics_steps=len(fitness) * len(self.plan.bodies) * self.config.fitness.repeats * self.config.simulation.steps,
            bodies=self.plan.bodies,
            center=self.center(),
        )

    def center(self) -> np.ndarray:
        """The search distribution's centre as the controller's parameters (num_params,)."""
        return self.problem.parameters(center(self.searcher)[None])[0]

    def _keep_top(self, sample: Solution) -> None:
        """Keep the [run] candidates − 1 best generation-bests (earlier first among equals)."""
        kept = [*self.top_samples, sample]
        kept.sort(key=lambda solution: -solution.fitness)  # stable: the earlier of equal fitness first
        self.top_samples = kept[: max(0, self.config.run.candidates - 1)]

    def measure(self, params: np.ndarray) -> PerturbedMeasure:
        """``params`` (n x num_params) on every training body, [run] select_repeats micro-perturbed
        episodes each, the same draws for every call of the run (a fixed key of its seed)."""
        sigma = self.config.simulation.perturbation or DEFAULT_SIGMA
        repeats = self.config.run.select_repeats
        engine, judge = self.judge_engine(), self.config.judge_simulation
        key = (self.config.run.seed, SELECTION_STREAM)
        robots = {robot.body.name: robot for robot in engine.robots}
        names = self.measured_bodies()
        noise = [episode_perturbations(name, robots[name].num_hinges, judge.num_controls, sigma,
                                       key, repeats, len(params)) for name in names]
        evaluation = evaluate(engine, self.problem.controller, params, self.config.fitness, repeats=repeats,
                              target_noise=noise, bodies=names)
        bodies = {
            name: {term: [np.quantile(episodes[term], q, axis=1).tolist() for q in (0.5, 0.1, 0.9)]
                   for term in ("displacement_x", "fitness")}
            for name, episodes in evaluation.per_episode.items()
        }
        return PerturbedMeasure(fitness=evaluation.fitness, bodies=bodies, repeats=repeats, perturbation=sigma,
                                physics=judge.physics)

    def judge_engine(self):
        """The engine of the centre checks and the selection: the training's own, or one on the
        judge's physics ([judge]) over the measured bodies, made once (also on the training's
        physics where the training's engine holds only each plan's bodies of a large pool)."""
        judge = self.config.judge_simulation
        if judge == self.config.simulation and self.problem.whole_pool:
            return self.problem.engine()  # the whole pool's, the training's own
        if self._judge is None:
            names = set(self.measured_bodies())
            robots = [build_model(body, **judge.model_options()) for body in self.problem.bodies if body.name in names]
            self._judge = make_engine(robots, judge, self.problem.engine_threads)
        return self._judge

    def measured_bodies(self) -> list[str]:
        """The bodies the centre and the candidates are measured on (``measured_bodies``)."""
        return measured_bodies(self.schedule.pool, self.config.run.seed)

    def select(self) -> Selection:
        """Measure the centre and the best samples seen (and an adaptation's start); the best
        perturbed training fitness wins."""
        candidates = [Solution(self.generation, math.nan, self.center(), {}), *self.top_samples]
        labels = ["centre"] + [f"sample of generation {solution.generation}" for solution in self.top_samples]
        if self.problem.space is not None:  # an adaptation never hands back less than its start
            candidates.append(Solution(0, math.nan, self.problem.parameters(np.zeros((1, self.problem.space.size)))[0], {}))
            labels.append("start")
        measure = self.measure(np.stack([candidate.params for candidate in candidates]))
        return Selection(self.generation, candidates, labels, measure, self.best)

    def _terms(self, row: np.ndarray) -> dict[str, dict[str, float]]:
        per_body = row.reshape(len(self.plan.bodies), len(EVAL_DATA_TERMS))
        return {
            name: {term: float(per_body[slot, EVAL_DATA_TERMS.index(term)]) for term in LOGGED_TERMS}
            for slot, name in enumerate(self.plan.bodies)
        }

    def state(self) -> dict:
        """Everything needed to continue exactly (tensors cloned: pickle it right away or keep it)."""
        return {
            "version": STATE_VERSION,
            "generation": self.generation,
            "best": self.best,
            **searcher_state(self.searcher),
            "problem_generator": self.problem.generator.get_state(),
            "body_schedule": self.schedule.state(),
            "plan": self.plan,
            "top_samples": self.top_samples,
            "torch_rng": torch.get_rng_state(),
            "numpy_rng": np.random.get_state(),
            "python_rng": random.getstate(),
        }

    def restore(self, state: dict) -> None:
        """Put back a ``state()`` taken from a run with the same config."""
        if state.get("version") != STATE_VERSION:
            raise ValueError(f"checkpoint state version {state.get('version')!r}, expected {STATE_VERSION}")
        restore_searcher(self.searcher, self.problem, state)
        self.problem.generator.set_state(state["problem_generator"])
        if "body_schedule" in state:
            self.schedule.restore(state["body_schedule"])
            self.plan = state["plan"]
            self.top_samples = state["top_samples"]
        else:  # a checkpoint from before body schedules (they drew nothing) and candidate lists
            self.top_samples = [] if state["best"] is None else [state["best"]][: max(0, self.config.run.candidates - 1)]
        torch.set_rng_state(state["torch_rng"])
        np.random.set_state(state["numpy_rng"])
        random.setstate(state["python_rng"])
        self.generation = state["generation"]
        self.best = state["best"]
