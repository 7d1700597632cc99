"""The C engine and the MuJoCo Warp engine side by side on one shipped controller and body.

Two measures (benchmarks/RESULTS.md, "MuJoCo Warp"):

- the deterministic episode (rest start, no noise): how far apart the core's path on the
  two backends drifts over the episode, and each one's forward displacement dx;
- ``--repeats`` perturbed episodes, those of ``decloco evaluate --noise SIGMA --seed S``
  (a random initial yaw and N(0, σ) noise on every joint target, the same on both
  backends): the distribution of dx on each, and the rank correlation of the pairs.

The yardstick for both is the C engine against itself started from the same states rounded
to float32 (a change the size of Warp's rounding): how far chaos alone carries episodes apart.

Contacts are chaotic: a float32 difference grows until single episodes no longer agree,
so what should match over 6 s is the distribution. Warp's CPU device is slow (about 100 x
the C engine's time); 16 episodes of 6 s take minutes there::

    .venv/bin/python benchmarks/warp_vs_c.py models/decloco.json --body spider --device cpu
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from decloco.bodies import build_model, standard_body
from decloco.controllers.params_file import read_params
from decloco.reporting.evaluation import _noise_inputs
from decloco.simulation import Engine, SimulationConfig, WarpEngine

MARKS_S = (0.017, 0.1, 0.5, 1.0, 2.0, 4.0, 6.0)  # when to report the distance between the paths


def spearman(a: np.ndarray, b: np.ndarray) -> float:
    """Rank correlation (no ties expected among float displacements)."""
    return float(np.corrcoef(np.argsort(np.argsort(a)), np.argsort(np.argsort(b)))[0, 1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("params", type=Path)
    parser.add_argument("--body", default="spider")
    parser.add_argument("--device", choices=("cuda", "cpu"), default="cpu")
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--repeats", type=int, default=15)
    parser.add_argument("--noise", type=float, default=0.1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, help="also write the JSON here")
    args = parser.parse_args()

    controller, params, _ = read_params(args.params)
    robot = build_model(standard_body(args.body))
    config = SimulationConfig(seconds=args.seconds)
    states, noise = _noise_inputs(robot, config, args.repeats, 1, args.noise, args.seed)
    # Row 0: the deterministic episode; rows 1..repeats: the perturbed ones.
    states = np.concatenate([robot.initial_state()[None], states])
    noise = np.concatenate([np.zeros_like(noise[:1]), noise])
    tiled = np.repeat(np.atleast_2d(params), 1 + args.repeats, axis=0)
    run = {"initial_states": [states], "target_noise": [noise], "record_states": True}

    rounded = {**run, "initial_states": [states.astype(np.float32).astype(np.float64)]}
    results, walls = {}, {}
    for name, make, options in (
        ("c", lambda: Engine([robot], config=config), run),
        ("c_float32_start", lambda: Engine([robot], config=config), rounded),
        ("warp", lambda: WarpEngine([robot], config=config, device=args.device), run),
    ):
        start = time.perf_counter()
        with make() as engine:
            (results[name],) = engine.run(controller, tiled, **options)
        walls[name] = round(time.perf_counter() - start, 1)

    c = results["c"]
    period_s = config.control_period * 1e-3
    quartiles = lambda dx: [round(float(q), 4) for q in np.percentile(dx, [25, 50, 75])]  # noqa: E731
    report = {"params": args.params.name, "body": args.body, "device": args.device, "seconds": args.seconds,
              "wall_s": walls, "repeats": args.repeats, "noise": args.noise, "seed": args.seed,
              "c": {"dx_deterministic": round(float(c.displacement_x[0]), 4),
                    "dx_perturbed_quartiles": quartiles(c.displacement_x[1:]),
                    "dx_perturbed": c.displacement_x[1:].round(4).tolist()}}
    for name in ("c_float32_start", "warp"):
        other = results[name]
        gap = np.linalg.norm(c.states[0, :, 1:4] - other.states[0, :, 1:4], axis=1)
        report[name] = {
            "dx_deterministic": round(float(other.displacement_x[0]), 4),
            "core_gap_to_c_m_at_s": {f"{s:g}": float(f"{gap[min(round(s / period_s), len(gap) - 1)]:.3g}")
                                     for s in MARKS_S if s <= args.seconds},
            "dx_perturbed_quartiles": quartiles(other.displacement_x[1:]),
            "spearman_with_c": round(spearman(c.displacement_x[1:], other.displacement_x[1:]), 3),
            "diverged": int(other.diverged.sum()),
            "dx_perturbed": other.displacement_x[1:].round(4).tolist(),
        }
    text = json.dumps(report, indent=2)
    print(text)
    if args.out:
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
