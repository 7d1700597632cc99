"""Robot bodies: the module tree, the standard bodies, generated bodies, body files and their MuJoCo models.

The package is callable: ``decloco.bodies("train,generated:10:1")`` is ``body_set(...)``, the
bodies a body set names (docs/bodies.md), as a list of ``Body``.
"""

import sys
import types

from decloco.bodies.files import load_body_file, resolve_body
from decloco.bodies.generator import generate_bodies
from decloco.bodies.layout import HingeLayout, hinge_layout
from decloco.bodies.mjcf import RobotModel, build_model, build_spec, export_xml
from decloco.bodies.sets import body_set
from decloco.bodies.standard import TEST_BODIES, TRAIN_BODIES, role, standard_body, standard_names
from decloco.bodies.tree import Body, BodyError, Module, body_from_tree, mirrored

__all__ = [
    "Body", "BodyError", "HingeLayout", "Module", "RobotModel", "TEST_BODIES", "TRAIN_BODIES", "body_from_tree", "body_set",
    "build_model", "build_spec", "export_xml", "generate_bodies", "hinge_layout", "load_body_file", "mirrored", "resolve_body",
    "role", "standard_body", "standard_names",
]


class _BodiesPackage(types.ModuleType):
    """This package, callable (the top-level API's ``decloco.bodies``)."""

    def __call__(self, selection: str = "standard", training=TRAIN_BODIES) -> list[Body]:
        """The bodies ``selection`` names: ``standard``, ``train``, ``test``, ``others``, ``all``,
        ``generated:N:S``, a folder, names or body files, ``mirrored:TOKEN``, ``-NAME``; comma-separated."""
        return body_set(selection, training)


sys.modules[__name__].__class__ = _BodiesPackage
