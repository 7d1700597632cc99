"""What the search's physics costs: episodes per core-second of each search setting beside RK4 at
1 ms, on the same episodes, in interleaved rounds (issue 37's ladder; benchmarks/RESULTS.md §9).

Settings: RK4 at 1 ms (the paper's, the reference), implicitfast at 1 ms, 2.125 ms and 4.25 ms
(the timesteps that divide the 17 ms control period: 17, 8 and 4 physics steps a control step,
so the controller sees what it sees under RK4), then implicitfast with the solver's other cost
knobs ([simulation] iterations and ls_iterations, cone, collisions): fewer iterations, the
elliptic cone, module-floor contacts only, and those combined at 1 and 2.125 ms. Populations,
each on each body:

- random: DecLoco parameter vectors uniform in (-1, 1) (the first generations, which flail);
- trained: a shipped model's parameters plus N(0, 0.02) on each (a search near convergence:
  bodies that walk, fewer contacts).

For each setting also its share of MuJoCo's own rollout limit at that setting (the engine's
steps/s over the open-loop rollout's on the same episodes, ``benchmark.time_pairs``). One thread
(the lanes of a study run one thread each). Prints one JSON document::

    .venv/bin/python benchmarks/search_cost.py [--bodies spider,gecko] [--episodes 32] [--seconds 2]
        [--rungs 0,1,2] [--backend warp --warp-device cuda]
"""

from __future__ import annotations

import argparse
import json
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from decloco.benchmark import physics_ladder, time_pairs
from decloco.bodies import body_set, build_model
from decloco.controllers import make_controller, random_params
from decloco.controllers.params_file import read_params
from decloco.simulation import SimulationConfig

MODELS = Path(__file__).resolve().parent.parent / "models"
FEW = {"iterations": 5, "ls_iterations": 5}  # MuJoCo Playground's locomotion solves with a handful
LADDER = [  # (integrator, ms, other SimulationConfig settings)
    ("rk4", 1, {}), ("implicitfast", 1, {}), ("implicitfast", 2.125, {}), ("implicitfast", 4.25, {}),
    ("implicitfast", 1, FEW), ("implicitfast", 1, {"cone": "elliptic"}), ("implicitfast", 1, {"collisions": "floor"}),
    ("implicitfast", 1, {**FEW, "collisions": "floor"}), ("implicitfast", 2.125, {**FEW, "collisions": "floor"}),
]
CONTROL_PERIOD_MS = 17


def settings(seconds: float, rungs: str = "") -> list[SimulationConfig]:
    """The ladder's settings for episodes of ``seconds`` (``rungs``: their numbers, "0,4,6"; empty: all)."""
    chosen = [int(rung) for rung in rungs.split(",")] if rungs else range(len(LADDER))
    out = []
    for index in chosen:
        integrator, ms, other = LADDER[index]
        steps = CONTROL_PERIOD_MS / ms
        assert steps == int(steps), f"{ms} ms does not divide the control period"
        out.append(replace(SimulationConfig(seconds=seconds), integrator=integrator, timestep=ms / 1000,
                           control_period=int(steps), **other))
    return out


def populations(episodes: int, seed: int) -> dict[str, tuple]:
    decloco = make_controller("decloco")
    controller, trained, _ = read_params(MODELS / "decloco.json")
    rng = np.random.default_rng(seed)
    near = trained[None, :] + rng.normal(0.0, 0.02, (episodes, trained.size))
    return {"random": (decloco, random_params(decloco, episodes, seed)), "trained": (controller, near)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--bodies", default="spider,gecko", help="a body set (decloco.bodies.body_set: names, gen-S-IIII, ...)")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--rungs", default="", help="the ladder's rungs to time, by number (0 first: RK4); default all")
    parser.add_argument("--backend", default="mujoco", choices=("mujoco", "warp"),
                        help="warp: the ladder on MuJoCo Warp (benchmarks/gpu.sh ladder), without the rollout limit")
    parser.add_argument("--warp-device", default="cuda", choices=("cuda", "cpu"))
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    ladder = [replace(config, warp_device=args.warp_device) for config in settings(args.seconds, args.rungs)]
    rows = []
    for body in body_set(args.bodies):
        body_name = body.name
        for population, (controller, params) in populations(args.episodes, args.seed).items():
            timed = physics_ladder(body, ladder, controller, params, threads=1, pairs=args.rounds, backend=args.backend)
            for config, row in zip(ladder, timed):
                row.update(body=body_name, population=population, backend=args.backend,
                           rollout_share=float("nan"), contacts_per_step=float("nan"))
                if args.backend == "mujoco":  # MuJoCo's own open-loop rollout: the C engine's limit
                    limit = time_pairs(build_model(body, **config.model_options()), controller, params, threads=1,
                                       pairs=3, config=config)
                    row.update(rollout_share=limit.ratio, contacts_per_step=limit.mean_contacts)
                rows.append(row)
                print(json.dumps({k: row[k] for k in ("body", "population", "physics", "simulated_s_per_core_s",
                                                       "vs_first", "rollout_share", "diverged")}), flush=True)
            document = {"episodes": args.episodes, "seconds": args.seconds, "rounds": args.rounds, "threads": 1,
                "backend": args.backend,
                        "load_1min": os.getloadavg()[0], "rows": rows}
            if args.out:  # rewritten after every body and population: a stopped run keeps what it measured
                args.out.write_text(json.dumps(document, indent=1) + "\n")
    print(json.dumps(document, indent=1))


if __name__ == "__main__":
    main()
