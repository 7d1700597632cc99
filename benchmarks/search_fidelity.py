"""Does the cheaper search physics stay stable and rank controllers as RK4 does? (issue 37's
fidelity; benchmarks/RESULTS.md §9.) For each setting of ``search_cost.LADDER``:

- **blow-ups**: ``--solutions`` random DecLoco controllers, one 6 s episode each from rest, on
  every body of ``--bodies`` (default: the 22 standard bodies and generated:100:9): episodes the
  engine flags as diverged (non-finite state or MuJoCo's reset), and runaways (|dx| or |dy| above
  ``RUNAWAY_M``, which no gait of a 6 s episode reaches);
- **rank agreement**: on spider and gecko, the median dx over ``--repeats`` micro-perturbed
  episodes (σ 1e-4) of 32 random controllers and of 32 near-trained ones (models/decloco.json plus
  N(0, 0.02)), under the setting against RK4 at 1 ms (seed 0), beside RK4 against RK4 with
  another perturbation draw (seed 1): Spearman's rank correlation (RESULTS §6's method).

A setting that blows up, or ranks worse than implicitfast at 1 ms does, is out. Prints one JSON
document (and writes it to ``--out`` after every setting)::

    .venv/bin/python benchmarks/search_fidelity.py [--threads 1] [--rungs 1,2] [--repeats 4]
        [--out benchmarks/results/search_fidelity.json]

``--rungs`` picks the ladder's settings by number (RK4, rung 0, is the reference either way:
its blow-ups are counted only when it is named).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from decloco.bodies import body_set, build_model, standard_body
from decloco.controllers import make_controller, random_params
from decloco.reporting.evaluation import evaluate_solutions
from decloco.simulation import make_engine

from search_cost import populations, settings

RUNAWAY_M = 5.0


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    def ranks(values):
        return np.argsort(np.argsort(values))

    return float(np.corrcoef(ranks(a), ranks(b))[0, 1])


def blow_ups(config, bodies, solutions: int, threads: int) -> dict:
    controller = make_controller("decloco")
    params = random_params(controller, solutions, 0)
    diverged = runaway = 0
    worst = []
    for body in bodies:
        with make_engine([build_model(body, **config.model_options())], config, threads) as engine:
            episodes = engine.run(controller, params)[0]
        moved = np.abs(episodes.core_end[:, :2] - np.asarray(episodes.core_start)[..., :2])
        bad = episodes.diverged | ~np.isfinite(moved).all(axis=1)
        far = (moved > RUNAWAY_M).any(axis=1) & ~bad
        diverged += int(bad.sum())
        runaway += int(far.sum())
        if bad.any() or far.any():
            worst.append(body.name)
    return {"episodes": solutions * len(bodies), "diverged": diverged, "runaway": runaway, "bodies_with_either": worst}


_MEDIANS: dict = {}  # (physics, population, body, seed) -> medians: RK4's references are run once


def ranking(config, rk4, repeats: int, threads: int) -> dict:
    out = {}
    for population, (controller, params) in populations(32, 0).items():
        for body_name in ("spider", "gecko"):
            body = [standard_body(body_name)]

            def median_dx(simulation, seed):
                key = (simulation.physics, population, body_name, seed)
                if key not in _MEDIANS:
                    report = evaluate_solutions(controller, params, body, simulation=simulation, repeats=repeats,
                                                perturb=1e-4, seed=seed, threads=threads)
                    _MEDIANS[key] = np.median(report.bodies[body_name].terms["displacement_x"], axis=1)
                return _MEDIANS[key]

            reference = median_dx(rk4, 0)
            out[f"{population}/{body_name}"] = {"vs_rk4": spearman(median_dx(config, 0), reference),
                                                "rk4_vs_rk4": spearman(median_dx(rk4, 1), reference)}
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bodies", default="standard,generated:100:9")
    parser.add_argument("--solutions", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=4)
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--rungs", default="", help="the ladder's rungs by number (search_cost.LADDER; 0: RK4); default all")
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    rk4, ladder = settings(6.0, "0")[0], settings(6.0, args.rungs)
    bodies = body_set(args.bodies)
    document = {"bodies": args.bodies, "solutions": args.solutions, "repeats": args.repeats, "settings": []}
    for config in ladder:
        began = time.perf_counter()
        row = {"physics": config.physics, "blow_ups": blow_ups(config, bodies, args.solutions, args.threads)}
        if config.integrator != "rk4":
            row["ranking"] = ranking(config, rk4, args.repeats, args.threads)
        row["wall_s"] = time.perf_counter() - began
        document["settings"].append(row)
        print(json.dumps(row), flush=True)
        if args.out:
            args.out.write_text(json.dumps(document, indent=1) + "\n")


if __name__ == "__main__":
    main()
