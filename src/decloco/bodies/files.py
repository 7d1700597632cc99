"""Reading a user's body file, and resolving "a standard name or a file" to a Body.

A body file holds one entry of the reference file's shape, as JSON or TOML::

    {"tree": {"type": "core", "children": {"front": {"type": "hinge", "rotation_deg": 90,
              "children": {"attachment": {"type": "brick"}}}}}}

Core faces: front, right, back, left; brick faces: front, right, left; a hinge has one
face, attachment. ``rotation_deg`` (a multiple of 90, default 0) turns a module about the
axis of the face it hangs on. The optional top-level keys ``hinges`` and ``bricks`` must match
the tree; any other top-level key is refused. The body's name is ``name`` if given (a non-empty
string), else the file's stem; it may not be a standard body's name (``spider.json`` is
refused), so a body from a file never takes the place or the train/test role of a standard body.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from decloco.bodies.standard import standard_body, standard_names
from decloco.bodies.tree import MAX_DEPTH, Body, BodyError, body_from_tree
from decloco.errors import UserError
from decloco.userfiles import read_user_text

TOP_LEVEL_KEYS = ("tree", "name", "hinges", "bricks")


def load_body_file(path: str | Path) -> Body:
    """Parse and check a body file; BodyError (one line, naming the place) if it is malformed."""
    path = Path(path)
    try:
        text = read_user_text(path, "body file")
    except UserError as error:
        raise BodyError(str(error)) from None
    try:
        data = tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)
    except json.JSONDecodeError as error:
        raise BodyError(f"{path}: not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})") from None
    except tomllib.TOMLDecodeError as error:
        raise BodyError(f"{path}: not valid TOML ({error})") from None
    except RecursionError:
        raise BodyError(f"{path}: nested too deep to read (a body may be at most {MAX_DEPTH} modules deep)") from None
    if not isinstance(data, dict) or "tree" not in data:
        raise BodyError(f"{path}: expected an object with a \"tree\" key holding the core module")
    unknown = [key for key in data if key not in TOP_LEVEL_KEYS]
    if unknown:
        raise BodyError(f"{path}: unknown top-level key {unknown[0]!r} (allowed: {', '.join(TOP_LEVEL_KEYS)})")
    name = data.get("name", path.stem)
    if not isinstance(name, str) or not name.strip():
        raise BodyError(f"{path}: name must be a non-empty string, got {name!r}")
    if any(char in name for char in "/\\\0") or name.strip() in (".", ".."):
        # names become file names (a run's gait video, a default run directory): no path in them
        raise BodyError(f"{path}: name {name!r} is not a plain name: a body's name names files (a run's "
                        "gait-NAME.mp4), so it holds no '/' or '\\' and is not '.' or '..'")
    if name in standard_names():
        source = "its \"name\"" if "name" in data else "the file's name"
        raise BodyError(f"{path}: {source} makes it {name!r}, the name of a standard body; give the file body "
                        "another name (rename the file or set \"name\"), so it cannot be taken for that body")
    body = body_from_tree(name, data["tree"], where=f"{path}: tree")
    for key, actual in (("hinges", body.num_hinges), ("bricks", body.num_bricks)):
        if key not in data:
            continue
        if isinstance(data[key], bool) or not isinstance(data[key], int):
            raise BodyError(f"{path}: {key} must be a whole number (the tree has {actual}), got {data[key]!r}")
        if data[key] != actual:
            raise BodyError(f"{path}: {key}: the file says {data[key]!r} but the tree has {actual}")
    return body


def resolve_body(name_or_path: str) -> Body:
    """A standard body by name, or a body file by path; BodyError if it is neither."""
    if not name_or_path.strip():
        raise BodyError("no body given: name a standard body (see 'decloco bodies list') or a .json/.toml body file")
    if name_or_path in standard_names():
        return standard_body(name_or_path)
    path = Path(name_or_path)
    if path.suffix.lower() in (".json", ".toml") or path.exists():
        return load_body_file(path)
    raise BodyError(
        f"unknown body {name_or_path!r}: not a standard body (see 'decloco bodies list') nor a .json/.toml body file"
    )
