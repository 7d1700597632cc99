"""Episodes already simulated, kept on disk so a report re-runs only what is new.

A study's report re-runs every run's best solution on dozens of bodies, 16 episodes each: tens
of millions of physics steps. Adding a group or a seed should not pay for the others again. A
body's episodes are a pure function of the evaluation, and do not depend on the other bodies or
solutions evaluated with them (``evaluation``: draws from seed, repeat and body name; every
controller's arithmetic is ``decloco.portable``'s, which gives an episode the same bits alone
or in any batch).

**The key is what the evaluation is**: the controller kind, its sizes and parameters, the
simulation and fitness settings, the repeats and their perturbation, the seed, and what the
arithmetic below decloco is (``arithmetic``: MuJoCo's version, and the C library's math, whose
FMA variants of sin, exp, pow ... glibc chooses by the CPU). Per body (``body_key``): its name,
a digest of its tree, and a digest of the exact compiled model the engine steps, so a changed
friction, mass or solver option is another body. The key holds no digest of decloco's source
and nothing of numpy's CPU features or BLAS kernel: the episodes do not depend on them
(``tests/test_portable.py``).

**The code is checked by the episodes themselves**: the first time a process reads a file, it
re-simulates one of the file's episodes (the last solution's first repeat, on the first body
asked for) and compares every term bit for bit. A chaotic episode is the most sensitive
detector of a change in the arithmetic: a change of one ulp in any target changes its bits,
while a comment, a rename or a refactor that keeps the bits does not. A file whose episode
differs is stale: it is simulated again and rewritten whole. What the check cannot see is a
change that leaves that episode alone but not others (one that acts only on some bodies, or
only on later repeats): a change of that kind must bump ``FORMAT``.

Each evaluation's key names one file, ``KEY.npz``, holding every body it has seen: one array
``BODY|TREE|MODEL`` per body (terms x solutions x repeats, float64) and the term names and
dtypes. Files are written whole (``atomic``); a file that does not read back is ignored and
rewritten. ``hits`` and ``misses`` count the bodies read and simulated, ``checked`` the episodes
re-simulated to check files, ``stale`` the files whose episode came out otherwise.
"""

from __future__ import annotations

import functools
import hashlib
import io
import json
import platform
import zipfile
from collections.abc import Callable, Sequence
from dataclasses import asdict
from pathlib import Path

import mujoco
import numpy as np

from decloco.atomic import atomic_write_bytes
from decloco.bodies import Body, build_model
from decloco.bodies.generator import body_file_text
from decloco.controllers import Controller
from decloco.fitness import FitnessConfig
from decloco.simulation import SimulationConfig

FORMAT = 3  # 3: keyed by what an evaluation is, checked by re-simulating one episode (no source digest)

# The settings every key of FORMAT 3 holds, whatever their value. A setting added since enters a
# key only away from its default: a new knob (a solver option, a fitness term) keeps every cached
# evaluation that leaves it alone, and one that sets it is another evaluation. So the default of
# a setting added since must never change (an old key would then name the new default's
# episodes): change it by bumping FORMAT.
KEYED_ALWAYS = {
    "simulation": ("seconds", "control_period", "torque_limited", "perturbation", "integrator", "timestep",
                   "backend", "warp_device"),
    "fitness": ("distance_weight", "movement_weight", "asymmetry_weight", "distance", "aggregate",
                "movement_warmup", "repeats"),
}


def settings(section: str, config) -> dict:
    """``config`` (a SimulationConfig or FitnessConfig) as its key holds it: the settings of
    ``KEYED_ALWAYS[section]``, and any other only where it differs from its default."""
    defaults = type(config)()
    return {name: value for name, value in asdict(config).items()
            if name in KEYED_ALWAYS[section] or value != getattr(defaults, name)}


@functools.lru_cache(maxsize=None)
def arithmetic() -> dict:
    """What below decloco may compute an episode differently (docs/install.md, "Across machines"): MuJoCo's build,
    and the C library's math, which MuJoCo calls for sin, cos, exp, pow, atan2 ... and whose
    variant glibc picks by the CPU (the FMA one wherever the CPU has FMA and AVX2, as every x86-64
    CPU since 2013 has; measured: MuJoCo's episodes differ between the two)."""
    libc, version = platform.libc_ver()
    flags = set()
    info = Path("/proc/cpuinfo")
    if info.exists():
        flags = {flag for line in info.read_text().splitlines() if line.startswith("flags")
                 for flag in line.split(":", 1)[1].split()}
    variant = "fma" if {"fma", "avx2"} <= flags else "no-fma" if flags else platform.machine()
    return {"mujoco": mujoco.__version__, "libm": f"{libc or platform.system()} {version} {variant}".strip()}


def model_digest(body: Body, simulation: SimulationConfig) -> str:
    """A digest of the compiled model the engine steps for ``body`` with these settings."""
    model = build_model(body, **simulation.model_options()).model
    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()[:16]


