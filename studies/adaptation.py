"""A body it has never seen: `decloco adapt` from a shared start against the same search from scratch.

    .venv/bin/python studies/adaptation.py run PHASE LANE LANES   # the jobs of one lane (1 thread)
    .venv/bin/python studies/adaptation.py summary PHASE          # the section: PHASE/summary.md, curves.png
    .venv/bin/python studies/adaptation.py publish PHASE          # ... and into docs/adaptation.md

Every job is one run directory, studies/adaptation/PHASE/METHOD/BODY-sSEED, trained by the
`adapt` preset's search (SNES, 32 solutions a generation on implicitfast, 2 perturbed episodes
per solution, judged on RK4; 24 generations in the pilot, the preset's 16 in the study), resumed where a checkpoint exists and skipped where the run is finished. Each
run also measures its centre every 4 generations in the pilot and every 5 in the study, on 16
perturbed RK4 episodes ([run] center_every, ``CENTER_EVERY``; the measure consumes nothing of the search's random streams, so the search
and its best.json are those of `decloco adapt` with the preset's defaults): the curves of median
dx against physics steps. The zero-shot point (generation 0, no search) is the start itself,
measured by `decloco evaluate` on 16 perturbed RK4 episodes.

PHASE pilot (rule written before its runs): four bodies of the development set
generated:20:5 (never the held-out set), one seed; from models/generalist.json in the space
`body` (turn, phase offsets, amplitude scale; radius 2.0) and in the space `all` (every
parameter; radius 0.5), and scn0 from scratch. The default space of `decloco adapt` is the one
whose median over the four bodies of the selected model's median dx is higher; on a tie within
0.05 m, `body` (18 parameters). Result: docs/adaptation.md.

PHASE study (rule written before its runs): 40 bodies of generated:100:9 (gen-9-0000 to
gen-9-0039: held out, never tuned on) plus babyb and gecko, seed 0, adaptation in the default
space from models/generalist.json and from models/wave.json, each against its kind from
scratch at the same budget, and a DecLoco specialist at the study's one-body budget (the study
preset: SNES 32 x 20 on RK4) as each body's ceiling. Decisions, on the selected models (best.json):
- the goal: >= 90 % of the 40 held-out bodies and both test bodies at a median >= 0.5 m, or at
  >= 80 % of their specialist's distance where that is below 0.5 m;
- the start is worth something at a budget when the median over bodies of the adapted median
  dx is >= 2x the from-scratch one, or the adapted run reaches the from-scratch final distance
  within 1/3 of the steps (centre curves);
- intervals: percentile bootstrap over bodies (10,000 resamples, seed 0) of the median
  difference adapted - scratch; "better" where the 95 % interval lies above 0.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent / "adaptation"

PILOT_BODIES = [f"gen-5-{index:04d}" for index in range(4)]
HELD_OUT = [f"gen-9-{index:04d}" for index in range(40)]
TEST = ["babyb", "gecko"]
STUDY_BODIES = TEST + HELD_OUT
CENTER_EVERY = {"pilot": 4, "study": 5}

# method -> (source model or None for a search from scratch, space, radius, controller, preset)
METHODS = {
    "pilot": {
        "generalist-body": ("generalist", "body", 2.0, None, "adapt"),
        "generalist-all": ("generalist", "all", 0.5, None, "adapt"),
        "scratch-scn0": (None, None, None, "scn0", "adapt"),
    },
    "study": {
        "generalist": ("generalist", None, None, None, "adapt"),
        "scratch-scn0": (None, None, None, "scn0", "adapt"),
        "wave": ("wave", None, None, None, "adapt"),
        "scratch-wave": (None, None, None, "wave", "adapt"),
        "specialist": (None, None, None, "decloco", "study"),
    },
}
# A search from scratch uses the sizes (neighbours, sinusoids, hidden) of the start it is set against.
SIZES_OF = {"scratch-wave": "wave"}
BODIES = {"pilot": PILOT_BODIES, "study": STUDY_BODIES}
GENERATIONS = {"pilot": 24, "study": None}  # None: the preset's own
# Wall time of one adaptation as a user runs it (decloco adapt, 2 threads, nothing beside it) on a
# 10-hinge body, measured on these 2 cores: 20 generations took 2 min 8 s (gen-5-0008), 4.2-4.7 s a
# generation and 20 s for the selection; so 24 take about 2.4 min and the preset's 16 about 1.8.
# (The runs here run two at a time on 1 thread each, so their own wall times are about twice that.)
MINUTES = {"pilot": 2.4, "study": 1.8}
SEEDS = {"pilot": (0,), "study": (0,)}


# The order jobs run in: tiers of methods (the generalist against its search from scratch on every
# body first), bodies within a tier, so that a study stopped part way has whole comparisons.
TIERS = {"pilot": [["generalist-body", "generalist-all", "scratch-scn0"]],
         "study": [["generalist", "scratch-scn0"], ["wave", "scratch-wave"], ["specialist"]]}
PAIRS = {"pilot": [("generalist-body", "scratch-scn0"), ("generalist-all", "scratch-scn0")],
         "study": [("generalist", "scratch-scn0"), ("wave", "scratch-wave")]}


def jobs(phase: str) -> list[tuple[str, str, int]]:
    """(method, body, seed) in the order they run (``TIERS``)."""
    return [(method, body, seed) for tier in TIERS[phase] for seed in SEEDS[phase] for body in BODIES[phase]
            for method in tier]


def config_of(phase: str, method: str, body: str, seed: int):
    from decloco.api import adaptation_config
    from decloco.evolution import load_config

    source, space, radius, controller, preset = METHODS[phase][method]
    run = {"seed": seed, "threads": 1, "center_every": CENTER_EVERY[phase]}
    if GENERATIONS[phase] is not None and preset == "adapt":
        run["generations"] = GENERATIONS[phase]
    if source is not None:
        return adaptation_config(source, body, space=space, radius=radius, seed=seed, threads=1,
                                 generations=run.get("generations"),
                                 sections={"run": {"center_every": CENTER_EVERY[phase]}})
    run.update(controller=controller, bodies=[body])
    if method in SIZES_OF:  # the same network as the start it is compared with
        from decloco.controllers.params_file import read_params
        from decloco.models import shipped_path

        start, _, _ = read_params(shipped_path(SIZES_OF[method]))
        run.update(start.sizes())
    if preset == "study":
        run.update(center_every=5)
    return load_config(preset=preset, overrides={"run": run})


def run_lane(phase: str, lane: int, lanes: int) -> None:
    from decloco.evolution.runner import resume, train
    from decloco.reporting.runs import load_run

    for index, (method, body, seed) in enumerate(jobs(phase)):
        if index % lanes != lane:
            continue
        path = ROOT / phase / method / f"{body}-s{seed}"
        if finished(path):
            continue
        started = time.perf_counter()
        if (path / "checkpoint.pkl").is_file():
            resume(path)
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            train(config_of(phase, method, body, seed), path)
        best = load_run(path).best
        print(f"{phase} {method} {body} s{seed}: {time.perf_counter() - started:.0f} s, "
              f"median dx {zero_shot_or_best(best, body):+.3f} m", flush=True)


def finished(path: Path) -> bool:
    """The run's best.json is its final selection (not the best sample of a run still going)."""
    best = path / "best.json"
    return best.is_file() and json.loads(best.read_text()).get("kind") == "selected"


