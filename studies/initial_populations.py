"""How far do PGPE's first solutions move? Samples a generation-0 population per initial-centre scheme.

    .venv/bin/python studies/initial_populations.py [--solutions 16] [--bodies babya,insect,spider,ant]

For each scheme and two sampling spreads (the paper's radius 2.5, i.e. σ = 2.5/√84 ≈ 0.27
per parameter, and σ/2.5), draws a centre, samples solutions around it as PGPE's first
generation would, runs them for 6 s on each body and prints the median and best |dx|, the
best forward dx and the median movement term M. Schemes: ``paper`` (centre uniform in
(−1, 1)), ``zero`` (centre 0), ``slow`` (linear part 0, amplitudes in ±0.2, frequencies
0.05–0.32 rad per control step ≈ 0.5–3 Hz, any phase). Seeded: the same output every time.
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from decloco.bodies import build_model, resolve_body
from decloco.controllers import make_controller
from decloco.fitness import FitnessConfig, evaluate
from decloco.simulation import SimulationConfig, make_engine


def centre(scheme: str, controller, rng: np.random.Generator) -> np.ndarray:
    d, s = controller.input_size, controller.sinusoids
    x = np.zeros(controller.num_params)
    if scheme == "paper":
        return rng.uniform(-1, 1, controller.num_params)
    if scheme == "slow":
        x[d + 1:d + 1 + s] = rng.uniform(-0.2, 0.2, s)
        x[d + 1 + s:d + 1 + 2 * s] = rng.uniform(0.05, 0.32, s)
        x[d + 1 + 2 * s:] = rng.uniform(-np.pi, np.pi, s)
    return x


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--solutions", type=int, default=16)
    parser.add_argument("--bodies", default="babya,insect,spider,ant")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    controller = make_controller("decloco")
    bodies = args.bodies.split(",")
    rng = np.random.default_rng(0)
    sigma = 2.5 / np.sqrt(controller.num_params)
    robots = [build_model(resolve_body(name)) for name in bodies]
    with make_engine(robots, SimulationConfig(), args.threads) as engine:
        for scheme in ("paper", "zero", "slow"):
            for spread in (sigma, sigma / 2.5):
                population = centre(scheme, controller, rng) + rng.normal(0, spread, (args.solutions, controller.num_params))
                evaluation = evaluate(engine, controller, population, FitnessConfig())
                row = {"scheme": scheme, "sigma": round(float(spread), 3)}
                for name in bodies:
                    dx, movement = evaluation.bodies[name]["displacement_x"], evaluation.bodies[name]["movement"]
                    row[name] = {"median_abs_dx": round(float(np.median(np.abs(dx))), 2),
                                 "max_abs_dx": round(float(np.abs(dx).max()), 2),
                                 "max_forward_dx": round(float(dx.max()), 2),
                                 "median_movement": round(float(np.median(movement)), 1)}
                print(json.dumps(row), flush=True)


if __name__ == "__main__":
    main()
