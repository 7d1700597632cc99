"""Cost of one physics step of a spider model, under whichever MuJoCo runs this file.

Separates what makes Revolve2 and decloco differ in speed: the model (contacts, torque
limit, masses), the MuJoCo version (Revolve2 pins 2.3.7, decloco uses 4), and the loop
around ``mj_step`` (Revolve2's Python framework, a bare Python loop, MuJoCo's C rollout).
Runs with either venv's python; needs only mujoco and numpy::

    decloco bodies export spider -o /tmp/spider.xml
    ${TMPDIR:-/tmp}/revolve2-1.2.4-venv/bin/python benchmarks/revolve2_simulate_scenes.py \\
        --dump-model /tmp/revolve2_spider.xml
    PY benchmarks/step_cost.py MODEL.xml [--mode loop|rollout] [--episodes 8]
    PY benchmarks/step_cost.py MODEL.xml --callgrind 1,3      # instructions per step

Workload: the sine gait of ``decloco bench --workload sine`` and of
``revolve2_simulate_scenes.py``, on every hinge servo: hinge j of n (decloco's canonical
order) at 0.8 sin(2π · 1 Hz · k/60 + 2πj/n) from the k-th control step on, a control step
every 17 physics steps, target 0 before the first. The hinges are found by actuator name:
``servo{j}`` in decloco's models; ``actuator_position_<joint>`` in Revolve2's, mapped to
canonical order by ``tests/data/revolve2_reference.json`` (its velocity actuators keep ctrl 0,
as Revolve2 leaves them).

Modes: ``loop`` sets ``data.ctrl`` and calls ``mujoco.mj_step`` from Python, one episode after
another (what each Revolve2 worker does, without its framework); ``rollout`` (MuJoCo >= 3)
runs one ``mujoco.rollout`` call over all episodes on the calling thread. ``--callgrind
SMALL,LARGE`` runs this file under valgrind with SMALL and LARGE episodes and divides the
difference in instructions by the extra steps (start-up and model loading cancel out).
Prints one JSON document.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import subprocess
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

REFERENCE = Path(__file__).resolve().parent.parent / "tests" / "data" / "revolve2_reference.json"
AMPLITUDE, FREQUENCY_HZ, CONTROL_HZ, PERIOD, HINGE_RANGE = 0.8, 1.0, 60.0, 17, 1.047197551


def load(path: str) -> mujoco.MjModel:
    """The model; MJCF written by MuJoCo 4 is made readable for 2.x (its renderer-only attributes)."""
    try:
        return mujoco.MjModel.from_xml_path(path)
    except ValueError:
        if int(mujoco.__version__.split(".")[0]) >= 3:
            raise
    xml = Path(path).read_text()
    xml = re.sub(r' colorspace="[^"]*"', "", xml)
    xml = xml.replace(' type="directional"', ' directional="true"').replace(' input="pos"', "")
    return mujoco.MjModel.from_xml_string(xml)


def hinge_actuators(model: mujoco.MjModel) -> list[int]:
    """Actuator ids of the hinge position servos, in decloco's canonical hinge order."""
    names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) or "" for i in range(model.nu)]
    ours = {int(m.group(1)): i for i, n in enumerate(names) if (m := re.fullmatch(r"servo(\d+)", n))}
    if ours:
        return [ours[j] for j in sorted(ours)]
    hinges = json.loads(REFERENCE.read_text())["bodies"]["spider"]["hinges"]
    by_joint = {n.split("actuator_position_", 1)[1]: i for i, n in enumerate(names) if "actuator_position_" in n}
    return [by_joint[hinge["revolve2_joint_name"].split("/", 1)[1]] for hinge in hinges]


def sine_controls(model: mujoco.MjModel, steps: int) -> np.ndarray:
    """(steps x nu) controls of the sine gait (module docstring)."""
    actuators = hinge_actuators(model)
    controls = np.zeros((steps, model.nu))
    for k in range(1, math.ceil(steps / PERIOD)):
        for j, actuator in enumerate(actuators):
            target = AMPLITUDE * math.sin(2 * math.pi * FREQUENCY_HZ * k / CONTROL_HZ + 2 * math.pi * j / len(actuators))
            controls[k * PERIOD:, actuator] = min(max(target, -HINGE_RANGE), HINGE_RANGE)
    return controls


def run(model: mujoco.MjModel, mode: str, episodes: int, steps: int) -> tuple[float, float]:
    """(wall seconds, mean contacts per step of the first episode; NaN for rollout)."""
    controls = sine_controls(model, steps)
    data = mujoco.MjData(model)
    if mode == "loop":
        contacts = 0
        began = time.perf_counter()
        for episode in range(episodes):
            mujoco.mj_resetData(model, data)
            mujoco.mj_forward(model, data)
            for step in range(steps):
                data.ctrl[:] = controls[step]
                mujoco.mj_step(model, data)
                if episode == 0:
                    contacts += data.ncon
        return time.perf_counter() - began, contacts / steps
    from mujoco import rollout

    mujoco.mj_resetData(model, data)
    mujoco.mj_forward(model, data)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    state = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, state, spec)
    start = np.tile(state, (episodes, 1))
    states = np.empty((episodes, steps, len(state)))
    sensordata = np.empty((episodes, steps, model.nsensordata))
    with rollout.Rollout(nthread=0) as pool:
        began = time.perf_counter()
        pool.rollout([model] * episodes, [data], start, np.tile(controls, (episodes, 1, 1)),
                     initial_warmstart=np.zeros((episodes, model.nv)), state=states, sensordata=sensordata)
        return time.perf_counter() - began, float("nan")


def instructions(args: argparse.Namespace, episodes: int) -> int:
    command = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", sys.executable, __file__,
               args.model, "--mode", args.mode, "--episodes", str(episodes), "--seconds", str(args.seconds)]
    completed = subprocess.run(command, check=True, capture_output=True, text=True)
    return int(re.search(r"Collected : (\d+)", completed.stderr).group(1))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("model", help="MJCF file of a spider (decloco's export or Revolve2's --dump-model)")
    parser.add_argument("--mode", choices=("loop", "rollout"), default="loop")
    parser.add_argument("--episodes", type=int, default=8)
    parser.add_argument("--seconds", type=float, default=6.0)
    parser.add_argument("--callgrind", metavar="SMALL,LARGE", help="count instructions per step instead of timing")
    args = parser.parse_args()
    steps = round(args.seconds * 1000)
    document = {"model": Path(args.model).name, "mode": args.mode, "mujoco": mujoco.__version__}
    if args.callgrind:
        small, large = (int(n) for n in args.callgrind.split(","))
        per_step = (instructions(args, large) - instructions(args, small)) / ((large - small) * steps)
        document.update(episodes=[small, large], instructions_per_step=per_step)
    else:
        model = load(args.model)
        seconds, contacts = run(model, args.mode, args.episodes, steps)
        document.update(episodes=args.episodes, steps_per_s=args.episodes * steps / seconds,
                        mean_contacts=None if math.isnan(contacts) else contacts)
    print(json.dumps(document))


if __name__ == "__main__":
    main()
