"""Time Revolve2 1.2.4's ``simulate_scenes`` on spider episodes (the baseline we compare against).

Standalone: run it with the throwaway Revolve2 venv's python, never import it from
decloco or its tests (Revolve2 pins numpy<2 and mujoco<3)::

    benchmarks/make_revolve2_venv.sh            # venv at ${TMPDIR:-/tmp}/revolve2-1.2.4-venv
    ${TMPDIR:-/tmp}/revolve2-1.2.4-venv/bin/python benchmarks/revolve2_simulate_scenes.py --episodes 64 --threads 2

What is timed: one ``simulate_scenes`` call on a batch of N scenes, each one flat
terrain + one spider (``revolve2.standards.modular_robots_v1.spider_v1``), headless,
RK4, timestep 0.001 s, 6 s, control at 60 Hz, sampling at 60 Hz (Revolve2 samples the
initial state, every sample period, and the final state). Building the scenes and the
MuJoCo models is inside the timing, as it is for any Revolve2 user (each worker compiles
its scene's model via URDF and dm_control).

Parallelism: Revolve2's knob is ``LocalSimulator(num_simulators=N)``, a
``concurrent.futures.ProcessPoolExecutor`` with N worker *processes*, one scene per task;
``--threads`` sets it (1 = all scenes in this process).

Controller: a brain that sets every active hinge to A·sin(2π f t + φ_j), t advanced by the
``dt`` Revolve2 passes (1/60 s), φ_j = 2π j / n with j the hinge's index in decloco's
canonical order (depth-first from the core, children by attachment index: core front, right,
back, left; brick front, right, left), so that each physical hinge gets the same phase as
under ``decloco bench --workload sine``; Revolve2 clips targets to the hinge range. (Revolve2's
own ``find_modules_of_type`` lists the spider's legs left, right, front, back.)

``--dump-model FILE.xml`` writes the MuJoCo model Revolve2 compiles for one such scene
(``mj_saveLastXML``) and exits without timing: ``benchmarks/step_cost.py`` steps it.

``--contacts`` adds, after the timing, one untimed in-process episode that counts MuJoCo's
contacts (``data.ncon``) before every ``mj_step``: the mean is ``mean_contacts``.

physics_steps_per_s = episodes × 6000 / seconds (Revolve2 takes 6000 mj_step calls for a
6 s episode at dt 0.001).

Prints one JSON document: {"episodes", "seconds", "physics_steps_per_s", "threads", ...}.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time

from revolve2.modular_robot import ModularRobot, ModularRobotControlInterface
from revolve2.modular_robot.body.base import ActiveHinge
from revolve2.modular_robot.brain import Brain, BrainInstance
from revolve2.modular_robot.sensor_state import ModularRobotSensorState
from revolve2.modular_robot_simulation import ModularRobotScene, simulate_scenes
from revolve2.simulation.simulator import BatchParameters
from revolve2.simulators.mujoco_simulator import LocalSimulator
from revolve2.standards import modular_robots_v1, terrains

SIMULATION_TIME_S = 6
TIMESTEP_S = 0.001
CONTROL_HZ = 60.0
SAMPLING_HZ = 60.0


class _SineBrainInstance(BrainInstance):
    def __init__(self, hinges: list[ActiveHinge], amplitude: float, frequency_hz: float) -> None:
        self._hinges = hinges
        self._amplitude = amplitude
        self._omega = 2.0 * math.pi * frequency_hz
        self._phases = [2.0 * math.pi * i / max(len(hinges), 1) for i in range(len(hinges))]
        self._t = 0.0

    def control(
        self,
        dt: float,
        sensor_state: ModularRobotSensorState,
        control_interface: ModularRobotControlInterface,
    ) -> None:
        self._t += dt
        for hinge, phase in zip(self._hinges, self._phases):
            control_interface.set_active_hinge_target(
                hinge, self._amplitude * math.sin(self._omega * self._t + phase)
            )


def canonical_hinges(body) -> list[ActiveHinge]:
    """The active hinges of ``body`` in decloco's canonical order (children by attachment index)."""
    hinges: list[ActiveHinge] = []

    def visit(module) -> None:
        if isinstance(module, ActiveHinge):
            hinges.append(module)
        for index in sorted(module.children):
            visit(module.children[index])

    visit(body.core)
    return hinges


class SineBrain(Brain):
    """Open-loop sinusoidal targets, one phase per hinge (stateless factory, as Revolve2 wants)."""

    def __init__(self, hinges: list[ActiveHinge], amplitude: float, frequency_hz: float) -> None:
        self._hinges = hinges
        self._amplitude = amplitude
        self._frequency_hz = frequency_hz

    def make_instance(self) -> BrainInstance:
        return _SineBrainInstance(self._hinges, self._amplitude, self._frequency_hz)


