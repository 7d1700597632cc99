"""The optimiser comparison of docs/fitness-study.md §6, from its run directories.

Reads studies/optimizers/*/generations.csv (see studies/optimizer_pilot.sh) and writes
docs/results/optimizers.png (the perturbed centre's fitness and mean median dx against
physics steps, and each generation's median fitness) and prints the markdown table that
docs/fitness-study.md shows. Re-run it when the runs have gone further:

    .venv/bin/python studies/optimizer_comparison.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from decloco.reporting.runs import load_run

ROOT = Path(__file__).resolve().parent
RUNS = ("pgpe-32x20", "pgpe-64x10", "snes-32x20", "cmaes-32x20")


def main() -> None:
    runs = [load_run(ROOT / "optimizers" / name) for name in RUNS if (ROOT / "optimizers" / name / "best.json").exists()]
    figure = Figure(figsize=(11, 3.6))
    FigureCanvasAgg(figure)
    axes = figure.subplots(1, 3)
    print("| run | algorithm | popsize × generations done | physics steps (M) | centre fitness, last 3 checks | "
          "centre mean median dx, last 3 checks (m) | best centre dx (m) | median fitness, last gen |")
    print("|---|---|---|---:|---|---|---:|---:|")
    for run in runs:
        config = run.best.metadata["config"]
        popsize, repeats = config["run"]["popsize"], config["fitness"]["repeats"]
        bodies = len(config["run"]["bodies"])
        g = run.generations
        steps = np.cumsum(np.full(len(g["generation"]), popsize * bodies * repeats * 6000.0)) / 1e6
        checked = np.isfinite(g["center_fitness"])
        label = f"{run.name} ({config['optimizer']['algorithm']})"
        axes[0].plot(steps[checked], g["center_fitness"][checked], marker="o", label=label)
        axes[1].plot(steps[checked], g["center_displacement_x"][checked], marker="o", label=label)
        axes[2].plot(steps, g["median"], label=label)
        last = lambda values: ", ".join(f"{v:+.2f}" for v in values[checked][-3:])
        print(f"| {run.name} | {config['optimizer']['algorithm']} | {popsize} × {len(steps)} | {steps[-1]:.0f} | "
              f"{last(g['center_fitness'])} | {last(g['center_displacement_x'])} | "
              f"{np.nanmax(g['center_displacement_x']):+.2f} | {g['median'][-1]:+.2f} |")
    for ax, title in zip(axes, ("centre: perturbed training fitness", "centre: mean of per-body median dx (m)",
                                "median fitness of the generation")):
        ax.set(xlabel="physics steps (millions)", title=title)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize="small")
    figure.tight_layout()
    out = ROOT.parent / "docs" / "results" / "optimizers.png"
    figure.savefig(out, dpi=80)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
