"""The closed-loop engine timed against MuJoCo's open-loop rollout of the same episodes.

What ``decloco bench`` measures (docs/benchmarks.md): for one body and one batch of episodes,

- **engine**: ``Engine.run`` on a controller workload, closed loop (17 physics steps in
  MuJoCo's C rollout, then one vectorised controller call, 353 times for 6 s);
- **rollout**: one ``mujoco.rollout.Rollout.rollout`` call over the whole episode, open loop,
  replaying the engine's recorded targets, each held over its control period. Same model,
  same rest start state (cold solver warmstart, as the engine starts), same thread count
  (no pool for one thread, as the engine), full trajectory of states and sensor readings
  written to preallocated arrays (the engine's chunks write theirs too).

Both run in one process, interleaved (engine, rollout, engine, rollout, ...) after one
untimed warm-up of each, because the machines this runs on are noisy: a burst of load
hits both members of a pair. The reported pair is the one with the median ratio, so
``ratio == engine_steps_per_s / rollout_steps_per_s`` exactly; the spread of every pair is
reported too. Steps per second count physics steps: episodes x 6000 / wall seconds.

Workloads:

- ``decloco`` (default): DecLoco (SCN, 4 neighbours) parameter vectors uniform in (-1, 1),
  row by row from ``default_rng(seed)``: the vectors of ``decloco evaluate --random N --seed
  S``, and of PGPE's initial bounds. They flail rather than walk, with many floor contacts,
  which is what training spends its time on.
- ``sine``: Revolve2's benchmark brain (``controllers.SineGait``), every
  hinge j of n at A sin(2π f t + 2π j / n), t = k / 60 s at the k-th control step, no
  control at t = 0 (targets 0, as in Revolve2); run closed loop by the engine like any
  controller. It is what the side-by-side with Revolve2 uses.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field

import mujoco
import numpy as np
from mujoco import rollout

from decloco.bodies.mjcf import RobotModel
from decloco.controllers import Controller, SineGait, make_controller, random_params
from decloco.errors import UserError
from decloco.simulation import SimulationConfig, default_threads, make_engine
from decloco.simulation.engine import CTRL, FULLPHYSICS

WORKLOADS = ("decloco", "sine")
MIN_PAIRS = 3
SCALING_EPISODES = (16, 64, 254)  # 254: the paper's population


def workload(name: str, episodes: int, seed: int = 0) -> tuple[Controller | SineGait, np.ndarray]:
    """(controller, params (episodes x num_params)) of the workload called ``name`` (see module doc)."""
    if name == "decloco":
        controller = make_controller("decloco")
        return controller, random_params(controller, episodes, seed)
    if name == "sine":
        return SineGait(), np.zeros((episodes, 0))
    raise UserError(f"unknown workload {name!r} (known: {', '.join(WORKLOADS)})")


@dataclass
class PairedTiming:
    """Interleaved timings of one (body, episodes, threads) configuration.

    engine_seconds, rollout_seconds: wall seconds of each timed run, pair i = (engine[i], rollout[i]).
    engine_cpu_seconds, rollout_cpu_seconds: CPU seconds of this process (all threads) in each run:
        less hurt by other processes' load than wall time, but blind to threads left waiting.
    mean_contacts: floor and self contacts per physics step (at each control step, every episode).
    max_end_difference_m: largest distance between where the engine and the open-loop replay
        left an episode's core: they simulate the same episodes (the engine's solver warmstart
        at each control step is rebuilt, not carried, so the two agree to solver tolerance).
    """

    body: str
    episodes: int
    threads: int
    steps_per_run: int
    engine_seconds: list[float]
    rollout_seconds: list[float]
    engine_cpu_seconds: list[float]
    rollout_cpu_seconds: list[float]
    mean_contacts: float
    max_end_difference_m: float

    @property
    def ratios(self) -> list[float]:
        return [r / e for e, r in zip(self.engine_seconds, self.rollout_seconds)]

    @property
    def median_pair(self) -> int:
        """Index of the pair with the median ratio (the lower middle one for an even count)."""
        order = sorted(range(len(self.ratios)), key=self.ratios.__getitem__)
        return order[(len(order) - 1) // 2]

    @property
    def engine_steps_per_s(self) -> float:
        return self.steps_per_run / self.engine_seconds[self.median_pair]

    @property
    def rollout_steps_per_s(self) -> float:
        return self.steps_per_run / self.rollout_seconds[self.median_pair]

    @property
    def ratio(self) -> float:
        return self.engine_steps_per_s / self.rollout_steps_per_s

    @property
    def cpu_ratio(self) -> float:
        """Median over the pairs of rollout CPU seconds / engine CPU seconds."""
        return float(np.median([r / e for e, r in zip(self.engine_cpu_seconds, self.rollout_cpu_seconds)]))

    def as_dict(self) -> dict:
        return {
            "engine_steps_per_s": self.engine_steps_per_s,
            "rollout_steps_per_s": self.rollout_steps_per_s,
            "ratio": self.ratio,
            "threads": self.threads,
            "episodes": self.episodes,
            "body": self.body,
            "pairs": len(self.ratios),
            "ratios": self.ratios,
            "engine_steps_per_s_all": [self.steps_per_run / s for s in self.engine_seconds],
            "rollout_steps_per_s_all": [self.steps_per_run / s for s in self.rollout_seconds],
            "cpu_ratio": self.cpu_ratio,
            "mean_contacts": self.mean_contacts,
            "max_end_difference_m": self.max_end_difference_m,
        }


def time_pairs(robot: RobotModel, controller: Controller | SineGait, params: np.ndarray, *,
               threads: int, pairs: int = 5, config: SimulationConfig = SimulationConfig()) -> PairedTiming:
    """Time ``pairs`` interleaved (engine, open-loop rollout) runs of the same episodes."""
    if pairs < MIN_PAIRS:
        raise UserError(f"bench needs at least {MIN_PAIRS} pairs of runs, got {pairs}")
    params = np.atleast_2d(params)
    episodes, steps, model = len(params), config.steps, robot.model
    with make_engine([robot], config, threads, backend="mujoco") as engine, \
            rollout.Rollout(nthread=threads if threads > 1 else 0) as pool:
        closed = engine.run(controller, params)[0]  # warm-up; its targets are what the rollout replays
        controls = np.repeat(closed.targets, config.control_period, axis=1)[:, :steps].copy()
        start = np.tile(robot.initial_state(), (episodes, 1))
        warmstart = np.zeros((episodes, model.nv))
        datas = [mujoco.MjData(model) for _ in range(threads)]
        states = np.empty((episodes, steps, start.shape[1]))
        sensordata = np.empty((episodes, steps, model.nsensordata))
        models = [model] * episodes

        def open_loop() -> None:
            pool.rollout(models, datas, start, controls, control_spec=CTRL, skip_checks=True, nstep=steps,
                         initial_warmstart=warmstart, state=states, sensordata=sensordata)

        open_loop()  # warm-up: also touches every page of the output arrays
        wall: dict[str, list[float]] = {"engine": [], "rollout": []}
        cpu: dict[str, list[float]] = {"engine": [], "rollout": []}
        for _ in range(pairs):
            for member, run in (("engine", lambda: engine.run(controller, params)), ("rollout", open_loop)):
                began, began_cpu = time.perf_counter(), time.process_time()
                run()
                wall[member].append(time.perf_counter() - began)
                cpu[member].append(time.process_time() - began_cpu)
    ends = states[:, -1, 1:4]  # state = [time, qpos (free joint x y z first), ...]
    return PairedTiming(
        body=robot.body.name, episodes=episodes, threads=threads, steps_per_run=episodes * steps,
        engine_seconds=wall["engine"], rollout_seconds=wall["rollout"],
        engine_cpu_seconds=cpu["engine"], rollout_cpu_seconds=cpu["rollout"],
        mean_contacts=_mean_contacts(model, states[:, :: config.control_period]),
        max_end_difference_m=float(np.linalg.norm(ends - closed.core_end, axis=1).max()),
    )


def _mean_contacts(model: mujoco.MjModel, states: np.ndarray) -> float:
    """Mean ``ncon`` over (episodes x samples x nstate) full physics states."""
    data = mujoco.MjData(model)
    total = 0
    for state in states.reshape(-1, states.shape[-1]):
        mujoco.mj_setState(model, data, state, FULLPHYSICS)
        mujoco.mj_forward(model, data)
        total += data.ncon
    return total / (states.shape[0] * states.shape[1])


def scaling_threads(cores: int) -> list[int]:
    """1, 2, 4, ... below ``cores``, then ``cores``."""
    counts = [1]
    while counts[-1] * 2 < cores:
        counts.append(counts[-1] * 2)
    return counts + ([cores] if cores > 1 else [])


@dataclass
class BenchReport:
    """The main measurement, its optional scaling rows, and where it ran."""

    main: PairedTiming
    workload: str
    seconds: float
    torque_limited: bool
    machine: dict
    threads_scaling: list[PairedTiming] = field(default_factory=list)
    episodes_scaling: list[PairedTiming] = field(default_factory=list)

    def as_dict(self) -> dict:
        document = self.main.as_dict()
        document.update(workload=self.workload, seconds=self.seconds, torque_limited=self.torque_limited,
                        machine=self.machine)
        if self.threads_scaling or self.episodes_scaling:
            document["scaling"] = {
                "threads": [_row(t) for t in self.threads_scaling],
                "episodes": [_row(t) for t in self.episodes_scaling],
            }
        return document


def _row(timing: PairedTiming) -> dict:
    keys = ("threads", "episodes", "engine_steps_per_s", "rollout_steps_per_s", "ratio", "ratios")
    return {key: value for key, value in timing.as_dict().items() if key in keys}


def run_bench(robot: RobotModel, *, workload_name: str = "decloco", episodes: int = 64, threads: int,
              seconds: float = 6.0, pairs: int = 5, scaling: bool = False, scaling_pairs: int = MIN_PAIRS,
              seed: int = 0, cores: int | None = None, progress=None) -> BenchReport:
    """Time the engine against the open-loop rollout; with ``scaling``, also over thread counts
    (1, 2, 4, ... cores) and episode counts (16, 64, 254), ``scaling_pairs`` pairs each.

    progress: optional callable(str) told what is being timed.
    """
    if episodes < 1 or threads < 1 or seconds <= 0:
        raise UserError(f"bench needs episodes >= 1, threads >= 1 and seconds > 0 "
                        f"(got {episodes}, {threads}, {seconds})")
    config = SimulationConfig(seconds=seconds, torque_limited=robot.torque_limited)
    say = progress or (lambda message: None)
    load_before = os.getloadavg()[0]

    def measure(count: int, thread_count: int, repeats: int) -> PairedTiming:
        say(f"{robot.body.name}: {count} episodes on {thread_count} thread(s), {repeats} pairs")
        controller, params = workload(workload_name, count, seed)
        return time_pairs(robot, controller, params, threads=thread_count, pairs=repeats, config=config)

    main = measure(episodes, threads, pairs)
    report = BenchReport(main=main, workload=workload_name, seconds=seconds, torque_limited=robot.torque_limited,
                         machine={})
    if scaling:
        report.threads_scaling = [
            main if count == threads else measure(episodes, count, scaling_pairs)
            for count in scaling_threads(cores or threads)
        ]
        report.episodes_scaling = [
            main if count == episodes else measure(count, threads, scaling_pairs) for count in SCALING_EPISODES
        ]
    report.machine = machine_summary(load_before)
    return report


def machine_summary(load_before: float) -> dict:
    """CPU model, cores this process may use, and the 1-minute load average before and after."""
    model = "unknown"
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            model = next(line.split(":", 1)[1].strip() for line in cpuinfo if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return {"cpu": model, "cores": default_threads(), "mujoco": mujoco.__version__,
            "load_1min_before": load_before, "load_1min_after": os.getloadavg()[0]}


PAPER_STEPS = 254 * 4 * 400 * 6000  # the paper's experiment: solutions x bodies x generations x RK4 steps
SWEEP_WORLDS = (64, 254, 1016, 4096, 8192)


def time_runs(engine, controller, params, repeats: int) -> tuple[float, list[float], int]:
    """(seconds of the untimed first run, seconds of each timed run, diverged episodes)."""
    start = time.perf_counter()
    engine.run(controller, params)
    first = time.perf_counter() - start
    walls = []
    for _ in range(repeats):
        start = time.perf_counter()
        results = engine.run(controller, params)
        walls.append(time.perf_counter() - start)
    return first, walls, int(sum(r.diverged.sum() for r in results))


def batch_sweep(robots: list[RobotModel], config: SimulationConfig, worlds: list[int], *, repeats: int = 3,
                seed: int = 0, threads: int | None = None, progress=None) -> list[dict]:
    """Closed-loop steps per second of ``config.backend``'s engine against the batch size (episodes
    per body, DecLoco parameters of ``evaluate --random``), each after one untimed run (which
    compiles Warp's kernels and captures its graphs), with the paper's experiment projected."""
    controller = make_controller("decloco")
    say = progress or (lambda message: None)
    rows = []
    with make_engine(robots, config, threads) as engine:
        for count in worlds:
            say(f"{count} episodes per body on {config.backend}")
            params = random_params(controller, count, seed)
            first, walls, diverged = time_runs(engine, controller, params, repeats)
            rate = count * len(robots) * config.steps / float(np.median(walls))
            rows.append({"worlds_per_body": count, "steps_per_s": rate, "wall_s": walls, "first_run_s": first,
                         "diverged": diverged, "paper_experiment_hours": PAPER_STEPS / rate / 3600})
    return rows


def physics_ladder(body, settings, controller: Controller, params: np.ndarray, *, threads: int,
                   pairs: int = 3, backend: str = "mujoco") -> list[dict]:
    """The same episodes (``params`` from rest on ``body``) under each of ``settings`` (their
    integrator, timestep and control period), timed in interleaved rounds: every round runs each
    setting once, so a burst of load on a shared machine hits all of them. One untimed run of
    each first. Per setting: its physics in words, its physics steps per episode, simulated seconds
    per core-second (episodes x seconds / (the median wall time x threads)), the wall times, the
    episodes that diverged, and ``vs_first``: the median over rounds of the first setting's wall
    time over this one's (the first is the reference, RK4 at 1 ms for the ladder). backend: the
    engine every setting runs on (``warp``: on each setting's ``warp_device``)."""
    from decloco.bodies import build_model

    if pairs < 1:
        raise UserError(f"the ladder needs at least 1 round, got {pairs}")
    params = np.atleast_2d(params)
    engines = [make_engine([build_model(body, **config.model_options())], config, threads, backend=backend)
               for config in settings]
    walls: list[list[float]] = [[] for _ in settings]
    diverged = []
    try:
        for engine in engines:
            diverged.append(int(np.count_nonzero(engine.run(controller, params)[0].diverged)))
        for _ in range(pairs):
            for index, engine in enumerate(engines):
                began = time.perf_counter()
                engine.run(controller, params)
                walls[index].append(time.perf_counter() - began)
    finally:
        for engine in engines:
            engine.close()
    rows = []
    for config, wall, bad in zip(settings, walls, diverged):
        rows.append({
            "physics": config.physics, "control_period_steps": config.control_period, "steps_per_episode": config.steps,
            "simulated_s_per_core_s": len(params) * config.seconds / (float(np.median(wall)) * threads),
            "wall_s": wall, "diverged": bad,
            "vs_first": float(np.median([first / mine for first, mine in zip(walls[0], wall)])),
        })
    return rows


def rk4_like(config: SimulationConfig) -> SimulationConfig:
    """``config`` on the paper's physics: RK4 at 1 ms with MuJoCo's solver and every contact, the
    same control period in seconds (``SimulationConfig.paper_physics``)."""
    return config.paper_physics()
