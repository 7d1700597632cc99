"""The package's layers: data flows one way, so no module imports from a layer above its own."""

from __future__ import annotations

import ast
from pathlib import Path

import decloco

PACKAGE = Path(decloco.__file__).parent
# Lowest first; a module may import from its own layer and the ones before it.
LAYERS = (
    ("errors", "atomic", "userfiles", "data", "presets"),
    ("bodies", "limits"),
    ("controllers",),
    ("simulation",),
    ("fitness",),
    ("evolution",),
    ("reporting", "benchmark"),
    ("cli",),
)


def layer_of(module: str) -> int:
    top = module.split(".")[1] if module.startswith("decloco.") else ""
    return next(index for index, names in enumerate(LAYERS) if top in names)


def imports(path: Path) -> list[str]:
    """Every decloco module ``path`` imports, at any depth (TYPE_CHECKING and lazy imports too)."""
    found = []
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("decloco."):
            found.append(node.module)
        elif isinstance(node, ast.Import):
            found += [alias.name for alias in node.names if alias.name.startswith("decloco.")]
    return found


def test_every_module_belongs_to_a_layer():
    for path in PACKAGE.rglob("*.py"):
        if path.parent != PACKAGE or path.name != "__init__.py":
            module = "decloco." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
            layer_of(module)  # StopIteration for a module no layer names


def test_no_module_imports_from_a_higher_layer():
    upward = []
    for path in PACKAGE.rglob("*.py"):
        if path.parent == PACKAGE and path.name == "__init__.py":
            continue
        module = "decloco." + ".".join(path.relative_to(PACKAGE).with_suffix("").parts)
        for imported in imports(path):
            if layer_of(imported) > layer_of(module):
                upward.append(f"{module} -> {imported}")
    assert upward == []


def test_the_check_sees_an_upward_import(tmp_path):
    # The rule above is only as good as the import scan: it must see a deferred upward import.
    source = tmp_path / "probe.py"
    source.write_text("def f():\n    from decloco.reporting.runs import load_run\n")
    assert [layer_of(name) for name in imports(source)] == [6]
