"""Episodes already simulated, kept on disk so a report re-runs only what is new.

A study's report re-runs every run's best solution on dozens of bodies, 16 episodes each: tens
of millions of physics steps. Adding a group or a seed should not pay for the others again. A
body's episodes are a pure function of what the key holds, and do not depend on the other
bodies evaluated with them (``evaluation``: draws from seed, repeat and body name). The key is
built from what the episodes really depend on, so a stale entry cannot be served:

- the evaluation: the controller kind and its parameters, the simulation and fitness settings,
  the repeats and their perturbation, the seed, the MuJoCo version;
- the code that makes episodes (``code_digest``): the engines, the perturbation draws, the
  fitness, the MJCF builder and the hinge layout, read as their syntax trees without comments
  or docstrings, plus every method of the controller's own classes and the evaluation's
  simulate step, taken from the live objects;
- per body (``body_key``): its name, a digest of its tree, and a digest of the exact compiled
  model the engine steps (MuJoCo's binary model of ``build_model`` with these settings), so a
  changed friction, mass or solver option is another body;
- the machine's arithmetic (``machine``): numpy's version, the CPU features its loops dispatch
  on, and the BLAS library and kernel family it runs. The same code gives other last bits on
  another CPU (measured: MLP-4's batched matrix products on an AVX-512 machine's OpenBLAS kernel
  against this AMD EPYC's), and a chaotic episode turns last bits into centimetres.

Each evaluation's key names one file, ``KEY.npz``, holding every body it has seen: one array
``BODY|TREE|MODEL`` per body (terms x solutions x repeats, float64) and the term names and
dtypes. Files are written whole (``atomic``); a file that does not read back is ignored and
rewritten. ``hits`` and ``misses`` count the bodies read and simulated.
"""

from __future__ import annotations

import ast
import dataclasses
import functools
import hashlib
import importlib
import inspect
import io
import json
import textwrap
import zipfile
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

FORMAT = 2  # 2: keys hold the code and compiled-model digests
# The modules whose code decides what an episode gives (reporting's own simulate step is added
# by ``evaluation``, the controller's classes from the object itself).
EPISODE_MODULES = (
    "decloco.bodies.geometry", "decloco.bodies.mjcf", "decloco.bodies.layout", "decloco.bodies.tree",
    "decloco.controllers.networks", "decloco.simulation.engine", "decloco.simulation.warp_engine",
    "decloco.simulation.perturbation", "decloco.fitness",
)


def _normalised(source: str) -> str:
    """The syntax tree of ``source`` without docstrings and without methods that only describe an
    object (``__repr__``, ``__str__``, ``_repr_*_``): comments, layout and how a notebook shows
    a body never change it."""
    tree = ast.parse(textwrap.dedent(source))
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            node.body = [item for item in node.body if not _describes(item)] or [ast.Pass()]
        body = getattr(node, "body", None)
        if (isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef)) and body
                and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant)
                and isinstance(body[0].value.value, str)):
            node.body = body[1:] or [ast.Pass()]
    return ast.dump(tree)


def _describes(item: ast.stmt) -> bool:
    return isinstance(item, ast.FunctionDef) and (item.name in ("__repr__", "__str__")
                                                  or (item.name.startswith("_repr_") and item.name.endswith("_")))


@functools.lru_cache(maxsize=None)
def _module_digest(name: str) -> str:
    module = importlib.import_module(name)
    return hashlib.sha256(_normalised(Path(module.__file__).read_text()).encode()).hexdigest()


def _object_source(thing) -> str | None:
    """The normalised source of a function, or None where there is none to read (a builtin, or
    a dataclass's generated __init__ and __eq__, which its fields already describe). Never a
    repr: a code object's repr holds its address, which differs from process to process."""
    try:
        return _normalised(inspect.getsource(thing))
    except (OSError, TypeError):
        return None


