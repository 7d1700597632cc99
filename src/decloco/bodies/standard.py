"""The 22 Revolve2 v1 standard bodies, and the paper's training and test sets."""

from __future__ import annotations

import json
from collections.abc import Sequence
from functools import cache
from importlib import resources

from decloco.bodies.tree import Body, body_from_tree

TRAIN_BODIES = ("babya", "insect", "spider", "ant")
TEST_BODIES = ("babyb", "gecko")


@cache
def _reference() -> dict:
    text = resources.files("decloco.data").joinpath("revolve2_v1_bodies.json").read_text()
    return json.loads(text)


def standard_names() -> tuple[str, ...]:
    """Names of the standard bodies, in the reference file's order."""
    return tuple(_reference())


def standard_body(name: str) -> Body:
    """One standard body by name (KeyError if there is none)."""
    return body_from_tree(name, _reference()[name]["tree"], where=f"{name}: tree")


def reference_counts(name: str) -> tuple[int, int]:
    """(hinges, bricks) of a standard body as the reference file states them."""
    entry = _reference()[name]
    return entry["hinges"], entry["bricks"]


def role(name: str, training: Sequence[str] = TRAIN_BODIES) -> str:
    """'train' for a body of ``training`` (default: the paper's training set), 'test' for the
    paper's test bodies, else 'other'."""
    if name in training:
        return "train"
    if name in TEST_BODIES:
        return "test"
    return "other"
