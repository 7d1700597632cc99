"""Issue 38's distillation pilot: per-body specialists, one shared controller fitted to their
hinge trajectories, then fine-tuned by ES on their bodies.

    .venv/bin/python studies/distill.py specialists LANE LANES  # the specialists of one lane (1 thread)
    .venv/bin/python studies/distill.py fit        # distill/distilled.json: the wave fitted to them
    .venv/bin/python studies/distill.py finetune [THREADS]  # distill/finetuned: decloco adapt on the 16 bodies
    .venv/bin/python studies/distill.py measure    # distill/measures.json and a table

Rule, written before its runs (2026-12-24, session 25):

- Specialists: ``decloco adapt wave --body B`` with the command's defaults (SNES 32 x 16 on
  implicitfast around models/wave.json, every parameter, radius 0.5; RK4 selection), one per
  body, on the first 16 bodies of ``mirrored:generated:400:3`` (8 generated bodies, each beside its
  left-right mirror: a generator seed that is neither the development set's nor the held-out
  set's).
- Distillation: the wave's parameters fitted, from models/wave.json, to every specialist's hinge
  targets along its own unperturbed RK4 episode (6 s), each body's squared error weighted alike;
  SNES (popsize 32, radius 0.5, 150 generations) on the imitation loss (decloco.evolution.distill);
  then ``decloco adapt`` of the fitted controller on all 16 bodies at once (the same search).
- Judged as the levers are (studies/levers.py): the development set ``generated:20:5``, 8
  micro-perturbed RK4 episodes of 6 s per body; the share of bodies whose median dx reaches
  0.15 m and the median net turn, of the fine-tuned controller (the distilled one before its
  fine-tuning is measured beside it). Against models/wave.json itself, the start (55 %, 77 deg there),
  and the levers' baseline wave-forward (45 %, 61 deg): taken to three seeds when the share is at
  least 65 %, or the median net turn at most 39 deg with a share of at least 55 %. One seed decides
  nothing about the effect; it only picks what the three-seed study runs.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent / "distill"
DECLOCO = str(Path(sys.executable).with_name("decloco"))
POOL, SPECIALISTS, SOURCE = "mirrored:generated:400:3", 16, "wave"
FIT = {"generations": 150, "popsize": 32, "radius": 0.5, "seed": 0}
REPO = Path(__file__).resolve().parent.parent
MODELS = REPO / "models"


def pool_bodies() -> list[str]:
    import decloco

    return [body.name for body in decloco.bodies(POOL)[:SPECIALISTS]]


def specialist(body: str) -> None:
    folder = ROOT / "specialists" / body
    if selected(folder):
        return
    if (folder / "checkpoint.pkl").is_file():
        command = [DECLOCO, "train", "--resume", str(folder), "--threads", "1"]
    else:
        folder.parent.mkdir(parents=True, exist_ok=True)
        command = [DECLOCO, "adapt", SOURCE, "--body", body, "--threads", "1", "--out", str(folder)]
    subprocess.run(command, check=True, cwd=REPO)  # SOURCE names a shipped model, not a path of the caller's


def selected(folder: Path) -> bool:
    best = folder / "best.json"
    return best.is_file() and json.loads(best.read_text()).get("kind") == "selected"


def fit() -> None:
    import time

    from decloco.bodies import build_model
    from decloco.controllers import read_params, write_params
    from decloco.evolution.distill import distil, record
    from decloco.simulation import SimulationConfig

    import decloco

    folders = [ROOT / "specialists" / body for body in pool_bodies()]
    missing = [folder.name for folder in folders if not selected(folder)]
    if missing:
        raise SystemExit(f"specialists not finished: {', '.join(missing)}")
    bodies = {body.name: body for body in decloco.bodies(POOL)[:SPECIALISTS]}
    trajectories = []
    for folder in folders:
        controller, params, _ = read_params(folder / "best.json")
        trajectories.append(record(controller, params, build_model(bodies[folder.name]), SimulationConfig()))
    student, start, metadata = read_params(MODELS / f"{SOURCE}.json")
    began = time.perf_counter()
    fitted, curve = distil(student, start, trajectories, **FIT)
    seconds = time.perf_counter() - began
    print(f"imitation loss {curve[0]:.4f} -> {min(curve):.4f} in {len(curve) - 1} generations ({seconds:.0f} s)")
    metadata = {key: value for key, value in metadata.items() if key == "config"}
    write_params(ROOT / "distilled.json", student, fitted, kind="distilled",
                 distilled={"start": f"models/{SOURCE}.json", "specialists": [folder.name for folder in folders],
                            **FIT, "loss_start": curve[0], "loss": min(curve), "seconds": round(seconds, 1)},
                 **metadata)
    (ROOT / "distill_curve.json").write_text(json.dumps(curve) + "\n")


def finetune(threads: str = "1") -> None:
    """Simulation threads do not change the run (the engine's episodes are the same on any number)."""
    folder = ROOT / "finetuned"
    if selected(folder):
        return
    if (folder / "checkpoint.pkl").is_file():
        command = [DECLOCO, "train", "--resume", str(folder), "--threads", threads]
    else:
        # the source as the repository names it (the run records it): no path of this machine
        command = [DECLOCO, "adapt", str((ROOT / "distilled.json").relative_to(REPO)), "--body",
                   ",".join(pool_bodies()), "--threads", threads, "--out", str(folder)]
    subprocess.run(command, check=True, cwd=REPO)


def measure() -> None:
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    import levers

    import decloco
    from decloco.bodies import build_model
    from decloco.controllers import read_params
    from decloco.simulation import SimulationConfig

    robots = [build_model(body) for body in decloco.bodies(levers.DEV_SET)]
    document = {}
    for name, path in ((SOURCE, MODELS / f"{SOURCE}.json"), ("distilled", ROOT / "distilled.json"),
                       ("finetuned", ROOT / "finetuned" / "best.json")):
        if not path.is_file() or (name == "finetuned" and not selected(path.parent)):
            print(f"{name}: not finished")
            continue
        controller, params, _ = read_params(path)
        rows = levers.net_turns(controller, params, robots, SimulationConfig())
        dx = np.array([row["dx"] for row in rows])
        document[name] = {"bodies": rows, "share_015": float(np.mean(dx >= 0.15)), "median_dx": float(np.median(dx)),
                          "median_turn": float(np.median([row["turn"] for row in rows]))}
        print(f"{name}: share >= 0.15 m {document[name]['share_015']:.0%}, median dx "
              f"{document[name]['median_dx']:+.3f} m, net turn {document[name]['median_turn']:.0f} deg", flush=True)
    (ROOT / "measures.json").write_text(json.dumps(document, indent=1) + "\n")
    if "finetuned" in document:
        row = document["finetuned"]
        taken = row["share_015"] >= 0.65 or (row["median_turn"] <= 39.0 and row["share_015"] >= 0.55)
        print(f"distillation: {'taken to three seeds' if taken else 'not taken'} by the rule")


if __name__ == "__main__":
    phase = sys.argv[1]
    if phase == "specialists":
        lane, lanes = int(sys.argv[2]), int(sys.argv[3])
        for index, body in enumerate(pool_bodies()):
            if index % lanes == lane:
                specialist(body)
    elif phase in ("fit", "finetune", "measure"):
        {"fit": fit, "finetune": finetune, "measure": measure}[phase](*sys.argv[2:])
    else:
        raise SystemExit(f"unknown phase {phase!r}")
