"""``decloco demo`` runs the whole pipeline: train, evaluate, plot, film."""

from __future__ import annotations

import json

import imageio.v3 as iio


def test_demo_with_the_smoke_preset_leaves_every_artefact(run_cli, tmp_path):
    out = tmp_path / "demo"
    code, stdout, stderr = run_cli("demo", "--preset", "smoke", "--out", str(out), "--threads", "2")
    assert code == 0, stderr
    for name in ("best.json", "generations.csv", "config.toml", "evaluation.json", "gecko.mp4"):
        assert (out / name).is_file(), name
    evaluation = json.loads((out / "evaluation.json").read_text())
    assert len(evaluation["bodies"]) == 22
    assert (out / "figures" / "fig8_ablation.png").stat().st_size > 0
    assert len(list((out / "figures").rglob("*.png"))) >= 5
    assert len(iio.imread(out / "gecko.mp4")) > 1
    assert f"In {out}/" in stdout
