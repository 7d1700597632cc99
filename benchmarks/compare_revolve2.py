"""decloco's engine side by side with Revolve2 1.2.4's ``simulate_scenes``, in one run.

    .venv/bin/python benchmarks/compare_revolve2.py [--episodes 64] [--threads 2] [--rounds 3]

Creates Revolve2's throwaway venv outside the repository if it is missing
(``benchmarks/make_revolve2_venv.sh``, default ``${TMPDIR:-/tmp}/revolve2-1.2.4-venv``; or
``--revolve2-venv DIR`` / ``REVOLVE2_VENV``), then runs, ``--rounds`` times, interleaved:

1. ``revolve2_simulate_scenes.py --episodes N --threads T`` with the Revolve2 venv's python
   (spider, Revolve2's sine brain, T worker processes, model building included);
2. ``decloco bench --json --workload sine --episodes N --threads T``: the same sine targets
   per hinge (same amplitude, frequency, phases, 1/60 s clock), timed closed loop through the
   engine and open loop through MuJoCo's rollout.

Once at the end, ``decloco bench --json`` on its default workload (random DecLoco parameters),
for the engine's number on the controller it exists for. Prints each run's JSON on stderr, a
summary table and one JSON document on stdout; ratios are medians over the rounds of
(decloco run / the Revolve2 run of the same round).

The two sides do not simulate the same physics, only the same workload: Revolve2 runs MuJoCo
2.3.7 on a model with a 0.54 kg core (a URDF mass-drop bug), no servo torque limit and 16/17
step control gaps; decloco runs MuJoCo 4 on decloco's model (docs/model.md) (0.25 kg core, torque limited,
17-step control). Each side's mean contact count is printed because it drives the solver's cost.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
DEFAULT_VENV = Path(os.environ.get("TMPDIR", "/tmp")) / "revolve2-1.2.4-venv"


def run_json(command: list[str]) -> dict:
    """Run ``command``, echo its JSON line on stderr and return it parsed."""
    completed = subprocess.run(command, check=True, capture_output=True, text=True, cwd=HERE.parent)
    line = completed.stdout.strip().splitlines()[-1]
    print(line, file=sys.stderr, flush=True)
    return json.loads(line)


def load_1min() -> float:
    return os.getloadavg()[0]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--episodes", type=int, default=64)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3, help="interleaved (Revolve2, decloco) rounds")
    parser.add_argument("--pairs", type=int, default=3, help="engine/rollout pairs per decloco bench")
    parser.add_argument("--seconds", type=float, default=6.0, help="episode length, s")
    parser.add_argument("--no-torque-limit", action="store_true", help="lift decloco's servo torque limit, as Revolve2's")
    parser.add_argument("--skip-decloco-workload", action="store_true", help="leave out the final default-workload bench")
    parser.add_argument("--revolve2-venv", type=Path, default=Path(os.environ.get("REVOLVE2_VENV", DEFAULT_VENV)))
    args = parser.parse_args()

    revolve2_python = args.revolve2_venv / "bin" / "python"
    if not revolve2_python.exists():
        subprocess.run([str(HERE / "make_revolve2_venv.sh"), str(args.revolve2_venv)], check=True)

    common = ["--episodes", str(args.episodes), "--threads", str(args.threads)]
    revolve2_command = [str(revolve2_python), str(HERE / "revolve2_simulate_scenes.py"), *common,
                        "--seconds", str(args.seconds)]
    bench_command = [sys.executable, "-c", "from decloco.cli import main; main()", "bench", "--json", *common,
                     "--seconds", str(args.seconds), "--pairs", str(args.pairs)]
    if args.no_torque_limit:
        bench_command.append("--no-torque-limit")

    load_before = load_1min()
    revolve2_runs, sine_runs = [], []
    for round_ in range(args.rounds):
        revolve2_runs.append(run_json(revolve2_command + (["--contacts"] if round_ == 0 else [])))
        sine_runs.append(run_json(bench_command + ["--workload", "sine"]))
    decloco_run = None if args.skip_decloco_workload else run_json(bench_command + ["--workload", "decloco"])
    load_after = load_1min()

    def median_ratio(key: str) -> float:
        return statistics.median(s[key] / r["physics_steps_per_s"] for s, r in zip(sine_runs, revolve2_runs))

    summary = {
        "episodes": args.episodes,
        "threads": args.threads,
        "rounds": args.rounds,
        "torque_limited": not args.no_torque_limit,
        "revolve2_steps_per_s": statistics.median(r["physics_steps_per_s"] for r in revolve2_runs),
        "engine_sine_steps_per_s": statistics.median(s["engine_steps_per_s"] for s in sine_runs),
        "rollout_sine_steps_per_s": statistics.median(s["rollout_steps_per_s"] for s in sine_runs),
        "engine_over_revolve2": median_ratio("engine_steps_per_s"),
        "rollout_over_revolve2": median_ratio("rollout_steps_per_s"),
        "engine_over_rollout_sine": statistics.median(s["ratio"] for s in sine_runs),
        "revolve2_mean_contacts": revolve2_runs[0]["mean_contacts"],
        "decloco_sine_mean_contacts": sine_runs[0]["mean_contacts"],
        "revolve2_mujoco": revolve2_runs[0]["mujoco"],
        "machine": sine_runs[0]["machine"],
        "load_1min_before": load_before,
        "load_1min_after": load_after,
        "revolve2_runs": revolve2_runs,
        "decloco_sine_runs": sine_runs,
    }
    if decloco_run is not None:
        summary["decloco_workload"] = decloco_run

    rows = [
        ("Revolve2 simulate_scenes (sine)", summary["revolve2_steps_per_s"], 1.0),
        ("decloco engine, closed loop (sine)", summary["engine_sine_steps_per_s"], summary["engine_over_revolve2"]),
        ("MuJoCo rollout, open loop (sine)", summary["rollout_sine_steps_per_s"], summary["rollout_over_revolve2"]),
    ]
    print(f"spider, {args.episodes} episodes, {args.threads} threads/workers, {args.rounds} rounds; "
          f"load {load_before:.2f} before, {load_after:.2f} after")
    print(f"{'':40s} {'steps/s':>10s} {'x Revolve2':>11s}")
    for label, rate, ratio in rows:
        print(f"{label:40s} {rate:10,.0f} {ratio:11.3f}")
    print(f"engine / rollout (sine): {summary['engine_over_rollout_sine']:.3f}; mean contacts per step: "
          f"Revolve2 {summary['revolve2_mean_contacts']:.2f}, decloco {summary['decloco_sine_mean_contacts']:.2f}")
    if decloco_run is not None:
        print(f"decloco workload: engine {decloco_run['engine_steps_per_s']:,.0f}, rollout "
              f"{decloco_run['rollout_steps_per_s']:,.0f} steps/s, ratio {decloco_run['ratio']:.3f}, "
              f"{decloco_run['mean_contacts']:.2f} contacts per step")
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