def code_digest(controller, *functions) -> str:
    """A digest of the code that produces episodes: ``EPISODE_MODULES``, every method and class
    attribute defined on the controller's classes (its MRO, so a subclass or a patched method
    counts), and ``functions`` (the caller's own simulate step)."""
    parts = [_module_digest(name) for name in EPISODE_MODULES]
    for cls in type(controller).__mro__:
        if cls is object:
            continue
        for attribute, value in sorted(vars(cls).items()):
            if callable(value) or isinstance(value, (property, staticmethod, classmethod)):
                source = _object_source(getattr(value, "fget", value))
                if source is not None:
                    parts.append(f"{cls.__qualname__}.{attribute}:{source}")
            elif not attribute.startswith("__"):
                parts.append(f"{cls.__qualname__}.{attribute}={value!r}")
        fields = getattr(cls, "__dataclass_fields__", {})
        parts += [f"{cls.__qualname__} field {name}: "
                  f"{'required' if field.default is dataclasses.MISSING else repr(field.default)}"
                  for name, field in sorted(fields.items())]
    parts += [_object_source(function) or repr(function) for function in functions]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()


@functools.lru_cache(maxsize=None)
def machine() -> dict:
    """What the same code may compute differently on another machine (module docstring)."""
    from numpy._core._multiarray_umath import __cpu_features__
    from threadpoolctl import threadpool_info

    np.ones((2, 2)) @ np.ones((2, 2))  # numpy loads its BLAS on first use: it must be listed either way
    blas = sorted(f"{info.get('internal_api')} {info.get('version')} {info.get('architecture')}"
                  for info in threadpool_info() if info.get("user_api") == "blas"
                  and "numpy" in str(info.get("filepath", "")))  # numpy's own, not torch's
    return {"numpy": np.__version__, "cpu": sorted(name for name, on in __cpu_features__.items() if on),
            "blas": blas}


def model_digest(body: Body, simulation: SimulationConfig) -> str:
    """A digest of the compiled model the engine steps for ``body`` with these settings."""
    model = build_model(body, **simulation.model_options()).model
    buffer = np.empty(mujoco.mj_sizeModel(model), dtype=np.uint8)
    mujoco.mj_saveModel(model, None, buffer)
    return hashlib.sha256(buffer.tobytes()).hexdigest()[:16]


def body_key(body: Body, simulation: SimulationConfig) -> str:
    """The body's name, a digest of its tree and one of its compiled model: a changed body file,
    or a builder that compiles the same tree differently, is a different body."""
    tree = hashlib.sha256(body_file_text(body).encode()).hexdigest()[:16]
    return f"{body.name}|{tree}|{model_digest(body, simulation)}"


class EpisodeCache:
    """Per-body episode terms (solutions x repeats arrays) of earlier evaluations, under ``folder``."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.hits = 0  # bodies served from disk
        self.misses = 0  # bodies simulated and stored

    @staticmethod
    def key(controller: Controller, params: np.ndarray, simulation: SimulationConfig, fitness: FitnessConfig,
            *, repeats: int, noise: float | None, perturb: float | None, seed: int, code: str) -> str:
        """The digest naming one evaluation's file: everything its episodes depend on but the body
        (``code``: ``code_digest`` of the controller and the caller's simulate step)."""
        description = json.dumps({
            "format": FORMAT, "mujoco": mujoco.__version__, "code": code, "machine": machine(),
            "controller": controller.name, **controller.sizes(),
            "params": hashlib.sha256(np.ascontiguousarray(params, np.float64).tobytes()).hexdigest(),
            "shape": list(params.shape), "simulation": asdict(simulation), "fitness": asdict(fitness),
            "repeats": repeats, "noise": noise, "perturb": perturb, "seed": seed,
        }, sort_keys=True)
        return hashlib.sha256(description.encode()).hexdigest()[:24]

    def load(self, key: str, bodies: list[Body], simulation: SimulationConfig) -> dict[str, dict[str, np.ndarray]]:
        """Body name -> term -> array for those of ``bodies`` stored under ``key``."""
        stored = self._read(key)
        if not stored:
            return {}
        names, dtypes = stored.pop("terms").tolist(), stored.pop("dtypes").tolist()
        found = {}
        for body in bodies:
            stack = stored.get(body_key(body, simulation))
            if stack is not None:
                found[body.name] = {name: stack[index].astype(dtypes[index]) for index, name in enumerate(names)}
        self.hits += len(found)
        return found

    def store(self, key: str, bodies: list[tuple[Body, dict[str, np.ndarray]]], simulation: SimulationConfig) -> None:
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
            arrays[body_key(body, simulation)] = np.stack([np.asarray(terms[name], dtype=np.float64) for name in names])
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