def make_scene(amplitude: float, frequency_hz: float) -> ModularRobotScene:
    body = modular_robots_v1.spider_v1()
    hinges = canonical_hinges(body)
    assert len(hinges) == len(body.find_modules_of_type(ActiveHinge))
    scene = ModularRobotScene(terrain=terrains.flat())
    scene.add_robot(ModularRobot(body, SineBrain(hinges, amplitude, frequency_hz)))
    return scene


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=64, help="spider episodes in the batch")
    parser.add_argument(
        "--threads", type=int, default=2,
        help="LocalSimulator(num_simulators=...): worker processes (Revolve2 uses processes, not threads)",
    )
    parser.add_argument("--amplitude", type=float, default=0.8, help="sine amplitude, rad")
    parser.add_argument("--frequency", type=float, default=1.0, help="sine frequency, Hz")
    parser.add_argument("--seconds", type=float, default=SIMULATION_TIME_S, help="episode length, s")
    parser.add_argument("--contacts", action="store_true", help="also count contacts in one untimed episode")
    parser.add_argument("--dump-model", metavar="FILE.xml", help="write one scene's compiled model and exit")
    args = parser.parse_args()
    if args.dump_model:
        dump_model(args)
        return

    import mujoco  # the venv's mujoco (2.3.7 with Revolve2 1.2.4)
    from importlib.metadata import version

    simulator = LocalSimulator(headless=True, num_simulators=args.threads)
    batch_parameters = BatchParameters(
        simulation_time=args.seconds,
        sampling_frequency=SAMPLING_HZ,
        simulation_timestep=TIMESTEP_S,
        control_frequency=CONTROL_HZ,
    )

    start = time.perf_counter()
    scenes = [make_scene(args.amplitude, args.frequency) for _ in range(args.episodes)]
    results = simulate_scenes(simulator=simulator, batch_parameters=batch_parameters, scenes=scenes)
    seconds = time.perf_counter() - start

    assert len(results) == args.episodes
    steps_per_episode = round(args.seconds / TIMESTEP_S)
    extra = {"mean_contacts": mean_contacts(batch_parameters, args)} if args.contacts else {}
    print(json.dumps({
        "episodes": args.episodes,
        "seconds": seconds,
        "physics_steps_per_s": args.episodes * steps_per_episode / seconds,
        "threads": args.threads,
        "parallelism": "LocalSimulator(num_simulators=threads): ProcessPoolExecutor worker processes",
        "body": "spider_v1",
        "simulation_time_s": args.seconds,
        "timestep_s": TIMESTEP_S,
        "control_hz": CONTROL_HZ,
        "sampling_hz": SAMPLING_HZ,
        "samples_per_episode": len(results[0]),
        "revolve2": version("revolve2-modular-robot-simulation"),
        "mujoco": mujoco.__version__,
        "cpu_count": os.cpu_count(),
        "python": platform.python_version(),
        **extra,
    }))


def dump_model(args: argparse.Namespace) -> None:
    """Write the MJCF of the model Revolve2 builds for one scene (what its workers step)."""
    import mujoco
    from revolve2.modular_robot_simulation._to_batch import to_batch
    from revolve2.simulators.mujoco_simulator._scene_to_model import scene_to_model

    batch_parameters = BatchParameters(simulation_time=args.seconds, sampling_frequency=SAMPLING_HZ,
                                       simulation_timestep=TIMESTEP_S, control_frequency=CONTROL_HZ)
    batch, _ = to_batch([make_scene(args.amplitude, args.frequency)], batch_parameters, True)
    model, _ = scene_to_model(batch.scenes[0], TIMESTEP_S, cast_shadows=False, fast_sim=True)
    mujoco.mj_saveLastXML(args.dump_model, model)


def mean_contacts(batch_parameters: BatchParameters, args: argparse.Namespace) -> float:
    """Mean ``data.ncon`` before each ``mj_step`` of one in-process episode (Revolve2 calls
    ``mujoco.mj_step`` through the module, so wrapping it there sees every step)."""
    import mujoco

    counts: list[int] = []
    step = mujoco.mj_step

    def counting_step(model, data, *rest):
        counts.append(data.ncon)
        step(model, data, *rest)

    mujoco.mj_step = counting_step
    try:
        simulate_scenes(
            simulator=LocalSimulator(headless=True, num_simulators=1),
            batch_parameters=batch_parameters,
            scenes=[make_scene(args.amplitude, args.frequency)],
        )
    finally:
        mujoco.mj_step = step
    return sum(counts) / len(counts)


if __name__ == "__main__":
    main()
