"""Is implicitfast a faster RK4, or other physics? Rank agreement of perturbed medians.

32 random DecLoco controllers (evaluate --random 32) on spider and gecko: the median dx over
--repeats micro-perturbed episodes with RK4 at 1 ms (two independent draws: seeds 0 and 1,
the yardstick), and with implicitfast at 1 ms (seed 0). Prints Spearman's rank correlation of
RK4 vs RK4 and of RK4 vs implicitfast per body, and the wall time of each, side by side.

    .venv/bin/python benchmarks/integrator_ranking.py [--solutions 32] [--repeats 6] [--threads 2]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from decloco.bodies import standard_body
from decloco.controllers import make_controller, random_params
from decloco.reporting.evaluation import evaluate_solutions
from decloco.simulation import SimulationConfig


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    ranks = lambda values: np.argsort(np.argsort(values))
    return float(np.corrcoef(ranks(a), ranks(b))[0, 1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--solutions", type=int, default=32)
    parser.add_argument("--repeats", type=int, default=6)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/integrator_ranking.json"))
    args = parser.parse_args()
    controller = make_controller("decloco")
    params = random_params(controller, args.solutions, 0)
    bodies = [standard_body("spider"), standard_body("gecko")]
    medians, seconds = {}, {}
    for label, integrator, seed in (("rk4 seed 0", "rk4", 0), ("rk4 seed 1", "rk4", 1),
                                    ("implicitfast seed 0", "implicitfast", 0)):
        began = time.perf_counter()
        report = evaluate_solutions(controller, params, bodies, simulation=SimulationConfig(integrator=integrator),
                                    repeats=args.repeats, perturb=1e-4, seed=seed, threads=args.threads)
        seconds[label] = time.perf_counter() - began
        medians[label] = {b.name: report.bodies[b.name].median("displacement_x") for b in bodies}
    result = {"solutions": args.solutions, "repeats": args.repeats, "seconds": seconds, "spearman": {}}
    for body in ("spider", "gecko"):
        result["spearman"][body] = {
            "rk4 vs rk4": spearman(medians["rk4 seed 0"][body], medians["rk4 seed 1"][body]),
            "rk4 vs implicitfast": spearman(medians["rk4 seed 0"][body], medians["implicitfast seed 0"][body]),
        }
    print(json.dumps(result, indent=1))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1) + "\n")


if __name__ == "__main__":
    main()
