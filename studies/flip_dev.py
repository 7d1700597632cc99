"""Dev set (generated:20:5, not the held-out generated:100:9): the flip rule's window and margin, post hoc on
wave-four's models (seed 0 also ran (60, 0.01) and (60, 0.03); seeds 1 and 2 ran the variants below).

    .venv/bin/python studies/flip_dev.py 0 1 2
"""
import numpy as np, decloco, sys, json
from decloco.controllers import networks as N
bodies = decloco.bodies("generated:20:5")
variants = {"wave": (60, 1e9), "w120m02": (120, 0.02), "w90m02": (90, 0.02), "w120m05": (120, 0.05)}
out = {}
for seed in sys.argv[1:]:
    model = decloco.load(f"studies/flip-dev/four-flip-s{seed}.json")
    for name, (window, margin) in variants.items():
        N.FlipWave.window, N.FlipWave.margin = window, margin
        r = decloco.evaluate(model, bodies, repeats=8, threads=1)
        med = np.array([r.bodies[b.name].median("displacement_x")[0] for b in bodies])
        out[f"{seed}/{name}"] = med.tolist()
        print(seed, name, "median", round(float(np.median(med)), 3), "share>=0.15", float((med >= 0.15).mean()), flush=True)
json.dump(out, open(f"studies/flip-dev/dev-{'-'.join(sys.argv[1:])}.json", "w"))
