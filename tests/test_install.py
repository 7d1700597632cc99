"""What an install promises (docs/install.md): ranges in the package that admit the lock make setup
installs, and the commands that only measure (evaluate, render, bodies) running where torch,
EvoTorch and Ray cannot even be imported."""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]
TRAINING_ONLY = ("torch", "evotorch", "ray")

# A finder that refuses the training packages, installed before anything is imported.
BLOCKER = f"""
import importlib.abc, sys
class Refuse(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {TRAINING_ONLY!r}:
            raise ImportError(f"{{name}} is refused in this test")
sys.meta_path.insert(0, Refuse())
from decloco.cli import main
main(sys.argv[1:])
"""


def locked() -> dict[str, Version]:
    versions = {}
    for line in (ROOT / "constraints.txt").read_text().splitlines():
        if line.strip() and not line.startswith("#"):
            name, version = line.split("==")
            versions[re.sub(r"[-_.]+", "-", name.lower())] = Version(version)
    return versions


def test_the_packages_ranges_admit_every_locked_version():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    lock = locked()
    requirements = [Requirement(text) for text in project["dependencies"]]
    requirements += [Requirement(text) for extra in project["optional-dependencies"].values() for text in extra]
    for requirement in requirements:
        name = re.sub(r"[-_.]+", "-", requirement.name.lower())
        assert name in lock, f"{requirement} is not in constraints.txt"
        assert requirement.specifier.contains(lock[name], prereleases=True), f"{requirement} refuses the lock's {lock[name]}"
    assert not any(spec.operator == "==" for requirement in requirements if requirement.name in ("torch", "numpy")
                   for spec in requirement.specifier)  # ranges, so another torch is not replaced
    python = project["requires-python"]
    assert Requirement(f"python{python}").specifier.contains("3.12") and "<3.12" not in python


@pytest.mark.parametrize("args", [
    ["bodies", "list"],
    ["evaluate", "generalist", "--bodies", "spider", "--repeats", "2", "--seconds", "0.3", "--threads", "1"],
    ["render", "generalist", "--body", "gecko", "-o", "{tmp}/g.gif", "--seconds", "0.2", "--size", "32x24"],
])
def test_measuring_commands_run_where_torch_evotorch_and_ray_cannot_be_imported(tmp_path, args):
    args = [arg.replace("{tmp}", str(tmp_path)) for arg in args]
    done = subprocess.run([sys.executable, "-c", BLOCKER, *args], capture_output=True, text=True, cwd=tmp_path,
                          env={**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Traceback" not in done.stderr


def test_the_blocker_does_refuse_training():
    done = subprocess.run([sys.executable, "-c", BLOCKER, "train", "--preset", "smoke", "--out", "/nonexistent/x"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode != 0 and "refused in this test" in done.stderr


ROOT = Path(__file__).resolve().parent.parent


def _gpu_sh(tmp_path: Path, *args: str, tree: Path | None = None) -> subprocess.CompletedProcess:
    """benchmarks/gpu.sh run from a copy of the script in ``tree`` (a folder standing for the
    working tree a device command gets), with its store and results under tmp_path."""
    tree = tree or tmp_path / "tree"
    (tree / "benchmarks").mkdir(parents=True, exist_ok=True)
    (tree / "benchmarks" / "gpu.sh").write_bytes((ROOT / "benchmarks" / "gpu.sh").read_bytes())
    return subprocess.run(["bash", str(tree / "benchmarks" / "gpu.sh"), *args], capture_output=True, text=True,
                          timeout=60, env={**os.environ, "GPU_STORE": str(tmp_path / "store"),
                                           "OUT": str(tmp_path / "out"), "GPU_PYTHON": "false"})


def test_the_gpu_script_receives_parts_and_refuses_in_one_line_until_every_part_is_there(tmp_path):
    """The offline GPU machine's script (docs/gpu.md): parts arrive one call at a time, chunks are
    joined and checked against the manifest, and a missing or damaged part stops it before
    anything is installed (GPU_PYTHON=false: any install or import would fail otherwise)."""
    import hashlib

    assert _gpu_sh(tmp_path, "nonsense").returncode == 2
    whole = os.urandom(3000)
    manifest = f"{hashlib.sha256(whole).hexdigest()}  big-1.0-py3-none-any.whl\n"
    trees = []
    for index, chunk in enumerate((whole[:2000], whole[2000:])):
        part = tmp_path / f"tree{index}" / ".gpu" / f"part-{index + 1}"
        part.mkdir(parents=True)
        (part / "MANIFEST").write_text(manifest)
        (part / "PARTS").write_text("2\n")
        (part / f"big-1.0-py3-none-any.whl.chunk-{index:03d}").write_bytes(chunk)
        trees.append(part.parent.parent)
    refused = _gpu_sh(tmp_path, "install", tree=tmp_path / "empty")
    assert refused.returncode == 3 and len(refused.stderr.strip().splitlines()) == 1 and "no parts" in refused.stderr
    assert _gpu_sh(tmp_path, "receive", tree=trees[0]).returncode == 0
    half = _gpu_sh(tmp_path, "install", tree=tmp_path / "empty")
    assert half.returncode == 3 and "receive every part" in half.stderr.strip().splitlines()[-1]
    assert _gpu_sh(tmp_path, "receive", tree=trees[1]).returncode == 0
    joined = _gpu_sh(tmp_path, "install", tree=tmp_path / "empty")
    assert (tmp_path / "store" / "files" / "big-1.0-py3-none-any.whl").read_bytes() == whole
    assert joined.returncode == 4  # checked and joined; the install itself is GPU_PYTHON's (false here)
    (tmp_path / "store" / "files" / "big-1.0-py3-none-any.whl.chunk-001").write_bytes(b"damaged")
    (tmp_path / "store" / "files" / "big-1.0-py3-none-any.whl").unlink()
    assert _gpu_sh(tmp_path, "install", tree=tmp_path / "empty").returncode == 3