def zero_shot_or_best(solution, body: str) -> float:
    bodies = solution.metadata.get("perturbed", {}).get("bodies", {})
    return float(bodies.get(body, {}).get("displacement_x", {}).get("median", float("nan")))


def zero_shot(phase: str, source: str, body: str) -> float:
    """The start's median dx on ``body``: 16 perturbed RK4 episodes (cached in PHASE/zero-shot.json)."""
    import decloco

    cache = ROOT / phase / "zero-shot.json"
    known = json.loads(cache.read_text()) if cache.is_file() else {}
    key = f"{source} {body}"
    if key not in known:
        report = decloco.evaluate(source, body, repeats=16, threads=1)
        known[key] = float(report.bodies[body].median("displacement_x")[0])
        cache.write_text(json.dumps(known, indent=1, sort_keys=True) + "\n")
    return known[key]


def methods_of(phase: str):
    """PHASE's finished runs by method (``reporting.adaptation``), each adapted run's curve
    starting at its zero-shot point."""
    from decloco.reporting.adaptation import read_adaptation, read_judged

    methods = read_adaptation(ROOT / phase, read_judged(ROOT / phase))
    if phase == "pilot":  # its runs predate the start as a candidate: zero-shot by decloco evaluate
        for name, method in methods.items():
            source = METHODS[phase][name][0]
            for key, run in list(method.runs.items()):
                if source is not None and run.curve[0][0] != 0:
                    method.runs[key] = dataclasses.replace(
                        run, curve=((0, zero_shot(phase, source, run.body)), *run.curve))
    return methods


