"""Bad inputs a new user gives every command (issue 14): one line, a non-zero exit, nothing left behind.

Each case runs a command on a prepared folder of bad files and a real smoke run, and checks that
stderr is one ``decloco: error: ...`` line naming the problem, that the exit status is non-zero
and that no file appeared or changed anywhere in the folder.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from decloco.atomic import atomic_write_text
from decloco.bodies import resolve_body
from decloco.cli.options import every_core_if_zero
from decloco.errors import UserError

HINGE = {"tree": {"type": "core", "children": {"front": {"type": "hinge"}}}}
MANIFEST = 'title = "t"\ngoal = "g"\n[[group]]\nname = "{name}"\nrole = "shipped"\nruns = {runs}\n'


def _chain(modules: int) -> str:
    """JSON text of a body whose modules hang in one line from the core's front (built as text:
    json.dumps itself recurses too deep for the longest)."""
    text, closing = "", ""
    for index in range(modules):
        kind, face = ("brick", "front") if index % 2 == 0 else ("hinge", "attachment")
        if index == modules - 1:
            text += '{"type": "hinge"}'
        else:
            text += f'{{"type": "{kind}", "children": {{"{face}": '
            closing = "}}" + closing
    return '{"tree": {"type": "core", "children": {"front": ' + text + closing + "}}}"


@pytest.fixture(scope="module")
def work(tmp_path_factory) -> Path:
    """A folder with a smoke run R, a study manifest of it, and one file per kind of bad input."""
    from decloco.cli import main

    root = tmp_path_factory.mktemp("bad")
    main(["train", "--preset", "smoke", "--threads", "2", "--out", str(root / "R")])
    (root / "files").mkdir()
    files = root / "files"
    (files / "c").mkdir()
    (files / "c" / "spider.json").write_text(json.dumps(HINGE))
    (files / "named.json").write_text(json.dumps({"name": "gecko", **HINGE}))
    (files / "a").mkdir()
    (files / "b").mkdir()
    (files / "a" / "x.json").write_text(json.dumps(HINGE))
    (files / "b" / "x.json").write_text(json.dumps({"tree": {"type": "core", "children": {"back": {"type": "hinge"}}}}))
    (files / "binary.json").write_bytes(b"\x00\xff\xfe\x89PNG")
    (files / "utf16.json").write_bytes(json.dumps(HINGE).encode("utf-16"))
    (files / "utf16.toml").write_bytes("[run]\nseed = 1\n".encode("utf-16"))
    (files / "binary.toml").write_bytes(b"\xff\xfe\x00")
    params = json.loads((root / "R" / "best.json").read_text())
    (files / "utf16-params.json").write_bytes(json.dumps(params).encode("utf-16"))
    for name, value in (("nan", "NaN"), ("inf", "Infinity"), ("huge", "1" + "0" * 400)):
        (files / f"{name}-params.json").write_text(_with_first_param(json.dumps(params), value))
    for name, section, key, value in (("weight", "fitness", "distance_weight", "x"),
                                      ("period", "simulation", "control_period", 10**9)):
        document = json.loads(json.dumps(params))
        document["config"][section][key] = value
        (files / f"{name}-params.json").write_text(json.dumps(document))
    for name in ("binbest", "bincsv", "nancsv"):
        run = root / name
        run.mkdir()
        for part in ("best.json", "generations.csv", "config.toml"):
            (run / part).write_bytes((root / "R" / part).read_bytes())
    (root / "binbest" / "best.json").write_bytes(b"\xff\xfe\x00\x00")
    (root / "bincsv" / "generations.csv").write_bytes(b"\xff\xfe\x00\x00")
    lines = (root / "R" / "generations.csv").read_text().splitlines()
    cells = lines[1].split(",")
    cells[1] = "nan"
    (root / "nancsv" / "generations.csv").write_text("\n".join([lines[0], ",".join(cells), *lines[2:]]) + "\n")
    (files / "results").write_text("a file where report's figures would go")
    (files / "deep.json").write_text(_chain(101))
    (files / "deeper.json").write_text(_chain(500))
    rotation = {"tree": {"type": "core", "children": {"front": {"type": "hinge", "rotation_deg": 9 * 10**30}}}}
    (files / "rotation.json").write_text(json.dumps(rotation))
    (files / "rotation-int.json").write_text(json.dumps(rotation).replace(str(9 * 10**30), "9" * 400))
    (files / "extra-key.json").write_text(json.dumps({"colour": "red", **HINGE}))
    (files / "name42.json").write_text(json.dumps({"name": 42, **HINGE}))
    (files / "escape.json").write_text(json.dumps({"name": "../../escaped", **HINGE}))
    (files / "dots.json").write_text(json.dumps({"name": "..", **HINGE}))
    (files / "hinges-one.json").write_text(json.dumps({"hinges": "one", **HINGE}))
    configs = {
        "huge-seconds": "[simulation]\nseconds = 1e9\n",
        "long-period": "[simulation]\ncontrol_period = 100000\n",
        "short": "[simulation]\nseconds = 0.01\n",
        "radius": "[optimizer]\nradius_init = 1e300\n",
        "top-level": "popsize = 8\n",
        "bogus": "[run]\nbogus = 1\n",
        "huge-generations": "[run]\ngenerations = 1000000000000000000\n",
    }
    for name, text in configs.items():
        (files / f"{name}.toml").write_text(text)
    manifests = {
        "evil": MANIFEST.format(name="../../evil", runs='["R"]'),
        "twice": MANIFEST.format(name="g", runs='["R", "./R"]'),
        "no-goal": MANIFEST.format(name="g", runs='["R"]').replace('goal = "g"\n', ""),
    }
    for name, text in manifests.items():
        (root / f"{name}.toml").write_text(text)
    (root / "binary-manifest.toml").write_bytes(b"\xff\xfe\x00\x00")
    os.mkfifo(root / "fifo.xml")
    os.mkfifo(root / "fifo.md")
    os.mkfifo(root / "fifo.gif")
    return root


def _with_first_param(text: str, value: str) -> str:
    """A params file's JSON text with its first parameter replaced by ``value`` (raw JSON text)."""
    head, tail = text.split('"params": [', 1)
    return f'{head}"params": [{value},{tail.split(",", 1)[1]}'


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """Every entry under ``root`` (hidden ones too) with its size and modification time."""
    found = {}
    for folder, dirs, names in os.walk(root):
        for name in dirs + names:
            path = Path(folder) / name
            info = path.lstat()
            found[str(path.relative_to(root))] = (info.st_size, info.st_mtime_ns)
    return found


