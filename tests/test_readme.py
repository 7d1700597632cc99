"""The manual's Python API example (docs/python-api.md) runs as written."""

from __future__ import annotations

import re
from pathlib import Path

PAGE = Path(__file__).parent.parent / "docs" / "python-api.md"


def test_the_python_api_example_runs(capsys):
    code = re.search(r"```python\n(.*?)```", PAGE.read_text(), re.S).group(1)
    exec(compile(code, "docs/python-api.md", "exec"), {})
    printed = capsys.readouterr().out
    assert printed.count("[") >= 3 and "median_displacement_x" in printed
