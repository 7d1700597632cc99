"""Body sets: what users type wherever bodies are named (``--bodies``, ``[run] bodies``).

A set is comma-separated tokens, expanded in order:

- ``standard``: the 22 standard bodies; ``train``: the run's training bodies (the paper's
  babya, insect, spider, ant where there is no run); ``test``: babyb, gecko; ``others``: the
  16 standard bodies in neither of the paper's sets; ``all``: train, test, then every standard body;
- ``generated:N:S``: exactly the N bodies ``decloco bodies generate --count N --seed S`` writes;
- ``gen-S-IIII``: one of them by its name, body IIII of seed S (``gen-9-0003``);
- a folder: every ``.json``/``.toml`` body file in it, by file name;
- a standard body's name or a body file;
- ``mirrored:TOKEN``: the bodies TOKEN names (any token above), each followed by its left-right
  mirror NAME-mirror (``decloco.bodies.mirrored``; a body that is its own mirror comes once);
  ``NAME-mirror``: one body's mirror;
- ``-NAME``: leave out the body called NAME (of what came before it).

A body named twice is kept once, at its first mention; two different bodies with one name
are refused, as is any token that names nothing.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from decloco.bodies.files import resolve_body
from decloco.bodies.generator import MAX_COUNT, generate_bodies, generated_body
from decloco.bodies.standard import TEST_BODIES, TRAIN_BODIES, standard_body, standard_names
from decloco.bodies.tree import MIRROR_SUFFIX, Body, BodyError, mirrored

GENERATED = re.compile(r"generated:(\d+):(\d+)")
GENERATED_BODY = re.compile(r"gen-(\d+)-(\d{4})")  # generator.body_name: gen-SEED-INDEX
KEYWORDS = ("standard", "train", "test", "others", "all")
MIRRORED = "mirrored:"


def others() -> tuple[str, ...]:
    """The standard bodies in neither of the paper's sets."""
    return tuple(name for name in standard_names() if name not in TRAIN_BODIES + TEST_BODIES)


def body_set(selection: str, training: Sequence[str] = TRAIN_BODIES) -> list[Body]:
    """The bodies ``selection`` names (see the module docstring); BodyError, one line, if any token is bad."""
    tokens = [token.strip() for token in str(selection).split(",")]
    if not any(tokens):
        raise BodyError("no bodies named: give standard, train, test, others, all, generated:N:S, "
                        "a folder, or body names, separated by commas")
    chosen: dict[str, tuple[str, Body]] = {}  # name -> (the token that named it, the body)
    for token in tokens:
        if not token:
            raise BodyError(f"bodies {selection!r}: an empty name between commas")
        if token.startswith("-"):
            name = token[1:].strip()
            if name not in chosen:
                raise BodyError(f"bodies {selection!r}: cannot leave out {name!r}, it is not among the bodies before it")
            del chosen[name]
            continue
        for body in _expand(token, training):
            if body.name not in chosen:
                chosen[body.name] = (token, body)
            elif chosen[body.name][1] != body:
                raise BodyError(f"bodies {selection!r}: {token!r} and {chosen[body.name][0]!r} are different "
                                f"bodies both called {body.name!r}")
    if not chosen:
        raise BodyError(f"bodies {selection!r}: nothing is left")
    return [body for _, body in chosen.values()]


def body_names(selection: Sequence[str]) -> tuple[str, ...]:
    """The names of the bodies a run's ``[run] bodies`` entries stand for (standard names as they are)."""
    if all(name in standard_names() for name in selection):
        return tuple(selection)
    return tuple(body.name for body in body_set(",".join(selection)))


def _training(training: Sequence[str]) -> list[Body]:
    """A run's training bodies from its ``[run] bodies`` entries (themselves set tokens)."""
    return body_set(",".join(training)) if training else []


def _expand(token: str, training: Sequence[str]) -> list[Body]:
    if token.startswith(MIRRORED):
        inner = token[len(MIRRORED):].strip()
        if not inner:
            raise BodyError(f"{token!r}: mirrored:TOKEN mirrors the bodies TOKEN names, e.g. mirrored:train")
        bodies = []
        for body in _expand(inner, training):
            twin = mirrored(body)
            bodies += [body] if twin.root == body.root else [body, twin]  # a body that is its own mirror once
        return bodies
    if token.endswith(MIRROR_SUFFIX) and not Path(token).exists() and len(token) > len(MIRROR_SUFFIX):
        return [mirrored(body) for body in _expand(token[: -len(MIRROR_SUFFIX)], training)]
    if token == "standard":
        return [standard_body(name) for name in standard_names()]
    if token == "train":
        return _training(training)
    if token == "test":
        return [standard_body(name) for name in TEST_BODIES]
    if token == "others":
        return [standard_body(name) for name in others()]
    if token == "all":
        return [*_training(training), *(standard_body(name) for name in TEST_BODIES),
                *(standard_body(name) for name in standard_names())]
    if token.startswith("generated:"):
        match = GENERATED.fullmatch(token)
        if match is None:
            raise BodyError(f"{token!r}: a generated set is generated:N:S, N bodies (1..{MAX_COUNT}) of seed S")
        if not 1 <= int(match[1]) <= MAX_COUNT:  # (generate_bodies would name bodies generate's --count)
            raise BodyError(f"{token!r}: a generated set is generated:N:S with N between 1 and {MAX_COUNT}, "
                            f"got {int(match[1])}")
        return generate_bodies(int(match[1]), int(match[2]))
    path = Path(token)
    named = GENERATED_BODY.fullmatch(token)
    if named is not None and not path.exists():
        return [generated_body(int(named[1]), int(named[2]))]
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".json", ".toml") and p.is_file())
        if not files:
            raise BodyError(f"{token}: a folder with no .json or .toml body files in it")
        return [resolve_body(str(p)) for p in files]
    return [resolve_body(token)]