# (arguments with {W} for the work folder, the text the one line must hold, exit status)
CASES = {
    # 1. a body file never takes a standard body's name or role
    "file named like a standard body": (["evaluate", "{W}/R", "--bodies", "{W}/files/c/spider.json,spider"], "the name of a standard body", 1),
    "file named like a test body": (["evaluate", "{W}/R", "--bodies", "train,test,{W}/files/named.json"], "the name of a standard body", 1),
    "compare with a colliding body": (["compare", "{W}/R", "--bodies", "{W}/files/c/spider.json"], "the name of a standard body", 1),
    "show a colliding body": (["bodies", "show", "{W}/files/c/spider.json"], "the name of a standard body", 1),
    "train on a colliding body": (["train", "--preset", "smoke", "--bodies", "{W}/files/c/spider.json", "--out", "{W}/new"], "the name of a standard body", 1),
    "two bodies with one name": (["evaluate", "{W}/R", "--bodies", "{W}/files/a/x.json,{W}/files/b/x.json"], "different bodies both called 'x'", 1),
    # 2. writes refuse what is not a regular file
    "export onto a FIFO": (["bodies", "export", "spider", "-o", "{W}/fifo.xml"], "not a regular file", 1),
    "export onto a device": (["bodies", "export", "spider", "-o", "/dev/null"], "not a regular file", 1),
    "render onto a FIFO": (["render", "{W}/R", "--body", "gecko", "-o", "{W}/fifo.gif"], "not a regular file", 1),
    "report onto a FIFO": (["report", "{W}/twice.toml", "--out", "{W}/fifo.md"], "not a regular file", 1),
    "train into a device": (["train", "--preset", "smoke", "--out", "/dev/null"], "exists and is not a directory", 1),
    # 3. group names are plain file names
    "figures' folder is a file": (["report", "{W}/twice.toml", "--out", "{W}/files/r.md"], "files/results: exists and is not a folder", 1),
    "group name with a path": (["report", "{W}/evil.toml", "--out", "{W}/r.md", "--models", "{W}/m"], "must be a plain file name", 1),
    # 4. --threads
    "demo with negative threads": (["demo", "--preset", "smoke", "--threads", "-1", "--out", "{W}/demo"], "--threads must be at least 0", 1),
    "demo into a used folder": (["demo", "--preset", "smoke", "--out", "{W}/R"], "already exists and is not empty", 1),
    # 5. files that are not UTF-8 text
    "binary body file": (["bodies", "show", "{W}/files/binary.json"], "not UTF-8 text", 1),
    "UTF-16 body file": (["bodies", "export", "{W}/files/utf16.json", "-o", "{W}/out.xml"], "not UTF-8 text", 1),
    "UTF-16 body to evaluate": (["evaluate", "{W}/R", "--bodies", "{W}/files/utf16.json"], "not UTF-8 text", 1),
    "UTF-16 body to render": (["render", "{W}/R", "--body", "{W}/files/utf16.json", "-o", "{W}/v.gif"], "not UTF-8 text", 1),
    "UTF-16 params file": (["evaluate", "{W}/files/utf16-params.json"], "not UTF-8 text", 1),
    "UTF-16 config": (["train", "--preset", "smoke", "--config", "{W}/files/utf16.toml", "--out", "{W}/new"], "not UTF-8 text", 1),
    "binary config": (["train", "--preset", "smoke", "--config", "{W}/files/binary.toml", "--out", "{W}/new"], "not UTF-8 text", 1),
    "binary manifest": (["report", "{W}/binary-manifest.toml", "--out", "{W}/r.md", "--models", "{W}/m"], "not UTF-8 text", 1),
    "binary best.json": (["compare", "{W}/binbest"], "not UTF-8 text", 1),
    "binary generations.csv": (["compare", "{W}/bincsv"], "not UTF-8 text", 1),
    "binary generations.csv to plot": (["plot", "{W}/bincsv", "--out", "{W}/figs"], "not UTF-8 text", 1),
    "a device as a body": (["bodies", "show", "/dev/zero"], "a device or socket, not a body file", 1),
    "a directory as a body": (["bodies", "show", "{W}/files"], "a directory, not a body file", 1),
    # 6. upper bounds, before any work
    "a billion billion generations": (["train", "--preset", "smoke", "--generations", "1000000000000000000", "--out", "{W}/new"], "at most 1000000", 1),
    "huge generations in a config": (["train", "--preset", "smoke", "--config", "{W}/files/huge-generations.toml", "--out", "{W}/new"], "at most 1000000", 1),
    "resume to 1e20 generations": (["train", "--resume", "{W}/R", "--generations", "99999999999999999999"], "at most 1000000", 1),
    "1e9 s episodes in a config": (["train", "--preset", "smoke", "--config", "{W}/files/huge-seconds.toml", "--out", "{W}/new"], "at most 600", 1),
    "1e9 s to evaluate": (["evaluate", "{W}/R", "--seconds", "1e9"], "--seconds must be a finite number > 0 and <= 600", 1),
    "1e9 s to render": (["render", "{W}/R", "--body", "gecko", "-o", "{W}/v.mp4", "--seconds", "1e9"], "--seconds must be a finite number", 1),
    "1e9 s to bench": (["bench", "--seconds", "1e9"], "--seconds must be a finite number", 1),
    "too many random solutions": (["evaluate", "--random", "100000", "--seconds", "600"], "GiB in memory", 1),
    "too many bench episodes": (["bench", "--episodes", "100000", "--seconds", "60"], "GiB in memory", 1),
    "a GIF too large to hold": (["render", "{W}/R", "--body", "gecko", "-o", "{W}/v.gif", "--seconds", "600"], "GiB in memory", 1),
    "too many threads": (["evaluate", "{W}/R", "--threads", "100000"], "--threads must be at most 1024", 1),
    # 7. negative seeds
    "negative seed, random": (["evaluate", "--random", "2", "--seed", "-1"], "--seed must be at least 0", 1),
    "negative seed, noise": (["evaluate", "{W}/R", "--noise", "0.1", "--seed", "-1"], "--seed must be at least 0", 1),
    "negative seed, plot": (["plot", "{W}/R", "--noise", "0.1", "--seed", "-1", "--out", "{W}/figs"], "--seed must be at least 0", 1),
    "negative seed, bench": (["bench", "--seed", "-1"], "--seed must be at least 0", 1),
    # 8. bench nan and inf
    "bench nan seconds": (["bench", "--seconds", "nan"], "--seconds must be a finite number", 1),
    "bench inf seconds": (["bench", "--seconds", "inf"], "--seconds must be a finite number", 1),
    # 9. plot checks everything before its first figure
    "plot no repeats": (["plot", "{W}/R", "--repeats", "0", "--out", "{W}/figs"], "--repeats must be at least 1", 1),
    "plot negative noise": (["plot", "{W}/R", "--noise", "-1", "--out", "{W}/figs"], "--noise must be a finite", 1),
    "plot no bodies": (["plot", "{W}/R", "--bodies", "", "--out", "{W}/figs"], "no bodies named", 1),
    "plot unknown body": (["plot", "{W}/R", "--bodies", "nosuch", "--out", "{W}/figs"], "unknown body 'nosuch'", 1),
    # 10. long module chains
    "a 101-module chain": (["bodies", "show", "{W}/files/deep.json"], "more than 100 modules deep", 1),
    "a 500-module chain": (["evaluate", "{W}/R", "--bodies", "{W}/files/deeper.json"], "at most 100 modules deep", 1),
    # 11. render
    "render at 0.001 fps": (["render", "{W}/R", "--body", "gecko", "-o", "{W}/v.gif", "--fps", "0.001"], "--fps must be a finite number >= 1", 1),
    # 12. huge rotations
    "rotation 9e30": (["bodies", "show", "{W}/files/rotation.json"], "rotation_deg", 1),
    "rotation beyond a float": (["bodies", "show", "{W}/files/rotation-int.json"], "rotation_deg: expected a number", 1),
    # 13. what was silently accepted
    "evaluate no bodies": (["evaluate", "{W}/R", "--bodies", ""], "no bodies named", 1),
    "NaN parameter": (["evaluate", "{W}/files/nan-params.json"], "must be finite numbers, parameter 0 is nan", 1),
    "Infinity parameter": (["evaluate", "{W}/files/inf-params.json"], "must be finite numbers, parameter 0 is inf", 1),
    "parameter beyond a float": (["render", "{W}/files/huge-params.json", "--body", "gecko", "-o", "{W}/v.gif"], "must be finite numbers", 1),
    "NaN in generations.csv": (["compare", "{W}/nancsv"], "column best: must be a finite number", 1),
    "a fitness weight that is not a number": (["evaluate", "{W}/files/weight-params.json"], "[fitness] distance_weight must be a finite number, got 'x'", 1),
    "a control period longer than the run's episode": (["evaluate", "{W}/files/period-params.json"], "[simulation] seconds (0.25) must be longer than one control period", 1),
    "unknown top-level key": (["bodies", "show", "{W}/files/extra-key.json"], "unknown top-level key 'colour'", 1),
    "a number as the name": (["bodies", "show", "{W}/files/name42.json"], "name must be a non-empty string, got 42", 1),
    # a body's name names files (the gait video, adapt's default folder): a path in it wrote outside the run
    "a path as the name": (["adapt", "generalist", "--body", "{W}/files/escape.json"], "name '../../escaped' is not a plain name", 1),
    "dots as the name": (["bodies", "show", "{W}/files/dots.json"], "name '..' is not a plain name", 1),
    "a huge radius": (["adapt", "generalist", "--body", "spider", "--radius", "1e300", "--out", "{W}/new"], "--radius must be at most 1e+06, got 1e+300", 1),
    "a huge radius in a config": (["train", "--preset", "smoke", "--config", "{W}/files/radius.toml", "--out", "{W}/new"], "[optimizer] radius_init must be at most 1e+06", 1),
    "no bodies generated": (["adapt", "generalist", "--body", "generated:0:1", "--out", "{W}/new"], "generated:N:S with N between 1 and 10000, got 0", 1),
    "one actor": (["train", "--preset", "smoke", "--actors", "1", "--out", "{W}/new"], "must be 0 (no Ray) or at least 2", 1),
    "one run twice in a group": (["report", "{W}/twice.toml", "--out", "{W}/r.md", "--models", "{W}/m"], "lists the run './R' twice", 1),
    "episode shorter than a control period": (["evaluate", "{W}/R", "--seconds", "0.01"], "longer than one control period", 1),
    "same to render": (["render", "{W}/R", "--body", "gecko", "-o", "{W}/v.gif", "--seconds", "0.017"], "longer than one control period", 1),
    "same to bench": (["bench", "--seconds", "0.01"], "longer than one control period", 1),
    "a short episode in a config": (["train", "--preset", "smoke", "--config", "{W}/files/short.toml", "--out", "{W}/new"], "longer than one control period", 1),
    # 14. messages that named the wrong thing
    "a control period longer than the episode": (["train", "--preset", "smoke", "--config", "{W}/files/long-period.toml", "--out", "{W}/new"], "[simulation] seconds (0.25) must be longer than one control period (100000", 1),
    "no body named": (["bodies", "show", ""], "no body given", 1),
    "manifest without goal": (["report", "{W}/no-goal.toml", "--out", "{W}/r.md", "--models", "{W}/m"], "no goal =", 1),
    "a key outside any section": (["train", "--preset", "smoke", "--config", "{W}/files/top-level.toml", "--out", "{W}/new"], "top-level.toml: popsize is outside any section: put it under [run]", 1),
    "an unknown key names its file": (["train", "--preset", "smoke", "--config", "{W}/files/bogus.toml", "--out", "{W}/new"], "bogus.toml: unknown setting [run] bogus", 1),
    "hinges not a number": (["bodies", "show", "{W}/files/hinges-one.json"], "hinges must be a whole number (the tree has 1), got 'one'", 1),
    # issue 10, item 5: click's own usage errors are one line too, exit 2
    "not an integer": (["train", "--popsize", "abc"], "Invalid value for '--popsize': 'abc' is not a valid integer", 2),
    "unknown option": (["evaluate", "--bogus"], "No such option '--bogus'", 2),
    "unknown command": (["trian"], "No such command 'trian'", 2),
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_a_bad_input_gets_one_line_a_failing_exit_and_leaves_nothing(case, work, run_cli):
    args, expected, status = CASES[case]
    before = _snapshot(work)
    code, _, err = run_cli(*(arg.replace("{W}", str(work)) for arg in args))
    assert code == status, err
    assert err.startswith("decloco: error:") and err.count("\n") == 1 and expected in err, err
    assert "Traceback" not in err
    assert _snapshot(work) == before  # nothing written, nothing replaced


def test_plot_refuses_a_fifo_where_a_figure_goes_before_drawing_any(work, run_cli, tmp_path):
    os.mkfifo(tmp_path / "fig8_ablation.png")
    code, _, err = run_cli("plot", str(work / "R"), "--out", str(tmp_path))
    assert code == 1 and "not a regular file" in err and err.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig8_ablation.png"]


def test_the_writer_writes_through_a_symlink_and_refuses_special_files(tmp_path):
    target = tmp_path / "real.txt"
    target.write_text("old")
    (tmp_path / "link.txt").symlink_to(target)
    atomic_write_text(tmp_path / "link.txt", "new")
    assert (tmp_path / "link.txt").is_symlink() and target.read_text() == "new"
    (tmp_path / "dangling.txt").symlink_to(tmp_path / "made.txt")
    atomic_write_text(tmp_path / "dangling.txt", "made")
    assert (tmp_path / "made.txt").read_text() == "made" and (tmp_path / "dangling.txt").is_symlink()
    os.mkfifo(tmp_path / "fifo")
    (tmp_path / "folder").mkdir()
    for special in (tmp_path / "fifo", tmp_path / "folder", Path("/dev/null")):
        with pytest.raises(UserError, match="decloco only writes regular files"):
            atomic_write_text(special, "x")
    (tmp_path / "to-fifo").symlink_to(tmp_path / "fifo")
    with pytest.raises(UserError, match="not a regular file"):
        atomic_write_text(tmp_path / "to-fifo", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dangling.txt", "fifo", "folder", "link.txt", "made.txt",
                                                          "real.txt", "to-fifo"]


def test_export_writes_through_a_symlink(work, run_cli, tmp_path):
    (tmp_path / "real.xml").write_text("old")
    (tmp_path / "link.xml").symlink_to(tmp_path / "real.xml")
    code, _, err = run_cli("bodies", "export", "spider", "-o", str(tmp_path / "link.xml"))
    assert code == 0, err
    assert (tmp_path / "link.xml").is_symlink() and "<mujoco" in (tmp_path / "real.xml").read_text()


def test_threads_0_means_every_core_in_every_command(work, run_cli, tmp_path):
    assert every_core_if_zero(0) is None and every_core_if_zero(3) == 3
    run = str(work / "R")
    for args in (["evaluate", run, "--seconds", "0.1", "--bodies", "spider"],
                 ["compare", run, "--bodies", "spider"],
                 ["bench", "--json", "--seconds", "0.05", "--episodes", "2", "--pairs", "3"],
                 ["render", run, "--body", "spider", "-o", str(tmp_path / "v.gif"), "--seconds", "0.1",
                  "--size", "32x32"],
                 ["plot", run, "--bodies", "spider", "--repeats", "1", "--out", str(tmp_path / "figs")]):
        code, _, err = run_cli(*args, "--threads", "0")
        assert code == 0, (args, err)


def test_a_file_body_and_the_same_file_twice_still_evaluate(work, run_cli):
    body = str(work / "files" / "a" / "x.json")
    code, out, err = run_cli("evaluate", str(work / "R"), "--bodies", f"{body},{body},spider", "--json", "--seconds", "0.1")
    assert code == 0, err
    document = json.loads(out)
    assert list(document["bodies"]) == ["x", "spider"] and document["bodies"]["x"]["group"] == "other"


def test_a_chain_of_100_modules_still_works(run_cli, tmp_path):
    (tmp_path / "chain.json").write_text(_chain(100))
    code, out, err = run_cli("bodies", "show", str(tmp_path / "chain.json"))
    assert code == 0 and "hinges 50, bricks 50" in out, err


def test_a_resume_refused_for_its_generations_leaves_the_run_as_it_was(work, run_cli):
    config = (work / "R" / "config.toml").read_bytes()
    code, _, err = run_cli("train", "--resume", str(work / "R"), "--generations", "99999999999999999999")
    assert code == 1 and "at most 1000000" in err
    assert (work / "R" / "config.toml").read_bytes() == config
    code, _, err = run_cli("train", "--resume", str(work / "R"))
    assert code == 0, err  # still resumable


def test_a_render_stopped_by_sigterm_leaves_no_temporary_file(work, tmp_path):
    output = tmp_path / "v.mp4"
    environment = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    process = subprocess.Popen(
        [sys.executable, "-c", "from decloco.cli import main; main()", "render", str(work / "R"), "--body", "gecko",
         "-o", str(output), "--seconds", "60", "--size", "320x240", "--threads", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=environment,
    )
    deadline = time.monotonic() + 120

    def writing() -> bool:  # the encoder has written into the temporary file beside the output
        return any(path.stat().st_size > 0 for path in tmp_path.glob(".v.mp4.*"))

    while not writing() and process.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    assert writing(), "the render never started writing"
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=60)
    assert process.returncode == 128 + signal.SIGTERM and stderr.decode() == "decloco: terminated\n"
    assert list(tmp_path.iterdir()) == []


def test_non_finite_parameters_are_refused_when_the_file_is_read(work):
    from decloco.controllers import read_params

    with pytest.raises(UserError, match="parameter 0 is nan"):
        read_params(work / "files" / "nan-params.json")
    controller, params, _ = read_params(work / "R" / "best.json")
    assert np.all(np.isfinite(params)) and len(params) == controller.num_params


def test_usage_errors_are_one_line_and_exit_2(run_cli):
    code, _, err = run_cli("train", "--popsize", "abc")
    assert code == 2 and err == ("decloco: error: Invalid value for '--popsize': 'abc' is not a valid integer. "
                                 "(see 'decloco train --help')\n")


def test_a_standard_name_still_resolves_to_the_standard_body():
    assert resolve_body("spider").num_hinges == 8
