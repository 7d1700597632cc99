"""Instructions per physics step of the engine and of the open-loop rollout: a noise-free check.

    .venv/bin/python benchmarks/instructions_per_step.py [--workload decloco|sine] [--seconds 1]

Wall-clock timings on a shared 2-core machine swing by tens of percent from one minute to
the next; instruction counts do not. This runs, under valgrind's callgrind, one engine run
and one open-loop ``mujoco.rollout`` replay of the same episodes (as ``decloco bench``
does, on one thread), each with a small and a larger batch, and divides the difference by
the extra physics steps, so Python start-up, imports and model building cancel out.

It measures work, not time: a thread waiting at the end of a control period costs no
instructions, so this cannot see what the engine loses to load imbalance on several threads
(``decloco bench`` can). Needs valgrind; takes a few minutes (callgrind runs ~50x slower).
Prints one JSON document: engine and rollout instructions per step and rollout / engine
(the work ratio, comparable with ``decloco bench``'s steps/s ratio).
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np


def run_member(member: str, episodes: int, seconds: float, workload_name: str, controls_file: Path) -> None:
    """One engine run or one rollout replay on one thread (what callgrind counts)."""
    import mujoco
    from mujoco import rollout

    from decloco.bodies import build_model, standard_body
    from decloco.simulation import Engine, SimulationConfig
    from decloco.benchmark import workload
    from decloco.simulation.engine import CTRL

    robot = build_model(standard_body("spider"))
    config = SimulationConfig(seconds=seconds)
    controller, params = workload(workload_name, episodes)
    if member == "engine":
        with Engine([robot], config=config, threads=1) as engine:
            engine.run(controller, params)
        return
    controls = np.load(controls_file)[:episodes].copy()
    model = robot.model
    start = np.tile(robot.initial_state(), (episodes, 1))
    states = np.empty((episodes, config.steps, start.shape[1]))
    sensordata = np.empty((episodes, config.steps, model.nsensordata))
    with rollout.Rollout(nthread=0) as pool:
        pool.rollout([model] * episodes, [mujoco.MjData(model)], start, controls, control_spec=CTRL,
                     skip_checks=True, nstep=config.steps, initial_warmstart=np.zeros((episodes, model.nv)),
                     state=states, sensordata=sensordata)


def write_controls(episodes: int, seconds: float, workload_name: str, path: Path) -> None:
    """The engine's targets for ``episodes`` episodes, held over each control period (the rollout's controls)."""
    from decloco.bodies import build_model, standard_body
    from decloco.simulation import Engine, SimulationConfig
    from decloco.benchmark import workload

    config = SimulationConfig(seconds=seconds)
    controller, params = workload(workload_name, episodes)
    with Engine([build_model(standard_body("spider"))], config=config, threads=1) as engine:
        targets = engine.run(controller, params)[0].targets
    np.save(path, np.repeat(targets, config.control_period, axis=1)[:, : config.steps])


def instructions(member: str, episodes: int, args: argparse.Namespace, controls_file: Path) -> int:
    command = [
        "valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, __file__,
        "--member", member, "--episodes", str(episodes), "--seconds", str(args.seconds),
        "--workload", args.workload, "--controls", str(controls_file),
    ]
    completed = subprocess.run(command, check=True, capture_output=True, text=True)
    found = re.search(r"Collected : (\d+)", completed.stderr)
    if found is None:
        raise SystemExit(f"no instruction count in valgrind's output:\n{completed.stderr[-2000:]}")
    return int(found.group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workload", default="decloco", choices=("decloco", "sine"))
    parser.add_argument("--seconds", type=float, default=1.0, help="episode length, s")
    parser.add_argument("--small", type=int, default=2, help="episodes in the small batch")
    parser.add_argument("--large", type=int, default=6, help="episodes in the larger batch")
    parser.add_argument("--member", choices=("engine", "rollout"), help=argparse.SUPPRESS)
    parser.add_argument("--episodes", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--controls", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.member is not None:
        run_member(args.member, args.episodes, args.seconds, args.workload, args.controls)
        return
    if shutil.which("valgrind") is None:
        raise SystemExit("needs valgrind (e.g. apt-get install valgrind)")

    with tempfile.TemporaryDirectory() as folder:
        controls_file = Path(folder) / "controls.npy"
        write_controls(args.large, args.seconds, args.workload, controls_file)
        extra_steps = (args.large - args.small) * round(args.seconds * 1000)
        per_step = {
            member: (instructions(member, args.large, args, controls_file)
                     - instructions(member, args.small, args, controls_file)) / extra_steps
            for member in ("engine", "rollout")
        }
    print(json.dumps({
        "workload": args.workload,
        "body": "spider",
        "seconds": args.seconds,
        "episodes": [args.small, args.large],
        "engine_instructions_per_step": per_step["engine"],
        "rollout_instructions_per_step": per_step["rollout"],
        "work_ratio": per_step["rollout"] / per_step["engine"],
    }))


if __name__ == "__main__":
    main()
