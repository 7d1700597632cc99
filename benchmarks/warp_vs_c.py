"""The C engine and the MuJoCo Warp engine side by side (benchmarks/RESULTS.md, section 4).

Perturbed episodes are those of ``decloco evaluate --noise SIGMA --seed S`` (a random
initial yaw and N(0, σ) noise on every joint target, the same on both backends), or with
``--perturb SIGMA`` the micro-perturbed episodes of ``decloco evaluate --perturb SIGMA --seed S``
(docs/measurement.md: N(0, σ) on every target, no yaw). Contacts
are chaotic: a float32 difference grows until single episodes no longer agree, so what
should match over 6 s is distributions and rankings. Three measures:

- ``path``: one params file on one body. The deterministic episode (rest start, no
  noise): how far the core's path on Warp drifts from the C engine's, and each one's
  forward displacement dx; then ``--repeats`` perturbed episodes: dx quartiles on each and
  the rank correlation of the pairs. Yardstick: the C engine from the same states rounded
  to float32, a change the size of Warp's rounding.
- ``models``: each params file on each body, ``--repeats`` perturbed episodes: the median
  and quartiles of dx on both backends side by side.
- ``random``: ``--solutions`` random DecLoco solutions (those of ``decloco evaluate
  --random``) on one body, one noisy episode each (with ``--perturb``: the mean fitness and
  median dx over ``--repeats`` micro-perturbed episodes each): the rank correlation between
  the backends, against the C engine's own between two seeds.

Prints one JSON document (and writes it to ``--out``)::

    .venv/bin/python benchmarks/warp_vs_c.py path models/decloco.json --body spider --device cpu
    .venv/bin/python benchmarks/warp_vs_c.py models models/*.json --bodies babya,insect,spider,ant,babyb,gecko
    .venv/bin/python benchmarks/warp_vs_c.py random --body spider --solutions 64
    .venv/bin/python benchmarks/warp_vs_c.py models models/*.json --perturb 1e-4 --repeats 16 --device cuda
    .venv/bin/python benchmarks/warp_vs_c.py random --body gecko --perturb 1e-4 --repeats 6 --device cuda
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from decloco.bodies import build_model, standard_body
from decloco.controllers import make_controller
from decloco.controllers.params_file import read_params
from decloco.fitness import episode_terms
from decloco.controllers import random_params
from decloco.reporting.evaluation import _noise_inputs
from decloco.simulation import Engine, SimulationConfig, WarpEngine
from decloco.simulation.perturbation import episode_perturbations

MARKS_S = (0.017, 0.1, 0.5, 1.0, 2.0, 4.0, 6.0)  # when to report the distance between the paths


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Rank correlation (no ties expected among float displacements)."""
    return round(float(np.corrcoef(np.argsort(np.argsort(a)), np.argsort(np.argsort(b)))[0, 1]), 3)


def quartiles(values: np.ndarray) -> list[float]:
    return [round(float(q), 4) for q in np.percentile(values, [25, 50, 75])]


def perturbed_inputs(robot, config, repeats: int, solutions: int, args, seed: int):
    """(initial states, target noise) of ``solutions`` × ``repeats`` episodes: ``--noise``'s
    yaw and noise, or with ``--perturb`` the micro-perturbation (rest starts)."""
    if args.perturb is None:
        return _noise_inputs(robot, config, repeats, solutions, args.noise, seed)
    noise = episode_perturbations(robot.body.name, robot.num_hinges, config.num_controls, args.perturb, (seed,),
                                  repeats, solutions)
    return np.repeat(robot.initial_state()[None], repeats * solutions, axis=0), noise


def run_both(robot, config, controller, params, options, device, *, c_options=None):
    """{backend: BodyEpisodes} and {backend: wall s} for the C engine and Warp (and the C
    engine once more with ``c_options``, as "c_other", when given)."""
    runs = [("c", lambda: Engine([robot], config=config), options)]
    if c_options is not None:
        runs.append(("c_other", lambda: Engine([robot], config=config), c_options))
    runs.append(("warp", lambda: WarpEngine([robot], config=config, device=device), options))
    results, walls = {}, {}
    for name, make, run_options in runs:
        start = time.perf_counter()
        with make() as engine:
            (results[name],) = engine.run(controller, params, **run_options)
        walls[name] = round(time.perf_counter() - start, 1)
    return results, walls


