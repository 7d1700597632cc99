"""Episodes that do not depend on the CPU (decloco.portable; docs/install.md, "Across machines").

numpy chooses its transcendental loops and OpenBLAS its kernels by the CPU's features; an
episode computed with them has other last bits on another CPU, and a chaotic gait another
distance. The episodes' arithmetic avoids both: these tests check the functions' values against
numpy's, and the bits of a small evaluation (every registered kind, both measures, two bodies,
tests/machine_bits.py) under every numpy CPU-feature mask and every OpenBLAS kernel this machine
can run, each in a fresh process.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from decloco import portable

WORKER = Path(__file__).with_name("machine_bits.py")


def _ulps(ours: np.ndarray, numpys: np.ndarray) -> float:
    scale = np.spacing(np.maximum(np.abs(ours), np.abs(numpys)))
    return float(np.max(np.abs(ours - numpys) / np.where(scale == 0, 5e-324, scale)))


RNG = np.random.default_rng(7)
RANGES = {
    "sin": np.concatenate([RNG.uniform(-10, 10, 200_000), RNG.uniform(-4e3, 4e3, 50_000), RNG.normal(0, 1e-6, 1000)]),
    "cos": np.concatenate([RNG.uniform(-10, 10, 200_000), RNG.uniform(-4e3, 4e3, 50_000)]),
    "tanh": np.concatenate([RNG.uniform(-3, 3, 200_000), RNG.normal(0, 1e-4, 1000), RNG.uniform(-400, 400, 5000),
                            [0.625, -0.625, 0.6249999999999999]]),
    "exp": np.concatenate([RNG.uniform(-40, 40, 200_000), RNG.uniform(-700, 700, 5000)]),
}


@pytest.mark.parametrize("name", sorted(RANGES))
def test_each_function_is_numpys_to_two_ulps(name):
    x = RANGES[name]
    ours, numpys = getattr(portable, name)(x), getattr(np, name)(x)
    assert _ulps(ours, numpys) <= 2.0
    # exact where exactness is expected
    assert getattr(portable, name)(np.array([0.0]))[0] == getattr(np, name)(0.0)


def test_arctan2_is_numpys_to_two_ulps_with_its_quadrants_and_signed_zeros():
    y, x = RNG.normal(size=200_000), RNG.normal(size=200_000)
    assert _ulps(portable.arctan2(y, x), np.arctan2(y, x)) <= 2.0
    for yy in (0.0, -0.0, 1.0, -1.0):
        for xx in (0.0, -0.0, 2.0, -2.0):
            ours, numpys = portable.arctan2(yy, xx), np.arctan2(yy, xx)
            assert ours == numpys and np.signbit(ours) == np.signbit(numpys), (yy, xx)


def test_non_finite_inputs_come_out_as_numpys_do_and_silently():
    special = np.array([np.nan, np.inf, -np.inf])
    for name in ("sin", "cos", "tanh", "exp"):
        with np.errstate(all="ignore"):
            numpys = getattr(np, name)(special)
        with np.errstate(all="raise"):  # a diverged episode's NaN must not raise or warn
            np.testing.assert_array_equal(getattr(portable, name)(special), numpys)


def test_contract_sums_in_one_order_whatever_blas_would_do():
    a, b = RNG.normal(size=(6, 5, 21)), RNG.normal(size=(6, 21))
    np.testing.assert_allclose(portable.contract("ehk,ek->eh", a, b), (a @ b[..., None])[..., 0], rtol=1e-13)
    # the same bits as an explicit sum along k, in k's order
    explicit = np.zeros((6, 5))
    for k in range(21):
        explicit = explicit + a[..., k] * b[:, None, k]
    np.testing.assert_array_equal(portable.contract("ehk,ek->eh", a, b), explicit)


def _features() -> list[str]:
    from numpy._core._multiarray_umath import __cpu_dispatch__, __cpu_features__

    return [name for name in __cpu_dispatch__ if __cpu_features__.get(name)]


# OpenBLAS kernels by the CPU flags they need (/proc/cpuinfo)
KERNELS = {"Prescott": (), "Nehalem": (), "Sandybridge": ("avx",), "Haswell": ("avx2", "fma"),
           "SkylakeX": ("avx512f",)}


def _cpu_flags() -> set[str]:
    info = Path("/proc/cpuinfo")
    lines = info.read_text().splitlines() if info.exists() else []
    return {flag for line in lines if line.startswith("flags") for flag in line.split(":", 1)[1].split()}


def _masks() -> list[dict[str, str]]:
    """The environments to compare: each dispatched numpy feature this CPU has switched off in
    turn with everything above it, and each OpenBLAS kernel this CPU can run but the one numpy
    chose (threadpoolctl names it), which the run as found covers."""
    from threadpoolctl import threadpool_info

    features = _features()
    masks = [{}]
    for index in range(len(features)):
        masks.append({"NPY_DISABLE_CPU_FEATURES": " ".join(features[index:])})
    chosen = {str(pool.get("architecture", "")).lower() for pool in threadpool_info()}
    flags = _cpu_flags()
    for kernel, needs in KERNELS.items():
        if kernel.lower() not in chosen and all(flag in flags for flag in needs):
            masks.append({"OPENBLAS_CORETYPE": kernel})
    return masks


def _digest(extra: dict[str, str]) -> str:
    done = subprocess.run([sys.executable, str(WORKER)], capture_output=True, text=True, timeout=600,
                          env={**os.environ, **extra})
    assert done.returncode == 0, (extra, done.stderr[-2000:])
    return done.stdout.strip()


def test_an_evaluation_has_the_same_bits_under_every_cpu_feature_mask_and_blas_kernel():
    masks = _masks()
    assert len(masks) >= 4  # as found, and at least three others: else it would test nothing
    digests = {" ".join(f"{k}={v}" for k, v in mask.items()) or "as found": _digest(mask) for mask in masks}
    assert len(set(digests.values())) == 1, digests


def test_an_episode_has_the_same_bits_alone_and_in_a_batch():
    """What the episode cache's check re-simulates (one episode of a stored evaluation) must be
    that episode bit for bit: no kind's arithmetic may depend on the batch's size."""
    from decloco.bodies import build_model, standard_body
    from decloco.controllers import controller_names, make_controller, random_params
    from decloco.simulation import Engine, SimulationConfig

    robot = build_model(standard_body("spider"))
    with Engine([robot], config=SimulationConfig(seconds=0.5), threads=1) as engine:
        for name in controller_names():
            controller = make_controller(name)
            params = random_params(controller, 5, seed=3) * 2.0 if controller.num_params else np.zeros((5, 0))
            batch, alone = engine.run(controller, params)[0], engine.run(controller, params[2:3])[0]
            np.testing.assert_array_equal(alone.core_end[0], batch.core_end[2], err_msg=name)


def test_a_committed_report_regenerates_from_the_committed_cache_with_nothing_simulated(run_cli, tmp_path,
                                                                                      monkeypatch):
    """studies/machines.toml: every episode of its page is in studies/cache/, made on the machine
    that committed it. On this machine (any x86-64 with the lock's versions) the report reads
    them all, each file's checked episode comes out bit for bit, and the page is the same bytes."""
    root = Path(__file__).resolve().parent.parent
    studies = root / "studies"
    monkeypatch.chdir(root)  # the page names its manifest as typed
    out = tmp_path / "machines.md"
    code, stdout, stderr = run_cli("report", "studies/machines.toml", "--out", str(out),
                                   "--models", str(tmp_path / "models"), "--threads", "1")
    assert code == 0, stderr
    assert "0 stale), 0 simulated" in stdout and "(0 files checked" not in stdout
    assert out.read_bytes() == (studies / "machines.md").read_bytes()


def test_docs_results_is_the_studys_report_regenerated_from_the_committed_cache(run_cli, tmp_path, monkeypatch):
    """docs/results.md is one report's output, not a splice: ``decloco report studies/study.toml``
    on this machine reads every episode from studies/cache/ (each file's checked episode bit for
    bit), simulates none, and writes the committed page byte for byte, its figures and models too."""
    root = Path(__file__).resolve().parent.parent
    monkeypatch.chdir(root)
    out, models = tmp_path / "docs" / "results.md", tmp_path / "models"
    code, stdout, stderr = run_cli("report", "studies/study.toml", "--out", str(out), "--models", str(models),
                                   "--threads", "1")
    assert code == 0, stderr
    assert "0 stale), 0 simulated" in stdout and "(0 files checked" not in stdout
    assert out.read_text() == (root / "docs" / "results.md").read_text()
    for model in sorted(models.iterdir()):  # the models it ships are the committed ones
        assert model.read_bytes() == (root / "models" / model.name).read_bytes(), model.name