def judge(phase: str) -> None:
    """Re-measure every finished run's best.json on its body: 16 perturbed RK4 episodes of
    ``decloco evaluate``'s draws (seed 0), independent of the selection's, into PHASE/judged.json."""
    import decloco

    cache = ROOT / phase / "judged.json"
    known = json.loads(cache.read_text()) if cache.is_file() else {}
    for method, body, seed in jobs(phase):
        key = f"{method}/{body}-s{seed}"
        path = ROOT / phase / key
        if key in known or not finished(path):
            continue
        report = decloco.evaluate(path, body, repeats=16, threads=1)
        known[key] = float(report.bodies[body].median("displacement_x")[0])
        cache.write_text(json.dumps(known, indent=1, sort_keys=True) + "\n")


def section_lines(phase: str, figure: str = "curves.png") -> list[str]:
    """The report's section on PHASE's finished runs (reads the run directories, simulates nothing)."""
    from decloco.reporting.adaptation import section

    return section(methods_of(phase), PAIRS[phase], "specialist" if phase == "study" else None,
                   HELD_OUT if phase == "study" else [], TEST if phase == "study" else [],
                   minutes=MINUTES[phase], figure=figure)


def summary(phase: str) -> list[str]:
    """The section and its figure: PHASE/summary.md and PHASE/curves.png."""
    from decloco.reporting.adaptation import curves_figure

    judge(phase)
    curves_figure(methods_of(phase), ROOT / phase / "curves.png")
    lines = section_lines(phase)
    (ROOT / phase / "summary.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return lines


DOCS = Path(__file__).resolve().parents[1] / "docs"
BEGIN, END = "<!-- studies/adaptation.py {phase}: begin -->", "<!-- studies/adaptation.py {phase}: end -->"


def docs_block(phase: str) -> str:
    """PHASE's section as docs/adaptation.md holds it: between its markers, headings one level down."""
    lines = section_lines(phase, figure=f"adaptation/{phase}-curves.png")
    lines = ["#" + line if line.startswith("## ") else line for line in lines]
    return "\n".join([BEGIN.format(phase=phase), *lines, END.format(phase=phase)])


def publish(phase: str) -> None:
    """PHASE's section and figure into docs/adaptation.md (between its markers) and docs/adaptation/."""
    import shutil

    summary(phase)
    (DOCS / "adaptation").mkdir(exist_ok=True)
    shutil.copyfile(ROOT / phase / "curves.png", DOCS / "adaptation" / f"{phase}-curves.png")
    page = (DOCS / "adaptation.md").read_text()
    begin, end = BEGIN.format(phase=phase), END.format(phase=phase)
    block = docs_block(phase)
    if begin in page:
        page = page[:page.index(begin)] + block + page[page.index(end) + len(end):]
    else:
        page = page.rstrip("\n") + "\n\n" + block + "\n"
    (DOCS / "adaptation.md").write_text(page)


if __name__ == "__main__":
    command, phase = sys.argv[1], sys.argv[2]
    if command == "run":
        run_lane(phase, int(sys.argv[3]), int(sys.argv[4]))
    elif command == "summary":
        summary(phase)
    elif command == "publish":
        publish(phase)
    else:
        raise SystemExit(__doc__)
