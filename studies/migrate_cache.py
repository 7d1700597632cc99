"""One-off: carry studies/cache/ over to the episode cache's format 2 (code and model digests in
its keys) without re-simulating 2,000 body evaluations, and check that this is sound.

Format 1 keyed a body's episodes by the evaluation's settings, decloco's version string and the
body's tree only. Format 2 adds a digest of the episode code and of each compiled model, so every
format-1 entry misses. This script runs `load_study` on the manifest with a cache that, on a miss,
looks the evaluation up under its format-1 key; before taking a file's entries it re-simulates one
of that file's bodies with today's code and requires the same bits (the code that made format 1's
episodes and today's give identical episodes: checked here, not assumed). A file whose body comes
out different is stale: its entries are simulated afresh instead (and the script says so).
Entries carried over are written under the format-2 key; the format-1 files are then deleted.

    .venv/bin/python studies/migrate_cache.py studies/study.toml
"""

from __future__ import annotations

import hashlib
import json
import sys
from dataclasses import asdict
from pathlib import Path

import mujoco
import numpy as np

from decloco.bodies.generator import body_file_text
from decloco.reporting import evaluation
from decloco.reporting.episode_cache import EpisodeCache
from decloco.reporting.study import load_study


def old_key(controller, params, simulation, fitness, *, repeats, noise, perturb, seed) -> str:
    description = json.dumps({
        "format": 1, "decloco": "0.1.0", "mujoco": mujoco.__version__,
        "controller": controller.name, "params": hashlib.sha256(np.ascontiguousarray(params, np.float64)
                                                                .tobytes()).hexdigest(),
        "shape": list(params.shape), "simulation": asdict(simulation), "fitness": asdict(fitness),
        "repeats": repeats, "noise": noise, "perturb": perturb, "seed": seed,
    }, sort_keys=True)
    return hashlib.sha256(description.encode()).hexdigest()[:24]


def old_body_key(body) -> str:
    return f"{body.name}|{hashlib.sha256(body_file_text(body).encode()).hexdigest()[:16]}"


class MigratingCache(EpisodeCache):
    def __init__(self, folder):
        super().__init__(folder)
        self.verified: set[str] = set()
        self.stale: set[str] = set()
        self.carried = 0
        self.old_files: set[str] = set()

    def key(self, controller, params, simulation, fitness, *, repeats, noise, perturb, seed, code):
        self._call = dict(controller=controller, params=params, simulation=simulation, fitness=fitness,
                          repeats=repeats, noise=noise, perturb=perturb, seed=seed)
        self._old = old_key(controller, params, simulation, fitness, repeats=repeats, noise=noise,
                            perturb=perturb, seed=seed)
        return super().key(controller, params, simulation, fitness, repeats=repeats, noise=noise, perturb=perturb,
                           seed=seed, code=code)

    def load(self, key, bodies, simulation):
        found = super().load(key, bodies, simulation)
        missing = [body for body in bodies if body.name not in found]
        stored = self._read(self._old) if missing else {}
        if not stored:
            return found
        self.old_files.add(self._old)
        names, dtypes = stored.pop("terms").tolist(), stored.pop("dtypes").tolist()
        carried = []
        for body in missing:
            stack = stored.get(old_body_key(body))
            if stack is not None:
                carried.append((body, {name: stack[i].astype(dtypes[i]) for i, name in enumerate(names)}))
        if not carried:
            return found
        if self._old in self.stale:
            return found  # its episodes are not today's: simulated afresh by the caller
        if self._old not in self.verified:
            body, terms = min(carried, key=lambda item: item[0].num_hinges)
            call = self._call
            fresh = evaluation._simulate(call["controller"], call["params"], [body], simulation, call["fitness"],
                                         call["repeats"], call["noise"], call["perturb"], call["seed"], 1)[body.name]
            differ = [name for name in names if not np.array_equal(np.asarray(fresh[name]), terms[name])]
            if differ:
                worst = max(float(np.max(np.abs(np.asarray(fresh[name], float) - terms[name]))) for name in differ)
                print(f"STALE {self._old}: {call['controller'].name} on {body.name}, {call['simulation'].seconds} s, "
                      f"repeats {call['repeats']}: {', '.join(differ)} differ (max {worst:.3g}); simulated afresh",
                      flush=True)
                self.stale.add(self._old)
                return found
            self.verified.add(self._old)
            print(f"verified {self._old} on {body.name} (bit-identical)", flush=True)
        self.store(key, carried, simulation)
        self.misses -= len(carried)
        self.carried += len(carried)
        self.hits += len(carried)
        return {**found, **{body.name: terms for body, terms in carried}}


if __name__ == "__main__":
    manifest = Path(sys.argv[1])
    cache = MigratingCache(manifest.parent / "cache")
    before = {path.stem for path in cache.folder.glob("*.npz")}
    load_study(manifest, threads=1, cache=cache)
    for stem in cache.old_files:
        (cache.folder / f"{stem}.npz").unlink()
    left = before - cache.old_files - {path.stem for path in cache.folder.glob("*.npz")}
    print(f"carried {cache.carried} body evaluations from {len(cache.old_files)} format-1 files "
          f"({len(cache.verified)} re-simulated and bit-identical; {len(cache.stale)} stale, simulated afresh); "
          f"simulated {cache.misses}; "
          f"unread format-1 files: {len(before & {p.stem for p in cache.folder.glob('*.npz')} - cache.old_files)}")
