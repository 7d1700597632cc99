"""Episodes already simulated, kept on disk so a report re-runs only what is new.

A study's report re-runs every run's best solution on dozens of bodies, 16 episodes each: tens
of millions of physics steps. Adding a group or a seed should not pay for the others again. A
body's episodes are a pure function of what the key holds (the controller and its parameters,
the simulation and fitness settings, the repeats and their perturbation, the seed, the body's
tree, and the versions of decloco and MuJoCo), and do not depend on the other bodies evaluated
with them (``evaluation``: draws from seed, repeat and body name). So each evaluation's key
names one file, ``KEY.npz``, holding every body it has seen: one array ``BODY|TREE`` per body
(terms x solutions x repeats, float64) and the term names and dtypes.

Files are written whole (``atomic``); a file that does not read back is ignored and rewritten.
"""

from __future__ import annotations

import hashlib
import io
import json
import zipfile
from dataclasses import asdict
from pathlib import Path

import mujoco
import numpy as np

import decloco
from decloco.atomic import atomic_write_bytes
from decloco.bodies import Body
from decloco.bodies.generator import body_file_text
from decloco.controllers import Controller
from decloco.fitness import FitnessConfig
from decloco.simulation import SimulationConfig

FORMAT = 1


def body_key(body: Body) -> str:
    """The body's name and a digest of its tree: a changed body file is a different body."""
    return f"{body.name}|{hashlib.sha256(body_file_text(body).encode()).hexdigest()[:16]}"


class EpisodeCache:
    """Per-body episode terms (solutions x repeats arrays) of earlier evaluations, under ``folder``."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.hits = 0  # bodies served from disk
        self.misses = 0  # bodies simulated and stored

    @staticmethod
    def key(controller: Controller, params: np.ndarray, simulation: SimulationConfig, fitness: FitnessConfig,
            *, repeats: int, noise: float | None, perturb: float | None, seed: int) -> str:
        """The digest naming one evaluation's file: everything its episodes depend on but the body."""
        description = json.dumps({
            "format": FORMAT, "decloco": decloco.__version__, "mujoco": mujoco.__version__,
            "controller": controller.name, "params": hashlib.sha256(np.ascontiguousarray(params, np.float64)
                                                                    .tobytes()).hexdigest(),
            "shape": list(params.shape), "simulation": asdict(simulation), "fitness": asdict(fitness),
            "repeats": repeats, "noise": noise, "perturb": perturb, "seed": seed,
        }, sort_keys=True)
        return hashlib.sha256(description.encode()).hexdigest()[:24]

    def load(self, key: str, bodies: list[Body]) -> dict[str, dict[str, np.ndarray]]:
        """Body name -> term -> array for those of ``bodies`` stored under ``key``."""
        stored = self._read(key)
        if not stored:
            return {}
        names, dtypes = stored.pop("terms").tolist(), stored.pop("dtypes").tolist()
        found = {}
        for body in bodies:
            stack = stored.get(body_key(body))
            if stack is not None:
                found[body.name] = {name: stack[index].astype(dtypes[index]) for index, name in enumerate(names)}
        self.hits += len(found)
        return found

    def store(self, key: str, bodies: list[tuple[Body, dict[str, np.ndarray]]]) -> None:
        """Add each (body, its terms) to the file of ``key`` (rewritten whole)."""
        if not bodies:
            return
        arrays = self._read(key)
        first = bodies[0][1]
        names = sorted(first)
        if arrays and arrays["terms"].tolist() != names:
            arrays = {}  # another layout of terms: start the file again
        arrays["terms"] = np.array(names)
        arrays["dtypes"] = np.array([np.asarray(first[name]).dtype.str for name in names])
        for body, terms in bodies:
            arrays[body_key(body)] = np.stack([np.asarray(terms[name], dtype=np.float64) for name in names])
        buffer = io.BytesIO()
        np.savez_compressed(buffer, **arrays)
        self.folder.mkdir(parents=True, exist_ok=True)
        atomic_write_bytes(self.folder / f"{key}.npz", buffer.getvalue())
        self.misses += len(bodies)

    def _read(self, key: str) -> dict[str, np.ndarray]:
        path = self.folder / f"{key}.npz"
        if not path.is_file():
            return {}
        try:
            with np.load(path, allow_pickle=False) as stored:
                arrays = {name: stored[name] for name in stored.files}
        except (OSError, ValueError, zipfile.BadZipFile, EOFError):
            return {}  # unreadable: simulated again and rewritten
        return arrays if {"terms", "dtypes"} <= set(arrays) else {}
