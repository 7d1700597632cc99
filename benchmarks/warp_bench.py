"""Physics steps per second of the MuJoCo Warp engine against batch size, and what that
makes of the paper's experiment (254 solutions x 4 bodies x 400 generations x 6000 RK4
steps = 2.44e9 steps).

Workload: ``WarpEngine.run`` closed loop, DecLoco parameter vectors uniform in (-1, 1)
(those of ``decloco evaluate --random``: they flail, with many floor contacts), from rest.
For each batch size one untimed run first (it compiles Warp's kernels and, on a GPU,
captures the CUDA graphs), then ``--repeats`` timed runs; the median counts. Steps per
second count physics steps of every world: worlds x bodies x steps / wall seconds, the
episode's host transfers and the fitness inputs included. ``--c-engine`` times the C
engine on the same bodies, for one batch size, with all the machine's cores. Prints one
JSON document (and writes it to ``--out``)::

    .venv/bin/python benchmarks/warp_bench.py --device cuda                       # GPU
    .venv/bin/python benchmarks/warp_bench.py --device cpu --batches 4,8 --seconds 0.1
"""

from __future__ import annotations

import argparse
import json
import platform
import statistics
from importlib import metadata
from pathlib import Path

from decloco.benchmark import PAPER_STEPS, time_runs
from decloco.bodies import build_model, standard_body
from decloco.controllers import make_controller
from decloco.errors import UserError
from decloco.controllers import random_params
from decloco.simulation import Engine, SimulationConfig, WarpEngine, default_threads



def device_name(device: str) -> str:
    """The GPU's name, or the CPU model for Warp's CPU device."""
    import warp

    warp.init()
    if device == "cuda":
        return warp.get_device("cuda:0").name
    for line in Path("/proc/cpuinfo").read_text().splitlines() if Path("/proc/cpuinfo").exists() else []:
        if line.startswith("model name"):
            return line.split(":", 1)[1].strip()
    return platform.processor() or "cpu"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--device", choices=("cuda", "cpu"), default="cuda")
    parser.add_argument("--bodies", default="spider", help="comma-separated; each body's worlds run in turn")
    parser.add_argument("--batches", default="64,254,1016,4096,8192", help="worlds per body, comma-separated")
    parser.add_argument("--seconds", type=float, default=1.0, help="simulated seconds per episode")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--c-engine", type=int, default=0, metavar="WORLDS",
                        help="also time the C engine at this batch size (0: not)")
    parser.add_argument("--nondeterministic", action="store_true",
                        help="let the GPU skip sorting contacts and ordering atomics (not bitwise repeatable)")
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args()

    names = args.bodies.split(",")
    robots = [build_model(standard_body(name)) for name in names]
    config = SimulationConfig(seconds=args.seconds)
    controller = make_controller("decloco")
    try:
        engine = WarpEngine(robots, config=config, device=args.device, deterministic=not args.nondeterministic)
    except UserError as error:
        raise SystemExit(f"error: {error}") from None
    report = {
        "device": args.device,
        "device_name": device_name(args.device),
        "versions": {p: metadata.version(p) for p in ("mujoco", "mujoco-warp", "warp-lang", "torch")},
        "bodies": names,
        "deterministic": not args.nondeterministic,
        "seconds": args.seconds,
        "steps_per_episode": config.steps,
        "paper_steps": PAPER_STEPS,
        "warp": [],
    }
    with engine:
        for worlds in (int(b) for b in args.batches.split(",")):
            params = random_params(controller, worlds, args.seed)
            first, walls, diverged = time_runs(engine, controller, params, args.repeats)
            steps = worlds * len(robots) * config.steps
            rate = steps / statistics.median(walls)
            report["warp"].append({
                "worlds_per_body": worlds, "steps_per_s": round(rate), "wall_s": [round(w, 3) for w in walls],
                "first_run_s": round(first, 2), "diverged": diverged,
                "paper_experiment_hours": round(PAPER_STEPS / rate / 3600, 2),
            })
            print(json.dumps(report["warp"][-1]), flush=True)
    if args.c_engine:
        threads = default_threads()
        params = random_params(controller, args.c_engine, args.seed)
        with Engine(robots, config=config, threads=threads) as engine:
            _, walls, diverged = time_runs(engine, controller, params, args.repeats)
        rate = args.c_engine * len(robots) * config.steps / statistics.median(walls)
        report["c_engine"] = {
            "worlds_per_body": args.c_engine, "threads": threads, "steps_per_s": round(rate),
            "wall_s": [round(w, 3) for w in walls], "diverged": diverged,
            "paper_experiment_hours": round(PAPER_STEPS / rate / 3600, 2),
        }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
