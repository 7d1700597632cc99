"""Does a long run stay flat? Resident memory (RSS) of a training process over many generations,
and of the Warp engine over many runs (benchmarks/RESULTS.md, "Memory over long runs").

    .venv/bin/python benchmarks/memory_growth.py training [--generations 300] [--out FILE.json]
    .venv/bin/python benchmarks/memory_growth.py warp [--runs 200] [--out FILE.json]

training: the smoke preset (8 solutions, spider and gecko, perturbed episodes, cut to 0.2 s) with SNES,
checkpointing every generation into a temporary run directory, RSS read after every generation.
warp: one WarpEngine on Warp's CPU device, the same 3-control-period batch of 4 DecLoco episodes
on spider run again and again, RSS after every run. Growth is the least-squares slope over the
second half of the samples (after start-up, caches and the first captured graphs), in kB per
generation or per run; the first half's slope and the whole series are written too.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np


def rss_kb() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def slope(values: list[int]) -> float:
    x = np.arange(len(values), dtype=np.float64)
    return float(np.polyfit(x, np.asarray(values, dtype=np.float64), 1)[0]) if len(values) > 1 else float("nan")


def summary(samples: list[int], unit: str) -> dict:
    half = len(samples) // 2
    return {"samples": samples, "unit": unit, "first_kb": samples[0], "last_kb": samples[-1],
            "growth_kb_per_step_second_half": slope(samples[half:]),
            "growth_kb_per_step_first_half": slope(samples[:half])}


def training(generations: int) -> dict:
    from decloco.evolution import load_config
    from decloco.evolution.records import Observer
    from decloco.evolution.runner import train

    samples: list[int] = []

    class Memory(Observer):
        def generation(self, stats) -> None:
            samples.append(rss_kb())

    config = load_config(preset="smoke", overrides={"run": {"generations": generations, "threads": 1,
                                                             "center_every": 10},
                                                     "simulation": {"seconds": 0.2},
                                                     "optimizer": {"algorithm": "snes"}})
    started = time.perf_counter()
    with tempfile.TemporaryDirectory() as folder:
        train(config, Path(folder) / "run", observers=(Memory(),))
    return {"what": "training, smoke preset (0.2 s episodes) with SNES, checkpoint every generation",
            "generations": generations,
            "wall_s": time.perf_counter() - started, **summary(samples, "generation")}


def warp(runs: int) -> dict:
    from decloco.bodies import build_model, standard_body
    from decloco.controllers import make_controller, random_params
    from decloco.simulation import SimulationConfig, WarpEngine

    controller = make_controller("decloco")
    params = random_params(controller, 4, 0)
    samples: list[int] = []
    started = time.perf_counter()
    with WarpEngine([build_model(standard_body("spider"))], config=SimulationConfig(seconds=0.051),
                    device="cpu") as engine:
        for _ in range(runs):
            engine.run(controller, params)
            samples.append(rss_kb())
    return {"what": "WarpEngine on Warp's CPU device, 4 DecLoco episodes of 3 control periods on spider",
            "runs": runs, "wall_s": time.perf_counter() - started, **summary(samples, "run")}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("what", choices=("training", "warp"))
    parser.add_argument("--generations", type=int, default=300)
    parser.add_argument("--runs", type=int, default=200)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    result = training(args.generations) if args.what == "training" else warp(args.runs)
    text = json.dumps(result)
    if args.out:
        args.out.write_text(text + "\n")
    print({key: value for key, value in result.items() if key != "samples"})


if __name__ == "__main__":
    main()
