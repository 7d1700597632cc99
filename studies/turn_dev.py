"""How much do wave-four's gaits turn on new bodies? The dev set generated:20:5, 4 micro-perturbed
episodes each, seeds 0-2 (output: studies/flip-dev/turn.log; fitness study §9).

    .venv/bin/python studies/turn_dev.py
"""
import numpy as np, decloco
from decloco.bodies import build_model
from decloco.controllers import read_params
from decloco.controllers.networks import heading
from decloco.simulation import Engine, SimulationConfig
bodies = decloco.bodies("generated:20:5")
robots = [build_model(b) for b in bodies]
config = SimulationConfig()
rows = []
for seed in (0, 1, 2):
    controller, params, _ = read_params(f"studies/body-aware/four-wave-s{seed}/best.json")
    with Engine(robots, config=config, threads=1) as engine:
        for robot in robots:
            noise = np.random.default_rng(seed).normal(0, 1e-4, (4, config.num_controls, robot.num_hinges))
            (ep,) = engine.run(controller, np.tile(params, (4, 1)), record_states=True, bodies=[robot.body.name], target_noise=[noise])
            core = ep.states[:, -1, 1:8]  # state = [time, qpos...]: the core's x y z, then w x y z
            yaw = np.degrees(heading(np.concatenate([core[:, :3], core[:, 4:7], core[:, 3:4]], axis=1))[2])
            d = ep.core_end - ep.core_start
            travel = np.degrees(np.arctan2(np.median(d[:, 1]), np.median(d[:, 0])))  # of the median displacement
            dist = np.hypot(d[:, 0], d[:, 1])
            rows.append((seed, robot.body.name, np.median(d[:, 0]), np.median(dist), np.median(np.abs(yaw)), travel))
            print(seed, robot.body.name, f"dx {np.median(d[:,0]):+.2f} |xy| {np.median(dist):.2f} |yaw| {np.median(np.abs(yaw)):5.0f}  travel dir {travel:+5.0f}", flush=True)
r = np.array([row[2:] for row in rows], dtype=float)
seeds = np.array([row[0] for row in rows])
for seed in (0, 1, 2):
    print(f"seed {seed}: median net turn |yaw| {np.median(r[seeds == seed, 2]):.0f} degrees")
moving = r[:, 1] >= 0.15
print(f"net turn > 90 degrees: {(r[:, 2] > 90).mean():.0%} of {len(r)} body-seed pairs; moving >= 0.15 m: {moving.mean():.0%}")
direction = np.abs(r[moving, 3])
print(f"of the movers: within 45 degrees of +x {(direction < 45).mean():.0%}, sideways (45-135) "
      f"{((direction >= 45) & (direction <= 135)).mean():.0%}, backwards (> 135) {(direction > 135).mean():.0%}")
