"""README against the report (its summary quotes docs/results.md), and the manual's Python API
examples (docs/python-api.md) run as written, in order, from a folder that has the repository's models/."""

from __future__ import annotations

import re

import pytest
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


def _table_row(text: str, header_start: str, name: str) -> dict[str, str]:
    """The row ``name`` of the first table of ``text`` whose header starts with ``header_start``,
    as header -> cell."""
    lines = text.splitlines()
    start = next(i for i, line in enumerate(lines) if line.startswith(header_start))
    header = [cell.strip() for cell in lines[start].strip("|").split("|")]
    for line in lines[start + 2:]:
        if not line.startswith("|"):
            break
        cells = [cell.strip() for cell in line.strip("|").split("|")]
        if cells[0] == name:
            return dict(zip(header, cells))
    raise AssertionError(f"no row {name!r} under {header_start!r}")


def _signed(number: str) -> str:
    """'−0.045' and '-0.045' alike; the README prints the minus sign."""
    return number.replace("−", "-")


def test_the_readmes_numbers_are_the_reports():
    """README's summary quotes docs/results.md: each number it gives of the study is the one
    the report wrote (regenerating the report without updating README fails here)."""
    readme, results = " ".join((ROOT / "README.md").read_text().split()), (ROOT / "docs" / "results.md").read_text()
    goal = _table_row(results, "| model | babya |", "decloco")
    quoted = re.search(r"median dx: babya ([+−-][\d.]+), insect ([+−-][\d.]+), spider ([+−-][\d.]+), "
                       r"ant ([+−-][\d.]+), babyb ([+−-][\d.]+), gecko ([+−-][\d.]+) m", readme)
    assert quoted, "README no longer quotes decloco's six bodies"
    assert [_signed(value) for value in quoted.groups()] == [
        goal[body] for body in ("babya", "insect", "spider", "ant", "babyb", "gecko")]
    assert f"the test bodies' mean is {goal['test / train'].replace('%', ' %')} of the training" in readme
    wave = _table_row(results, "| group | controller | pool (bodies) |", "wave-four")
    babyb, gecko = (wave[body].split(" [")[0] for body in ("babyb", "gecko"))
    assert f"3 seeds (babyb {babyb}, gecko {gecko} m)" in readme
    assert f"{wave['≥ 0.15 m'].split(' [')[0].replace('%', ' %')} of them reach 0.15 m forward" in readme
    for other in ("decloco", "scn0"):
        carries = re.search(rf"- wave-four − {other}: ([+-][\d.]+) m \[([+-][\d.]+), ([+-][\d.]+)\]", results)
        value, low, high = carries.groups()
        cited = re.search(r"better than DecLoco \(([+−-][\d.]+) m \[([+−-][\d.]+), ([+−-][\d.]+)\]\)" if other == "decloco"
                          else r"worse than SCN-0 \(([+−-][\d.]+) m \[([+−-][\d.]+), ([+−-][\d.]+)\]\)", readme)
        assert cited, other
        for ours, theirs in zip(cited.groups(), (value, low, high)):
            assert float(_signed(ours)) == pytest.approx(float(theirs), abs=0.0051), (other, ours, theirs)
    generalist = re.search(r"The generalist, `models/generalist.json`: the group (?:of at least \d seeds )?that transfers best, (\S+), and its "
                           r"seed with the highest training fitness, `\S+-s(\d)`", results)
    line = re.search(r"- babyb ([+-][\d.]+) m, gecko ([+-][\d.]+) m; (\d+)% of the held-out bodies reach 0.15 m; "
                     r"held-out median ([+-][\d.]+) m", results)
    group, seed = generalist.groups()
    babyb, gecko, share, median = line.groups()
    assert f"it is {'SCN-0' if group == 'scn0' else group} trained on the paper's four (seed {seed})" in readme
    assert f"its median dx is {median} m in 6 s and {share} % of them reach 0.15 m; gecko {gecko} m, babyb {babyb} m" in readme
