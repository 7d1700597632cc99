"""Prints one digest of a small evaluation's bits (tests/test_portable.py runs it under CPU masks).

Every registered controller kind, 2 random solutions (scaled to reach every branch of tanh and the
clip) on a standard and a generated body, 0.25 s: micro-perturbed episodes and yaw-noise episodes
(the report's two measures), every term of every episode, and the bodies' hinge layouts.
"""

from __future__ import annotations

import hashlib
import sys

import numpy as np

from decloco.bodies import build_model, hinge_layout, standard_body
from decloco.bodies.generator import generated_body
from decloco.controllers import controller_names, make_controller, random_params
from decloco.reporting.evaluation import evaluate_solutions
from decloco.simulation import SimulationConfig


def digest() -> str:
    h = hashlib.sha256()
    bodies = [standard_body("gecko"), generated_body(9, 3)]
    simulation = SimulationConfig(seconds=0.25)  # a changed last bit shows from the first step
    for body in bodies:
        layout = hinge_layout(build_model(body))
        for array in (layout.position, layout.orientation, layout.axis):
            h.update(np.ascontiguousarray(array).tobytes())
    for name in controller_names():
        controller = make_controller(name)
        params = random_params(controller, 2, seed=1) * 2.0 if controller.num_params else np.zeros((1, 0))
        for measure in ({"perturb": 1e-4}, {"noise": 0.05}):
            report = evaluate_solutions(controller, params, bodies, simulation=simulation, repeats=2,
                                        threads=1, **measure)
            for body in report.bodies.values():
                for term in sorted(body.terms):
                    h.update(np.ascontiguousarray(body.terms[term], dtype=np.float64).tobytes())
    return h.hexdigest()


if __name__ == "__main__":
    sys.stdout.write(digest() + "\n")
