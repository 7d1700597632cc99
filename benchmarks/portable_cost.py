"""What the CPU-independent arithmetic (decloco.portable) costs the engine, side by side with a
baseline revision (by default the last one that used numpy's own functions and BLAS).

For every registered controller kind: ``Engine.run`` of the same random solutions (uniform in
(-1, 1), doubled, so the tanh and the clip are reached) on one body, one thread, timed in this
tree and in the baseline's (a temporary git worktree), in alternating subprocesses so that a
burst of load on these shared machines hits both. Each subprocess runs every kind once untimed
and then ``--repeats`` times timed (the median counts); the ratio of a kind is the median over the
``--pairs`` pairs of subprocesses of this tree's seconds / the baseline's. Prints one JSON document::

    .venv/bin/python benchmarks/portable_cost.py [--baseline REV] [--body gecko] [--episodes 32]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASELINE = "9b2c038"  # main before decloco.portable: numpy's sin, tanh, arctan2 and BLAS's products

WORKER = r"""
import json, sys, time
import numpy as np
from decloco.bodies import build_model, standard_body
from decloco.controllers import controller_names, make_controller, random_params
from decloco.simulation import Engine, SimulationConfig
body, episodes, seconds, repeats = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
robot = build_model(standard_body(body))
out = {}
with Engine([robot], config=SimulationConfig(seconds=seconds), threads=1) as engine:
    for name in controller_names():
        controller = make_controller(name)
        params = random_params(controller, episodes, seed=0) * 2.0
        engine.run(controller, params)
        times = []
        for _ in range(repeats):
            start = time.perf_counter()
            engine.run(controller, params)
            times.append(time.perf_counter() - start)
        out[name] = sorted(times)[len(times) // 2]
print(json.dumps(out))
"""


def _time(src: Path, args: argparse.Namespace) -> dict[str, float]:
    done = subprocess.run([sys.executable, "-c", WORKER, args.body, str(args.episodes), str(args.seconds),
                           str(args.repeats)], capture_output=True, text=True,
                          env={"PYTHONPATH": str(src), "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                               "PATH": "/usr/bin:/bin"})
    if done.returncode:
        sys.exit(f"{src}: {done.stderr.strip().splitlines()[-1]}")
    return json.loads(done.stdout)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--baseline", default=BASELINE)
    parser.add_argument("--body", default="gecko")
    parser.add_argument("--episodes", type=int, default=32)
    parser.add_argument("--seconds", type=float, default=2.0)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--pairs", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as folder:
        baseline = Path(folder) / "baseline"
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(baseline), args.baseline],
                       check=True)
        try:
            pairs = [(_time(ROOT / "src", args), _time(baseline / "src", args)) for _ in range(args.pairs)]
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(baseline)], check=True)
    kinds = {}
    for name in pairs[0][0]:
        ratios = [portable[name] / old[name] for portable, old in pairs if name in old]
        if ratios:
            kinds[name] = {"portable_s": statistics.median(p[name] for p, _ in pairs),
                           "baseline_s": statistics.median(o[name] for _, o in pairs if name in o),
                           "ratio": statistics.median(ratios), "ratios": ratios}
    print(json.dumps({"body": args.body, "episodes": args.episodes, "seconds": args.seconds,
                      "baseline": args.baseline, "kinds": kinds}, indent=1))


if __name__ == "__main__":
    main()
