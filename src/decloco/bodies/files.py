"""Reading a user's body file, and resolving "a standard name or a file" to a Body.

A body file holds one entry of the reference file's shape, as JSON or TOML::

    {"tree": {"type": "core", "children": {"front": {"type": "hinge", "rotation_deg": 90,
              "children": {"attachment": {"type": "brick"}}}}}}

Core faces: front, right, back, left; brick faces: front, right, left; a hinge has one
face, attachment. ``rotation_deg`` (a multiple of 90, default 0) turns a module about the
axis of the face it hangs on. Extra top-level keys (``hinges``, ``bricks``, a ``name``) are
allowed; ``hinges`` and ``bricks``, if given, must match the tree.
"""

from __future__ import annotations

import json
import tomllib
from pathlib import Path

from decloco.bodies.standard import standard_body, standard_names
from decloco.bodies.tree import Body, BodyError, body_from_tree


def load_body_file(path: str | Path) -> Body:
    """Parse and check a body file; BodyError (one line, naming the place) if it is malformed."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as error:
        raise BodyError(f"{path}: cannot read the body file ({error.strerror or error})") from None
    try:
        data = tomllib.loads(text) if path.suffix.lower() == ".toml" else json.loads(text)
    except json.JSONDecodeError as error:
        raise BodyError(f"{path}: not valid JSON (line {error.lineno}, column {error.colno}: {error.msg})") from None
    except tomllib.TOMLDecodeError as error:
        raise BodyError(f"{path}: not valid TOML ({error})") from None
    if not isinstance(data, dict) or "tree" not in data:
        raise BodyError(f"{path}: expected an object with a \"tree\" key holding the core module")
    name = str(data.get("name") or path.stem)
    body = body_from_tree(name, data["tree"], where=f"{path}: tree")
    for key, actual in (("hinges", body.num_hinges), ("bricks", body.num_bricks)):
        if key in data and data[key] != actual:
            raise BodyError(f"{path}: {key}: the file says {data[key]!r} but the tree has {actual}")
    return body


def resolve_body(name_or_path: str) -> Body:
    """A standard body by name, or a body file by path; BodyError if it is neither."""
    if name_or_path in standard_names():
        return standard_body(name_or_path)
    path = Path(name_or_path)
    if path.suffix.lower() in (".json", ".toml") or path.exists():
        return load_body_file(path)
    raise BodyError(
        f"unknown body {name_or_path!r}: not a standard body (see 'decloco bodies list') nor a .json/.toml body file"
    )