def body_key(body: Body, simulation: SimulationConfig, models: dict | None = None) -> str:
    """The body's name, a digest of its tree and one of its compiled model: a changed body file,
    or a builder that compiles the same tree differently, is a different body.

    models: a memo of compiled-model digests by (name, tree, model options), for one process's
    cache, whose builder cannot change under it (compiling is most of a key's cost)."""
    tree = hashlib.sha256(body_file_text(body).encode()).hexdigest()[:16]
    if models is None:
        return f"{body.name}|{tree}|{model_digest(body, simulation)}"
    memo = (body.name, tree, tuple(sorted(simulation.model_options().items())))
    if memo not in models:
        models[memo] = model_digest(body, simulation)
    return f"{body.name}|{tree}|{models[memo]}"


class EpisodeCache:
    """Per-body episode terms (solutions x repeats arrays) of earlier evaluations, under ``folder``."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.hits = 0  # bodies served from disk
        self.misses = 0  # bodies simulated and stored
        self.checked = 0  # episodes re-simulated to check a file
        self.stale = 0  # files whose checked episode came out otherwise
        self._verdicts: dict[str, bool] = {}  # key -> its file's episode checked out, in this process
        self._models: dict[tuple, str] = {}  # compiled-model digests of this process (body_key's memo)

    @staticmethod
    def key(controller: Controller, params: np.ndarray, simulation: SimulationConfig, fitness: FitnessConfig,
            *, repeats: int, noise: float | None, perturb: float | None, seed: int) -> str:
        """The digest naming one evaluation's file: what the evaluation is, but the body."""
        description = json.dumps({
            "format": FORMAT, **arithmetic(),
            "controller": controller.name, **controller.sizes(),
            "params": hashlib.sha256(np.ascontiguousarray(params, np.float64).tobytes()).hexdigest(),
            "shape": list(params.shape), "simulation": settings("simulation", simulation),
            "fitness": settings("fitness", fitness),
            "repeats": repeats, "noise": noise, "perturb": perturb, "seed": seed,
        }, sort_keys=True)
        return hashlib.sha256(description.encode()).hexdigest()[:24]

    def load(self, key: str, bodies: list[Body], simulation: SimulationConfig,
             check: Callable[[Body], dict[str, np.ndarray]] | None = None,
             require: Sequence[str] = ()) -> dict[str, dict[str, np.ndarray]]:
        """Body name -> term -> array for those of ``bodies`` stored under ``key``.

        check: ``check(body)`` re-simulates the last solution's first repeat on ``body`` (term ->
        1 x 1 array); the first time this process reads the file it is called on the first body
        found, and a file whose episode differs in any bit of a stored term is stale: nothing of it
        is served. A term added to the episodes since a file was written (``check`` gives more
        terms than it holds) leaves it valid for what it holds; require: terms the caller needs, so
        that a file without one of them serves nothing (it is simulated again and rewritten whole)."""
        stored = self._read(key)
        if not stored or self._verdicts.get(key) is False:
            return {}
        names, dtypes = stored.pop("terms").tolist(), stored.pop("dtypes").tolist()
        if not set(require) <= set(names):
            return {}
        found = {}
        for body in bodies:
            stack = stored.get(body_key(body, simulation, self._models))
            if stack is not None:
                found[body.name] = {name: stack[index].astype(dtypes[index]) for index, name in enumerate(names)}
        if found and check is not None and key not in self._verdicts:
            body = next(body for body in bodies if body.name in found)
            again = check(body)
            self.checked += 1
            self._verdicts[key] = set(names) <= set(again) and all(
                np.array_equal(np.asarray(again[name], np.float64)[0, 0], stack_value, equal_nan=True)
                for name, stack_value in ((name, found[body.name][name].astype(np.float64)[-1, 0]) for name in names))
            if not self._verdicts[key]:
                self.stale += 1
                return {}
        self.hits += len(found)
        return found

    def store(self, key: str, bodies: list[tuple[Body, dict[str, np.ndarray]]], simulation: SimulationConfig,
              require: Sequence[str] = ()) -> None:
        """Add each (body, its terms) to the file of ``key`` (rewritten whole). A file older than a
        term keeps its bodies and its layout, unless it lacks a term of ``require`` (``load``
        served nothing from it): then it starts again, with every term."""
        if not bodies:
            return
        arrays = self._read(key) if self._verdicts.get(key) is not False else {}  # a stale file starts again
        first = bodies[0][1]
        names = sorted(first)
        if arrays and arrays["terms"].tolist() != names:
            held = arrays["terms"].tolist()
            if set(held) <= set(names) and set(require) <= set(held):
                names = held
            else:
                arrays = {}  # another layout of terms, or one without a required term: start the file again
        arrays["terms"] = np.array(names)
        arrays["dtypes"] = np.array([np.asarray(first[name]).dtype.str for name in names])
        for body, terms in bodies:
            arrays[body_key(body, simulation, self._models)] = np.stack([np.asarray(terms[name], dtype=np.float64) for name in names])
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
