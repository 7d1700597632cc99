"""The manual's Python API examples (docs/python-api.md) run as written, in order, from a
folder that has the repository's models/."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).parent.parent
PAGE = ROOT / "docs" / "python-api.md"


def test_the_python_api_examples_run(capsys, tmp_path, monkeypatch):
    (tmp_path / "models").symlink_to(ROOT / "models")
    monkeypatch.chdir(tmp_path)
    blocks = re.findall(r"```python\n(.*?)```", PAGE.read_text(), re.S)
    assert len(blocks) == 2
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/python-api.md", "exec"), namespace)
    printed = capsys.readouterr().out
    assert "Body('babya': 8 hinges" in printed and "Report(decloco" in printed
    assert "wave" in printed and (tmp_path / "runs" / "api-smoke" / "best.json").is_file()
    assert printed.count("[") >= 6 and "median_displacement_x" in printed
