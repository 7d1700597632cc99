"""The package's layers: data flows one way, so no module imports from a layer above its own."""

from __future__ import annotations

import ast
from pathlib import Path

import decloco

PACKAGE = Path(decloco.__file__).parent
# Lowest first; a module may import from its own layer and the ones before it.
LAYERS = (
    ("errors", "atomic", "userfiles", "portable", "data", "presets", "models"),
    ("bodies", "limits"),
    ("controllers",),
    ("simulation",),
    ("fitness",),
    ("evolution",),
    ("reporting", "benchmark", "trackers"),
    ("cli", "__main__", "api"),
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


def module_graph() -> dict[str, set[str]]:
    """Every decloco module and the decloco modules it imports (packages as their __init__)."""
    modules = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE).with_suffix("").parts
        name = ".".join(("decloco",) + (parts[:-1] if parts[-1] == "__init__" else parts))
        modules[name] = path
    graph = {}
    for name, path in modules.items():
        found = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.module.startswith("decloco"):
                # ``from decloco.bodies import geometry`` imports the submodule, not the package's __init__
                submodules = {f"{node.module}.{alias.name}" for alias in node.names} & set(modules)
                found |= submodules or {node.module}
            elif isinstance(node, ast.Import):
                found |= {alias.name for alias in node.names if alias.name.startswith("decloco")}
        graph[name] = {imported for imported in found if imported in modules and imported != name}
    return graph


def test_no_two_modules_import_each_other_at_any_depth():
    """No import circles, lazy and TYPE_CHECKING imports included (a circle means two modules
    that are one: simulation's factory and warp_engine, reporting's study, claims and markdown
    were, until their shared pieces moved below them)."""
    graph = module_graph()
    circles = []
    for start in graph:
        stack, seen = [(start, (start,))], set()
        while stack:
            module, path = stack.pop()
            for imported in graph[module]:
                if imported == start:
                    circles.append(" -> ".join(path + (start,)))
                elif imported not in seen and not imported.startswith(start + "."):
                    seen.add(imported)
                    stack.append((imported, path + (imported,)))
    assert sorted(circles) == []