def path(args, config) -> dict:
    controller, params, _ = read_params(args.params[0])
    robot = build_model(standard_body(args.body))
    states, noise = perturbed_inputs(robot, config, args.repeats, 1, args, args.seed)
    # Row 0: the deterministic episode; rows 1..repeats: the perturbed ones.
    states = np.concatenate([robot.initial_state()[None], states])
    noise = np.concatenate([np.zeros_like(noise[:1]), noise])
    tiled = np.repeat(np.atleast_2d(params), 1 + args.repeats, axis=0)
    options = {"initial_states": [states], "target_noise": [noise], "record_states": True}
    rounded = {**options, "initial_states": [states.astype(np.float32).astype(np.float64)]}
    results, walls = run_both(robot, config, controller, tiled, options, args.device, c_options=rounded)
    c = results["c"]
    period_s = config.control_period * 1e-3
    report = {"params": args.params[0].name, "body": args.body, "wall_s": walls,
              "c": {"dx_deterministic": round(float(c.displacement_x[0]), 4),
                    "dx_perturbed_quartiles": quartiles(c.displacement_x[1:]),
                    "dx_perturbed": c.displacement_x[1:].round(4).tolist()}}
    for name, label in (("c_other", "c_float32_start"), ("warp", "warp")):
        other = results[name]
        gap = np.linalg.norm(c.states[0, :, 1:4] - other.states[0, :, 1:4], axis=1)
        report[label] = {
            "dx_deterministic": round(float(other.displacement_x[0]), 4),
            "core_gap_to_c_m_at_s": {f"{s:g}": float(f"{gap[min(round(s / period_s), len(gap) - 1)]:.3g}")
                                     for s in MARKS_S if s <= args.seconds},
            "dx_perturbed_quartiles": quartiles(other.displacement_x[1:]),
            "spearman_with_c": spearman(c.displacement_x[1:], other.displacement_x[1:]),
            "diverged": int(other.diverged.sum()),
            "dx_perturbed": other.displacement_x[1:].round(4).tolist(),
        }
    return report


def models(args, config) -> dict:
    rows = []
    for params_path in args.params:
        controller, params, _ = read_params(params_path)
        for body in args.bodies.split(","):
            robot = build_model(standard_body(body))
            states, noise = perturbed_inputs(robot, config, args.repeats, 1, args, args.seed)
            tiled = np.repeat(np.atleast_2d(params), args.repeats, axis=0)
            options = {"initial_states": [states], "target_noise": [noise]}
            results, walls = run_both(robot, config, controller, tiled, options, args.device)
            row = {"params": params_path.name, "body": body, "wall_s": walls}
            for name, episodes in results.items():
                row[f"dx_quartiles_{name}"] = quartiles(episodes.displacement_x)
                row[f"diverged_{name}"] = int(episodes.diverged.sum())
            rows.append(row)
            print(json.dumps(row), flush=True)
    return {"rows": rows}


def random(args, config) -> dict:
    controller = make_controller("decloco")
    params = random_params(controller, args.solutions, args.seed)
    robot = build_model(standard_body(args.body))
    repeats = 1 if args.perturb is None else args.repeats

    def perturbed(seed):
        states, noise = perturbed_inputs(robot, config, repeats, args.solutions, args, seed)
        return {"initial_states": [states], "target_noise": [noise]}

    tiled = np.repeat(params, repeats, axis=0)
    results, walls = run_both(robot, config, controller, tiled, perturbed(args.seed), args.device,
                              c_options=perturbed(args.seed + 1))
    fitness, dx = {}, {}
    for name, e in results.items():  # per solution: the mean fitness and median dx over its episodes
        fitness[name] = episode_terms(e.targets, e.displacement_x, e.diverged)["fitness"].reshape(-1, repeats).mean(1)
        dx[name] = np.median(e.displacement_x.reshape(-1, repeats), axis=1)
    return {"body": args.body, "solutions": args.solutions, "episodes_per_solution": repeats, "wall_s": walls,
            "spearman_fitness_c_warp": spearman(fitness["c"], fitness["warp"]),
            "spearman_fitness_c_seed_vs_c_next_seed": spearman(fitness["c"], fitness["c_other"]),
            "spearman_dx_c_warp": spearman(dx["c"], dx["warp"]),
            "spearman_dx_c_seed_vs_c_next_seed": spearman(dx["c"], dx["c_other"]),
            "diverged": {name: int(e.diverged.sum()) for name, e in results.items()},
            "median_dx": {name: round(float(np.median(values)), 4) for name, values in dx.items()}}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("measure", choices=("path", "models", "random"))
    parser.add_argument("params", type=Path, nargs="*", help="params files (path: one; models: any)")
    parser.add_argument("--body", default="spider", help="path, random: the body")
    parser.add_argument("--bodies", default="babya,insect,spider,ant,babyb,gecko", help="models: the bodies")
    parser.add_argument("--device", choices=("cuda", "cpu"), default="cpu")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--repeats", type=int, default=15, help="path, models: perturbed episodes")
    parser.add_argument("--solutions", type=int, default=64, help="random: solutions")
    parser.add_argument("--noise", type=float, default=0.1, help="yaw + target noise σ (without --perturb)")
    parser.add_argument("--perturb", type=float, help="micro-perturbation σ instead of --noise (e.g. 1e-4)")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args()
    if args.measure != "random" and not args.params:
        parser.error(f"{args.measure} needs params files")

    config = SimulationConfig(seconds=args.seconds)
    report = {"measure": args.measure, "device": args.device, "seconds": args.seconds,
              "noise": None if args.perturb is not None else args.noise, "perturb": args.perturb, "seed": args.seed, "repeats": args.repeats,
              **{"path": path, "models": models, "random": random}[args.measure](args, config)}
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
