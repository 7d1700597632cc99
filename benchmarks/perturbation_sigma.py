"""Do perturbed medians depend on the perturbation's σ? The shipped models on the six bodies.

For each model in models/ and each of babya, insect, spider, ant, babyb, gecko: the
unperturbed episode's dx, and the median (p10, p90) of dx over --repeats micro-perturbed
episodes at each σ in 1e-6 … 1e-3 rad (draws of seed 0), and at σ = 1e-4 with the draws of
--seeds more seeds: the yardstick. If the dynamics amplify any tiny perturbation to the same
spread (chaos), the medians differ across σ no more than across seeds at one σ, and the choice
of default does not matter.

    .venv/bin/python benchmarks/perturbation_sigma.py [--repeats 16] [--seeds 3] [--threads 2] [--out FILE.json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from decloco.bodies import TEST_BODIES, TRAIN_BODIES, standard_body
from decloco.reporting.evaluation import evaluate_solutions
from decloco.reporting.runs import load_solution

SIGMAS = (1e-6, 1e-5, 1e-4, 1e-3)  # seed 0; 1e-4 also with further seeds
MODELS = ("decloco", "scn0", "mlp4")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=16)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--seeds", type=int, default=3, help="extra seeds of draws at σ 1e-4 (1, 2, ...)")
    parser.add_argument("--models", default="models")
    parser.add_argument("--out", type=Path, default=Path("benchmarks/results/perturbation_sigma.json"))
    args = parser.parse_args()
    bodies = [standard_body(name) for name in (*TRAIN_BODIES, *TEST_BODIES)]
    results, started = {}, time.perf_counter()
    for model in MODELS:
        solution = load_solution(Path(args.models) / f"{model}.json")
        row = {}
        plain = evaluate_solutions(solution.controller, solution.params[None], bodies, simulation=solution.simulation,
                                   fitness=solution.fitness, threads=args.threads)
        row["unperturbed"] = {b.name: float(plain.bodies[b.name].mean("displacement_x")[0]) for b in bodies}
        columns = [(f"{sigma:g}", sigma, 0) for sigma in SIGMAS]
        columns += [(f"1e-04 seed {seed}", 1e-4, seed) for seed in range(1, args.seeds + 1)]
        for label, sigma, seed in columns:
            report = evaluate_solutions(solution.controller, solution.params[None], bodies,
                                        simulation=solution.simulation, fitness=solution.fitness,
                                        repeats=args.repeats, perturb=sigma, seed=seed, threads=args.threads)
            row[label] = {b.name: [float(report.bodies[b.name].quantile("displacement_x", q)[0])
                                   for q in (0.5, 0.1, 0.9)] for b in bodies}
        results[model] = row
        print(f"{model}:")
        print("  " + "σ".ljust(12) + "".join(b.name.rjust(20) for b in bodies))
        across_sigma = np.mean([np.ptp([row[f"{s:g}"][b.name][0] for s in SIGMAS]) for b in bodies])
        across_seeds = np.mean([np.ptp([row[label][b.name][0] for label, sigma, _ in columns if sigma == 1e-4])
                                for b in bodies])
        row["range_of_medians"] = {"across_sigma": float(across_sigma), "across_seeds_at_1e-4": float(across_seeds)}
        print("  " + "unperturbed".ljust(12) + "".join(f"{row['unperturbed'][b.name]:+20.3f}" for b in bodies))
        for label, _, _ in columns:
            cells = row[label]
            print("  " + label.ljust(12) + "".join(
                f"{cells[b.name][0]:+8.3f} [{cells[b.name][1]:+.2f},{cells[b.name][2]:+.2f}]".rjust(20) for b in bodies))
        print(f"  range of the medians, mean over bodies: across the 4 σ {across_sigma:.3f} m, "
              f"across 4 seeds of draws at σ 1e-4 {across_seeds:.3f} m")
    document = {"repeats": args.repeats, "sigmas": list(SIGMAS), "seconds": time.perf_counter() - started,
                "results": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(document, indent=1) + "\n")
    print(f"wrote {args.out} ({document['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
