"""The shipped models, in the package so that an installed decloco reaches them by name.

``NAME.json`` is a params file (docs/run-directory.md) and ``NAME.generations.csv`` the log of
the run it came from. ``decloco report`` writes them (the study's models, in a clone, through
the repository's ``models/`` folder); ``wave`` is the best seed of the `wave` kind on the paper's
four bodies (docs/fitness-study.md §9). Any command that reads a params file also takes one of
these names (``decloco adapt generalist --body my.json``, ``decloco evaluate generalist``).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def shipped_names() -> tuple[str, ...]:
    """The names of the shipped models, sorted."""
    return tuple(sorted(entry.name[:-5] for entry in resources.files(__name__).iterdir()
                        if entry.name.endswith(".json")))


def shipped_path(name: str) -> Path | None:
    """The file of the shipped model ``name`` (None: there is none of that name)."""
    if name not in shipped_names():
        return None
    return Path(str(resources.files(__name__).joinpath(f"{name}.json")))
