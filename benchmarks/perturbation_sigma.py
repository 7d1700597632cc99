"""Do perturbed medians depend on the perturbation's σ? The shipped models on the six bodies.

For each model in models/ and each of babya, insect, spider, ant, babyb, gecko: the
unperturbed episode's dx, and the median (p10, p90) of dx over --repeats micro-perturbed
episodes at each σ in 1e-6 … 1e-3 rad. If the dynamics amplify any tiny perturbation to the
same spread (chaos), the medians agree across σ and the choice of default does not matter.

    .venv/bin/python benchmarks/perturbation_sigma.py [--repeats 16] [--threads 2] [--out FILE.json]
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

SIGMAS = (1e-6, 1e-5, 1e-4, 1e-3)
MODELS = ("decloco", "scn0", "mlp4")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=16)
    parser.add_argument("--threads", type=int, default=2)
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
        for sigma in SIGMAS:
            report = evaluate_solutions(solution.controller, solution.params[None], bodies,
                                        simulation=solution.simulation, fitness=solution.fitness,
                                        repeats=args.repeats, perturb=sigma, threads=args.threads)
            row[f"{sigma:g}"] = {b.name: [float(report.bodies[b.name].quantile("displacement_x", q)[0])
                                          for q in (0.5, 0.1, 0.9)] for b in bodies}
        results[model] = row
        print(f"{model}:")
        print("  " + "σ".ljust(12) + "".join(b.name.rjust(20) for b in bodies))
        print("  " + "unperturbed".ljust(12) + "".join(f"{row['unperturbed'][b.name]:+20.3f}" for b in bodies))
        for sigma in SIGMAS:
            cells = row[f"{sigma:g}"]
            print("  " + f"{sigma:g}".ljust(12) + "".join(
                f"{cells[b.name][0]:+8.3f} [{cells[b.name][1]:+.2f},{cells[b.name][2]:+.2f}]".rjust(20) for b in bodies))
    document = {"repeats": args.repeats, "sigmas": list(SIGMAS), "seconds": time.perf_counter() - started,
                "results": results}
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(document, indent=1) + "\n")
    print(f"wrote {args.out} ({document['seconds']:.0f} s)")


if __name__ == "__main__":
    main()
