"""The study report: docs/results.md, figures and shipped models regenerated from smoke runs."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from decloco.controllers import read_params

MANIFEST = """\
title = "Smoke study"
machine = "the test machine"
goal = "decloco"
paper = "paper"
paper_budget = ["paper"]
repeats = 4
transfer = "generated:3:9"

[[group]]
name = "decloco"
role = "shipped"
label = "DecLoco smoke"
runs = ["decloco-s0", "decloco-s1"]

[[group]]
name = "scn0"
role = "shipped"
runs = ["scn0-s0"]

[[group]]
name = "paper"
role = "baseline"
runs = ["paper-s0"]

[[group]]
name = "decloco-before"
role = "previous"
runs = ["decloco-s0"]

[[group]]
name = "pool"
role = "generalist"
runs = ["pool-s0"]
note = "20 generated bodies, 2 per generation"

[[group]]
name = "cpg"
role = "generalist"
runs = ["cpg-s0"]

[[group]]
name = "specialist-gecko"
role = "specialist"
runs = ["gecko-s0"]
note = "one body"

[[group]]
name = "fast"
role = "physics"
against = "decloco"
runs = ["fast-s1", "fast-s0"]
machine = "a laptop"
"""


@pytest.fixture(scope="module")
def study_dir(tmp_path_factory) -> Path:
    """Five smoke runs (0.25 s episodes, 2 generations of 8) and the manifest that lists them."""
    from decloco.cli import main

    root = tmp_path_factory.mktemp("study")
    runs = {"decloco-s0": ["--seed", "0"], "decloco-s1": ["--seed", "1"],
            "scn0-s0": ["--controller", "scn0"], "paper-s0": ["--seed", "2"], "gecko-s0": ["--bodies", "gecko"],
            "cpg-s0": ["--controller", "cpg"]}
    (root / "pool.toml").write_text('[run]\nbodies = ["generated:20:1"]\nbodies_per_generation = 2\n')
    runs["pool-s0"] = ["--config", str(root / "pool.toml")]
    (root / "fast.toml").write_text('[simulation]\nintegrator = "implicitfast"\n[judge]\nintegrator = "rk4"\n')
    runs.update({f"fast-s{seed}": ["--config", str(root / "fast.toml"), "--seed", str(seed)] for seed in (0, 1)})
    for name, extra in runs.items():
        main(["train", "--preset", "smoke", "--threads", "2", "--out", str(root / name), *extra])
    (root / "study.toml").write_text(MANIFEST + ADAPTATION.format(folder=PILOT.as_posix()))
    return root


# The adaptation pilot's committed runs (studies/adaptation.py): the report reads them, simulates nothing.
PILOT = Path(__file__).resolve().parent.parent / "studies" / "adaptation" / "pilot"
ADAPTATION = """
[adaptation]
folder = "{folder}"
pairs = [["generalist-body", "scratch-scn0"]]
minutes = 2.4
"""


def study_turn(study_dir: Path, run: str) -> float:
    """The median over the study's held-out bodies of ``run``'s median |net turn| per body (degrees,
    rounded as the page shows it), from the report's own cached episodes."""
    from decloco.reporting.episode_cache import EpisodeCache
    from decloco.reporting.study import load_study

    study = load_study(study_dir / "study.toml", threads=1, cache=EpisodeCache(study_dir / "cache"))
    (result,) = [result for group in study.transfer_groups for result in group.runs if result.run.path.name == run]
    held = result.transfer.group("other")
    return round(float(np.degrees(np.median([np.median(np.abs(body.terms["net_turn"][0])) for body in held]))))


def test_report_writes_the_document_figures_and_models_and_regenerates_them_exactly(run_cli, study_dir, tmp_path):
    out, models = tmp_path / "docs" / "results.md", tmp_path / "models"
    code, stdout, stderr = run_cli("report", str(study_dir / "study.toml"), "--out", str(out),
                                   "--models", str(models), "--threads", "2")
    assert code == 0, stderr
    text = out.read_text()
    for heading in ("## The goal", "## How much was luck", "## All bodies", "## Training vs test bodies",
                    "## Transfer to held-out bodies", "## Generalist vs specialist", "## Ablation", "## Fitness study",
                    "## Compute", "## Which of the paper's claims hold"):
        assert heading in text
    goal = text.split("Every shipped model (and every generalist group's selected seed)", 1)[1].split("##", 1)[0]
    assert [line.split("|")[1].strip() for line in goal.splitlines() if line.startswith("| ")][1:] == [
        "decloco", "scn0", "pool", "cpg"]
    luck = text.split("## How much was luck", 1)[1].split("## Figures", 1)[0]
    assert "| decloco | this one |" in luck and "| decloco-before | previous |" in luck
    transfer = text.split("## Transfer to held-out bodies", 1)[1].split("##", 1)[0]
    assert "3 bodies nobody trained on (`generated:3:9`, the median over 4 micro-perturbed" in transfer
    transfer, aggregates = transfer.split("Over every (seed, held-out body) pair", 1)
    rows = [line for line in transfer.splitlines() if line.startswith(("| decloco |", "| scn0 |", "| pool |"))]
    assert len(rows) == 3
    # rliable's aggregates over seeds x bodies, against the goal group; intervals over the 3 bodies
    assert "| group | seeds × bodies | IQM | ≥ 0.15 m | P(group > decloco) | verdict |" in aggregates
    assert "| decloco | 2 × 3 |" in aggregates and aggregates.count("| — | — |") == 1  # the reference itself
    (pool,) = [line for line in aggregates.splitlines() if line.startswith("| pool | 1 × 3 |")]
    # one seed: an interval over the bodies, but no verdict word (its one model's luck is not in it)
    assert pool.endswith("| untested (one seed) |") and "[" in pool.split("|")[5]
    assert "| decloco | decloco | spider, gecko (2) | 2 |" in rows[0] and "generated:20:1 (20) | 1 |" in rows[2]
    assert "- decloco: pool − decloco " in aggregates and "The generalist, `models/generalist.json`" in aggregates
    assert "95 % percentile bootstrap interval over seeds" in text
    # [adaptation]: the pilot's section and curves, from its runs and judged.json, after "Which inputs"
    adapted = text.split("## A body it has never seen, after 2.4 minutes", 1)[1].split("\n## ", 1)[0]
    assert text.index("## Which inputs") < text.index("## A body it has never seen") < text.index("## Physics")
    judged = json.loads((PILOT / "judged.json").read_text())
    for method in ("generalist-body", "scratch-scn0"):  # each final median: the re-measured one's, over 4 bodies
        median = np.median([value for key, value in judged.items() if key.startswith(method + "/")])
        assert f"| {method} | 4 | " in adapted and f"| {median:+.3f} [" in adapted.split(f"| {method} | 4 | ")[1], method
    assert "**generalist-body against scratch-scn0** (4 bodies, equal steps)" in adapted
    assert "generalist-all against" not in adapted  # only the pairs it names are compared
    assert "![Median dx over bodies against physics steps, adapted and from scratch](results/adaptation_curves.png)" \
        in adapted and "Goal (" not in adapted  # no pilot body is in the transfer set: no held-out goal
    figure = matplotlib.image.imread(out.parent / "results" / "adaptation_curves.png")
    assert figure.shape[0] > 200 and figure[..., :3].std() > 0.05  # drawn, not blank
    inputs = text.split("## Which inputs let a shared controller carry to new bodies", 1)[1].split("\n## ", 1)[0]
    assert "| cpg | cpg | Revolve2's CPG network, weights from grid positions | 1 |" in inputs
    assert "| held-out | held-out \\|xy\\| | turn | ≥ 0.15 m |" in inputs
    (cpg,) = [line.split(" | ") for line in inputs.splitlines() if line.startswith("| cpg |")]
    assert float(cpg[6]) == study_turn(study_dir, "cpg-s0")  # the turn: the held-out bodies' median, degrees
    assert "- cpg − decloco: " in inputs and "- cpg − scn0: " in inputs and "- cpg − pool" not in inputs  # same pool only
    physics = text.split("## Physics for search, physics for judgement", 1)[1].split("\n## ", 1)[0]
    (row,) = [line for line in physics.splitlines() if line.startswith("| fast |")]
    assert row.startswith("| fast | implicitfast, 1 ms | decloco | rk4, 1 ms | rk4, 1 ms | 1, 0 |")
    assert row.endswith(("| **at least as good** |", "| **not as good** |"))
    compute = text.split("## Compute", 1)[1].split("\n## ", 1)[0]  # each run's machine: its group's, or the study's
    assert next(line for line in compute.splitlines() if line.startswith("| fast-s0 |")).endswith(" | a laptop |")
    assert next(line for line in compute.splitlines() if line.startswith("| decloco-s0 |")).endswith(" | the study's |")
    every_body = text.split("## All bodies", 1)[1].split("\n## ", 1)[0]
    assert sum(line.startswith("| spider | ") for line in every_body.splitlines()) == 1 and "| babyb | test |" in every_body
    budget = text.split("## The paper's experiment at its budget", 1)[1].split("\n## ", 1)[0]
    assert "### paper: `paper-s0`" in budget and "paper. Generation 2 of 2: it stopped before generation 150" in budget
    assert "(results/paper_budget_fig6_paper.png)" in budget and "(results/paper_budget_fig7a_paper.png)" in budget
    assert [line.split(" | ")[0] for line in budget.splitlines() if line.startswith("| 1 |") or line.startswith("| 2 |")] == [
        "| 1", "| 2"]  # Figure 6 as numbers: generation 1 and the last
    claims = [line for line in budget.splitlines() if line.startswith(("- Figure ", "- Locomotion"))]
    assert claims[0].startswith("- Locomotion, the paper: ") and claims[1].startswith("- Figure 6, the paper: *the fitness tends to converge")
    assert "**not reached yet (generation 2 of 150)**" in claims[1]
    assert "**untested: no SCN-0 run at this budget**" in claims[-1]  # scn0 trained, but not at this budget
    figures = sorted(p.name for p in (tmp_path / "docs" / "results").iterdir())
    assert {"fig8_ablation.png", "displacement_decloco.png", "transfer_held_out.png"} <= set(figures)
    for name in figures:
        assert f"(results/{name})" in text
    # Shipped: the seed with the higher perturbed training fitness (as `evaluate --repeats 4` of
    # its best.json on its training bodies measures it), its log beside it, evaluable as a params file.
    logs = {seed: (study_dir / f"decloco-s{seed}" / "generations.csv").read_text() for seed in (0, 1)}
    finals = {}
    for seed in (0, 1):
        code, stdout, _ = run_cli("evaluate", str(study_dir / f"decloco-s{seed}" / "best.json"), "--bodies", "train",
                                  "--repeats", "4", "--json")
        assert code == 0
        finals[seed] = json.loads(stdout)["fitness"][0]
    assert finals[0] != finals[1]
    chosen = max(finals, key=finals.get)
    assert (models / "decloco.generations.csv").read_text() == logs[chosen]
    controller, params, metadata = read_params(models / "decloco.json")
    assert controller.name == "decloco" and metadata["study"]["run"] == f"decloco-s{chosen}"
    assert metadata["config"]["run"]["seed"] == chosen and (models / "scn0.json").is_file()
    assert not (models / "paper.json").exists() and not (models / "pool.json").exists()
    assert (models / "generalist.json").is_file() and (models / "generalist.generations.csv").is_file()
    # The same runs give the same bytes: from the cache (nothing simulated) and simulated afresh.
    first = {p.name: p.read_bytes() for p in (tmp_path / "docs" / "results").iterdir()}
    code, stdout, _ = run_cli("report", str(study_dir / "study.toml"), "--out", str(out), "--models", str(models))
    assert code == 0 and f"read from {study_dir / 'cache'} (" in stdout and "0 stale), 0 simulated" in stdout
    assert out.read_text() == text
    assert {p.name: p.read_bytes() for p in (tmp_path / "docs" / "results").iterdir()} == first
    # (the first report simulated every episode and the second read them all: the cache gives what
    # simulating gives; --no-cache: the next test)


def test_no_cache_simulates_every_episode_again_to_the_same_bytes_and_leaves_the_cache_alone(run_cli, study_dir,
                                                                                             tmp_path):
    manifest = tmp_path / "one.toml"
    manifest.write_text(f'title = "One run"\nmachine = "m"\ngoal = "decloco"\nrepeats = 2\n[[group]]\n'
                        f'name = "decloco"\nrole = "shipped"\nruns = ["{study_dir / "decloco-s0"}"]\n')
    out, models = tmp_path / "docs" / "results.md", tmp_path / "models"
    code, stdout, stderr = run_cli("report", str(manifest), "--out", str(out), "--models", str(models))
    assert code == 0 and "0 simulated" not in stdout, stderr
    text, stored = out.read_text(), {path: path.stat().st_mtime_ns for path in (tmp_path / "cache").iterdir()}
    code, stdout, stderr = run_cli("report", str(manifest), "--out", str(out), "--models", str(models), "--no-cache")
    assert code == 0 and "episodes:" not in stdout and out.read_text() == text, stderr
    assert {path: path.stat().st_mtime_ns for path in (tmp_path / "cache").iterdir()} == stored


def test_a_large_pool_is_re_run_on_the_bodies_its_run_measured_and_counted_per_drawn_body(run_cli, study_dir, tmp_path):
    from decloco.evolution.schedule import MEASURED_BODIES, measured_bodies
    from decloco.reporting.episode_cache import EpisodeCache
    from decloco.reporting.study import load_study

    # the report's own cache: what an earlier test of this file simulated is read, not simulated again
    study = load_study(study_dir / "study.toml", threads=2, cache=EpisodeCache(study_dir / "cache"))
    (pool,) = study.group("pool").runs
    assert len(pool.run.pool) == 20 and pool.training == tuple(measured_bodies(pool.run.pool, 0))
    assert len(pool.training) == MEASURED_BODIES and set(pool.training) <= set(pool.report.bodies)
    assert not any(name.startswith("gen-") for name in study.bodies)  # not in every run's table
    assert {pool.report.bodies[name].group for name in pool.training} == {"train"}
    out = tmp_path / "results.md"
    assert run_cli("report", str(study_dir / "study.toml"), "--out", str(out), "--models", str(tmp_path / "m"))[0] == 0
    row = next(line for line in out.read_text().split("## Compute", 1)[1].splitlines() if line.startswith("| pool-s0 |"))
    cells = [cell.strip() for cell in row.strip("|").split("|")]
    measures = 2 + len(pool.run.best.metadata["candidates"])  # a centre check per generation, the candidates
    assert cells[1] == "rk4, 1 ms"  # the physics of its training and its judge
    assert cells[2:5] == ["2", f"{8 * 2 * 2 * 2:,}", f"{measures * MEASURED_BODIES * 4:,}"]  # popsize·gens·k·repeats


def test_the_generalist_is_the_group_that_transfers_best_and_ships_with_its_pool(run_cli, study_dir, tmp_path):
    from decloco.reporting.episode_cache import EpisodeCache
    from decloco.reporting.results import Group, held_out_median
    from decloco.reporting.study import load_study

    study = load_study(study_dir / "study.toml", threads=2, cache=EpisodeCache(study_dir / "cache"))
    assert [group.name for group in study.transfer_groups] == ["decloco", "scn0", "pool", "cpg", "fast"]
    assert all(len(result.transfer.bodies) == 3 and result.transfer.repeats == 4
               for group in study.transfer_groups for result in group.runs)
    medians = {group.name: held_out_median(group) for group in study.transfer_groups if group.role != "physics"}
    assert len(set(medians.values())) == 4
    # Only groups of at least two seeds compete: here decloco alone, whatever the one-seed groups did.
    assert study.generalist.name == "decloco"
    single = [group for group in study.groups if group.name == "scn0"][0]
    twice = Group("scn0", "shipped", "", "", runs=[single.runs[0], single.runs[0]])
    raised = dataclasses.replace(study, groups=[twice if group is single else group for group in study.groups])
    expected = max(("decloco", "scn0"), key=medians.get)  # scn0's seed counted twice keeps its median
    assert raised.generalist.name == expected
    # A physics group is never the generalist: a copy of the best group's runs placed first would
    # win the tie if it were a candidate.
    best = study.generalist
    copy = Group("copy", "physics", "copy", "", runs=best.runs, against="decloco")
    assert dataclasses.replace(study, groups=[copy, *study.groups]).generalist is best
    models = tmp_path / "models"
    assert run_cli("report", str(study_dir / "study.toml"), "--out", str(tmp_path / "r.md"), "--models", str(models))[0] == 0
    controller, params, metadata = read_params(models / "generalist.json")
    selected = study.generalist.selected
    assert np.array_equal(params, selected.run.best.params) and metadata["study"]["group"] == study.generalist.name
    assert metadata["study"]["pool"] == list(selected.run.best.training_bodies)
    assert metadata["study"]["physics_steps"] == selected.physics_steps > 0
    assert metadata["study"]["transfer"]["body_set"] == "generated:3:9" and metadata["study"]["transfer"]["bodies"] == 3
    assert metadata["study"]["transfer"]["median_displacement_x"] == \
        selected.transfer.transfer()["other"]["median_displacement_x"]


def test_a_physics_group_is_compared_seed_by_seed_with_its_shipped_group_by_the_stated_rule(study_dir):
    from decloco.reporting.claims import (
        PHYSICS_HELD_OUT_MARGIN_M, PHYSICS_SIX_MARGIN_M, SIX, physics_comparisons,
    )
    from decloco.reporting.episode_cache import EpisodeCache
    from decloco.reporting.study import load_study

    study = load_study(study_dir / "study.toml", threads=2, cache=EpisodeCache(study_dir / "cache"))
    (comparison,) = physics_comparisons(study)
    fast = {result.seed: result for result in study.group("fast").runs}
    shipped = {result.seed: result for result in study.group("decloco").runs}
    assert comparison.seeds == (1, 0) and comparison.trained == "implicitfast, 1 ms" and comparison.judge == "rk4, 1 ms"
    assert {result.run.best.simulation.physics for result in fast.values()} == {"rk4, 1 ms"}  # judged on RK4

    def six(result):
        return np.mean([float(np.median(result.report.bodies[body].terms["displacement_x"][0])) for body in SIX])

    differences = [six(fast[seed]) - six(shipped[seed]) for seed in (1, 0)]  # paired by seed
    assert comparison.six_difference.value == pytest.approx(np.mean(differences), abs=1e-12)
    assert comparison.six[1] == pytest.approx(np.mean([six(shipped[0]), six(shipped[1])]), abs=1e-12)
    held = [fast[seed].held_out_median - shipped[seed].held_out_median for seed in (1, 0)]
    assert comparison.held_out_difference.value == pytest.approx(np.mean(held), abs=1e-12)
    assert comparison.held_out_difference.defined  # two pairs: an interval
    assert comparison.met == (np.mean(differences) >= -PHYSICS_SIX_MARGIN_M
                              and np.mean(held) >= -PHYSICS_HELD_OUT_MARGIN_M)
    # The rule's margins decide: a baseline far ahead turns the verdict.
    ahead = dataclasses.replace(comparison, six_difference=dataclasses.replace(
        comparison.six_difference, value=-PHYSICS_SIX_MARGIN_M - 1e-9))
    assert not ahead.met
    assert comparison.physics_steps == (np.mean([r.physics_steps for r in fast.values()]),
                                        np.mean([r.physics_steps for r in shipped.values()]))


def test_a_cached_body_is_read_back_exactly_and_a_changed_setting_misses(tmp_path):
    from decloco.controllers import make_controller, random_params
    from decloco.reporting.episode_cache import EpisodeCache
    from decloco.reporting.evaluation import evaluate_solutions, select_bodies
    from decloco.simulation import SimulationConfig

    controller, simulation = make_controller("decloco"), SimulationConfig(seconds=0.3)
    params = random_params(controller, 2, seed=3)
    cache = EpisodeCache(tmp_path / "cache")
    fresh = evaluate_solutions(controller, params, select_bodies("spider,gecko"), simulation=simulation, repeats=2,
                               perturb=1e-4, threads=2)
    first = evaluate_solutions(controller, params, select_bodies("spider"), simulation=simulation, repeats=2,
                               perturb=1e-4, threads=2, cache=cache)
    assert (cache.hits, cache.misses) == (0, 1)
    both = evaluate_solutions(controller, params, select_bodies("spider,gecko"), simulation=simulation, repeats=2,
                              perturb=1e-4, threads=2, cache=cache)
    assert (cache.hits, cache.misses) == (1, 2) and len(list(cache.folder.iterdir())) == 1
    for name in ("spider", "gecko"):
        for term, values in fresh.bodies[name].terms.items():
            assert np.array_equal(both.bodies[name].terms[term], values)
    assert np.array_equal(both.fitness, fresh.fitness) and np.array_equal(first.bodies["spider"].terms["fitness"],
                                                                         fresh.bodies["spider"].terms["fitness"])
    evaluate_solutions(controller, params, select_bodies("spider"), simulation=simulation, repeats=2, perturb=2e-4,
                       threads=2, cache=cache)
    evaluate_solutions(controller, params[:1], select_bodies("spider"), simulation=simulation, repeats=2,
                       perturb=1e-4, threads=2, cache=cache)
    assert (cache.hits, cache.misses) == (1, 4) and len(list(cache.folder.iterdir())) == 3
    for path in cache.folder.iterdir():  # a damaged file is simulated again
        path.write_bytes(b"not a zip")
    evaluate_solutions(controller, params, select_bodies("spider"), simulation=simulation, repeats=2, perturb=1e-4,
                       threads=2, cache=cache)
    assert cache.misses == 5


def test_a_file_older_than_a_term_serves_what_it_holds_until_a_caller_requires_the_term(tmp_path, monkeypatch):
    """A term added to the episodes since (net_turn) leaves an older file valid for its own terms,
    and a body added to it keeps the file's bodies and layout; a caller that requires the term is
    served nothing from it, and the file is then rewritten whole with the term, to the same bits."""
    from decloco.controllers import make_controller, random_params
    from decloco.reporting import evaluation
    from decloco.reporting.episode_cache import EpisodeCache
    from decloco.reporting.evaluation import evaluate_solutions, select_bodies
    from decloco.simulation import SimulationConfig

    controller, simulation = make_controller("decloco"), SimulationConfig(seconds=0.3)
    params = random_params(controller, 1, seed=3)
    cache = EpisodeCache(tmp_path / "cache")

    def run(names, **options):
        return evaluate_solutions(controller, params, select_bodies(names), simulation=simulation, repeats=2,
                                  perturb=1e-4, threads=1, cache=cache, **options)

    real = evaluation._simulate

    def before_the_term(*args):  # the episodes as decloco wrote them before net_turn was a term
        return {name: {term: values for term, values in terms.items() if term != "net_turn"}
                for name, terms in real(*args).items()}

    with monkeypatch.context() as patch:
        patch.setattr(evaluation, "_simulate", before_the_term)
        old = run("spider")
    (path,) = cache.folder.iterdir()
    assert "net_turn" not in old.bodies["spider"].terms and "median_abs_net_turn_deg" not in old.transfer()["train"]
    both = run("spider,babya")  # served for what it holds (checked: 0 stale), babya added in its layout
    assert (cache.hits, cache.misses, cache.stale) == (1, 2, 0)
    assert "net_turn" not in both.bodies["spider"].terms and "net_turn" not in EpisodeCache(cache.folder).load(
        cache.key(controller, params, simulation, evaluation.FitnessConfig(), repeats=2, noise=None, perturb=1e-4,
                  seed=0), select_bodies("babya"), simulation)["babya"]
    required = run("spider,babya", require=("net_turn",))  # simulated again, the file rewritten whole
    assert cache.misses == 4 and all("net_turn" in body.terms for body in required.bodies.values())
    for term in old.bodies["spider"].terms:
        assert np.array_equal(required.bodies["spider"].terms[term], old.bodies["spider"].terms[term])
    again = EpisodeCache(cache.folder)
    served = evaluate_solutions(controller, params, select_bodies("spider,babya"), simulation=simulation, repeats=2,
                                perturb=1e-4, threads=1, cache=again, require=("net_turn",))
    assert (again.hits, again.misses, again.stale) == (2, 0, 0) and list(cache.folder.iterdir()) == [path]
    assert np.array_equal(served.bodies["babya"].terms["net_turn"], required.bodies["babya"].terms["net_turn"])


def _cached_spider(cache, controller=None):
    from decloco.controllers import make_controller, random_params
    from decloco.reporting.evaluation import evaluate_solutions, select_bodies
    from decloco.simulation import SimulationConfig

    controller = controller or make_controller("decloco")
    return evaluate_solutions(controller, random_params(make_controller("decloco"), 1, seed=3),
                              select_bodies("spider"), simulation=SimulationConfig(seconds=0.1), repeats=1,
                              perturb=1e-4, threads=1, cache=cache)


def test_the_cache_misses_when_the_mjcf_builder_compiles_another_model(tmp_path, monkeypatch):
    from decloco.bodies import geometry
    from decloco.reporting.episode_cache import EpisodeCache

    cache = EpisodeCache(tmp_path / "cache")
    _cached_spider(cache)
    _cached_spider(cache)
    assert (cache.hits, cache.misses) == (1, 1)  # unchanged code: a hit
    # Changed code is another process, so another EpisodeCache (one process's keeps its models' digests).
    monkeypatch.setattr(geometry, "HINGE_ARMATURE", 0.02)  # the builder now writes another armature
    edited = EpisodeCache(cache.folder)
    changed = _cached_spider(edited)
    assert (edited.hits, edited.misses) == (0, 1)
    monkeypatch.undo()
    restored = EpisodeCache(cache.folder)
    again = _cached_spider(restored)
    assert (restored.hits, restored.misses) == (1, 0)
    assert not np.array_equal(changed.bodies["spider"].terms["displacement_x"],
                              again.bodies["spider"].terms["displacement_x"])


def test_the_cache_misses_when_a_controllers_targets_change(tmp_path, monkeypatch):
    """No digest of the source decides: the file's checked episode, simulated again, does."""
    from decloco.bodies.geometry import HINGE_RANGE
    from decloco.controllers import SCN
    from decloco.reporting.episode_cache import EpisodeCache

    cache = EpisodeCache(tmp_path / "cache")
    _cached_spider(cache)
    original = SCN.targets

    def halved(self, prepared, state, observation, t, xp=np):
        raw, state = original(self, prepared, state, observation, t, xp)
        return xp.clip(raw / 2, -HINGE_RANGE, HINGE_RANGE), state

    monkeypatch.setattr(SCN, "targets", halved)
    _cached_spider(EpisodeCache(cache.folder))  # a new process's cache object: it checks the file again
    again = EpisodeCache(cache.folder)
    monkeypatch.undo()
    _cached_spider(again)  # the file now holds the halved episodes: stale for today's code
    assert (again.hits, again.misses, again.stale) == (0, 1, 1)


def _one_ulp_more(raw, xp=np):
    return np.nextafter(raw, np.inf)


def test_a_change_of_one_ulp_in_the_targets_misses_and_a_refactor_that_keeps_the_bits_hits(tmp_path, monkeypatch):
    from decloco.bodies.geometry import HINGE_RANGE
    from decloco.controllers import SCN, networks
    from decloco.reporting.episode_cache import EpisodeCache

    cache = EpisodeCache(tmp_path / "cache")
    stored = _cached_spider(cache)
    original = SCN.targets

    def nudged(self, prepared, state, observation, t, xp=np):
        raw, state = original(self, prepared, state, observation, t, xp)
        return xp.clip(_one_ulp_more(raw), -HINGE_RANGE, HINGE_RANGE), state

    monkeypatch.setattr(SCN, "targets", nudged)
    checked = EpisodeCache(cache.folder)
    nudged_report = _cached_spider(checked)
    assert (checked.hits, checked.misses, checked.stale, checked.checked) == (0, 1, 1, 1)
    assert any(not np.array_equal(values, stored.bodies["spider"].terms[term])  # the check saw a real change
               for term, values in nudged_report.bodies["spider"].terms.items())
    monkeypatch.undo()
    _cached_spider(EpisodeCache(cache.folder))  # today's code again: rewrites the file

    # A refactor: the read-out renamed and written another way, same operations in the same order;
    # the module's source changed, its bits did not.
    def read_out_renamed(inputs, weights, xp=np):
        return networks.portable.contract("ehk,ek->eh", inputs, weights[..., 0], xp=xp)  # same sum, new name

    monkeypatch.setattr(networks, "read_out", read_out_renamed)
    refactored = EpisodeCache(cache.folder)
    same = _cached_spider(refactored)
    assert (refactored.hits, refactored.misses, refactored.stale, refactored.checked) == (1, 0, 0, 1)
    assert np.array_equal(same.bodies["spider"].terms["displacement_x"], stored.bodies["spider"].terms["displacement_x"])


def test_a_file_is_checked_once_per_process_on_the_episode_it_stores(tmp_path):
    from decloco.reporting.episode_cache import EpisodeCache

    cache = EpisodeCache(tmp_path / "cache")
    _cached_spider(cache)
    reader = EpisodeCache(cache.folder)
    for _ in range(3):
        _cached_spider(reader)
    assert (reader.hits, reader.misses, reader.checked) == (3, 0, 1)
    # A stored episode altered on disk (not what today's code gives) is caught by the check.
    (path,) = cache.folder.iterdir()
    with np.load(path) as stored:
        arrays = {name: stored[name] for name in stored.files}
    body = next(name for name in arrays if name.startswith("spider|"))
    arrays[body] = arrays[body].copy()
    arrays[body][:, -1, 0] += 1e-9
    np.savez_compressed(path, **arrays)
    altered = EpisodeCache(cache.folder)
    _cached_spider(altered)
    assert (altered.hits, altered.misses, altered.stale) == (0, 1, 1)


def test_report_numbers_are_the_runs_re_run(run_cli, study_dir, tmp_path):
    """The goal table's dx equals `decloco evaluate` of the shipped model."""
    out, models = tmp_path / "results.md", tmp_path / "models"
    assert run_cli("report", str(study_dir / "study.toml"), "--out", str(out), "--models", str(models))[0] == 0
    code, stdout, _ = run_cli("evaluate", str(models / "decloco.json"), "--bodies", "babya,gecko", "--repeats", "4",
                              "--json")
    assert code == 0
    bodies = {name: {"displacement_x": body["median"]["displacement_x"]}
              for name, body in json.loads(stdout)["bodies"].items()}  # the report's numbers are medians
    goal_rows = out.read_text().split("## The goal", 1)[1].split("## Figures", 1)[0]
    values = [line for line in goal_rows.splitlines() if line.startswith("| +") or line.startswith("| -")][0]
    cells = [cell.strip() for cell in values.strip("|").split("|")]
    assert float(cells[0]) == pytest.approx(bodies["babya"]["displacement_x"][0], abs=5e-4)
    assert float(cells[5]) == pytest.approx(bodies["gecko"]["displacement_x"][0], abs=5e-4)


@pytest.mark.parametrize("manifest, message", [
    ("", "no [[group]] of runs"),
    ('[[group]]\nname = "a"\nruns = ["missing"]\n', "missing: not a run directory"),
    ('[[group]]\nname = "a"\nrole = "hero"\nruns = ["x"]\n', "role must be one of"),
    ('goal = "b"\n[[group]]\nname = "a"\nruns = ["decloco-s0"]\n', "goal 'b' is not the name of a group"),
    ('goal = "a"\npaper = "p"\n[[group]]\nname = "a"\nruns = ["decloco-s0"]\n', "paper 'p' is not the name of a group"),
    ('colour = 1\n', "unknown key 'colour'"),
    ('[[group\n', "not valid TOML"),
    ('transfer = 3\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["decloco-s0"]\n', "transfer must be a body set"),
    ('transfer = "generated:x"\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["decloco-s0"]\n', "transfer: "),
    ('transfer = "test"\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["gecko-s0"]\n',
     "decloco trained on 'gecko', so it is not held out"),
    ('goal = "g"\ntransfer = "test"\n[[group]]\nname = "g"\nrole = "generalist"\nruns = ["gecko-s0"]\n',
     "g trained on 'gecko', so it is not held out"),
    ('[[group]]\nname = "decloco"\nrole = "generalist"\nruns = ["decloco-s0"]\n',
     "generalist groups are compared on held-out bodies: add transfer"),
    ('transfer = "generated:3:9"\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["decloco-s0"]\n'
     '[[group]]\nname = "f"\nrole = "physics"\nruns = ["fast-s0"]\n', "a physics group needs against = \"GROUP\""),
    ('transfer = "generated:3:9"\n[[group]]\nname = "decloco"\nrole = "shipped"\nagainst = "decloco"\n'
     'runs = ["decloco-s0"]\n', "against is for physics groups only"),
    ('transfer = "generated:3:9"\n[[group]]\nname = "decloco"\nrole = "baseline"\nruns = ["decloco-s0"]\n'
     '[[group]]\nname = "f"\nrole = "physics"\nagainst = "decloco"\nruns = ["fast-s0"]\n',
     "against 'decloco' is not the name of a shipped group"),
    ('transfer = "generated:3:9"\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["decloco-s0"]\n'
     '[[group]]\nname = "f"\nrole = "physics"\nagainst = "decloco"\nruns = ["decloco-s1"]\n',
     "decloco-s1 trained on the same physics as decloco (rk4, 1 ms)"),
    ('transfer = "generated:3:9"\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["scn0-s0"]\n'
     '[[group]]\nname = "f"\nrole = "physics"\nagainst = "decloco"\nruns = ["fast-s0"]\n',
     "trains decloco on spider, gecko, but decloco trains scn0"),
    ('transfer = "generated:3:9"\n[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["decloco-s1"]\n'
     '[[group]]\nname = "f"\nrole = "physics"\nagainst = "decloco"\nruns = ["fast-s0"]\n',
     "decloco has no run of seed 0 to pair fast-s0 with"),
    ('[[group]]\nname = "decloco"\nrole = "shipped"\nruns = ["decloco-s0"]\n'
     '[[group]]\nname = "f"\nrole = "physics"\nagainst = "decloco"\nruns = ["fast-s0"]\n',
     "physics groups are compared on held-out bodies: add transfer"),
    ('[[group]]\nname = "a"\nmachine = 3\nruns = ["decloco-s0"]\n', "machine must say in words what its runs"),
    ('transfer = "generated:3:9"\ntransfer_repeats = 0\n[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n',
     "transfer_repeats must be a whole number from 1 to"),
    ('[adaptation]\nfolder = "nowhere"\nminutes = 2\n[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n',
     "nowhere: no adaptation study there"),
    ('[adaptation]\nfolder = "{pilot}"\nminute = 2\n[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n',
     "[adaptation]: unknown key 'minute'"),
    ('[adaptation]\nfolder = "{pilot}"\npairs = [["generalist-body", "scratch-wave"]]\nminutes = 2\n'
     '[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n', "no finished run of the method 'scratch-wave'"),
    ('[adaptation]\nfolder = "{pilot}"\npairs = [["scratch-scn0", "generalist-body"]]\nminutes = 2\n'
     '[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n', "must be an adaptation and a search from scratch"),
    ('[adaptation]\nfolder = "{pilot}"\npairs = "generalist-body"\nminutes = 2\n'
     '[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n', "pairs must be a list of [adapted, from scratch]"),
    ('[adaptation]\nfolder = "{pilot}"\nminutes = 0\n[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n',
     "minutes must be the default adaptation's wall time"),
    ('[adaptation]\nfolder = "decloco-s0"\nminutes = 2\n[[group]]\nname = "decloco"\nruns = ["decloco-s0"]\n',
     "holds no finished run (METHOD/BODY-sSEED"),
])
def test_a_bad_manifest_is_one_line_and_writes_nothing(run_cli, study_dir, tmp_path, manifest, message):
    path = study_dir / f"bad-{abs(hash(manifest))}.toml"
    path.write_text(manifest.replace("{pilot}", PILOT.as_posix()))
    code, _, stderr = run_cli("report", str(path), "--out", str(tmp_path / "r.md"), "--models", str(tmp_path / "m"))
    assert code == 1 and message in stderr and len(stderr.strip().splitlines()) == 1
    assert not (tmp_path / "r.md").exists() and not (tmp_path / "m").exists()


def test_shipped_models_load_and_evaluate_to_what_training_recorded():
    """models/*.json: each re-runs on its first training body to what its run recorded: the
    selection's perturbed median (the run's own draws) or, for a deterministic run, its episode."""
    checked = {}  # a model shipped twice (the generalist is often a shipped group's seed) is re-run once
    for path in sorted((Path(__file__).parent.parent / "models").glob("*.json")):
        assert (path.parent / f"{path.stem}.generations.csv").is_file()
        record = json.loads(path.read_text())
        same = json.dumps({key: record.get(key) for key in ("controller", "params", "perturbed", "config")}, sort_keys=True)
        if same not in checked:
            checked[same] = reproduces_its_record(path)
        assert checked[same], path.name
    assert {p.stem for p in (Path(__file__).parent.parent / "models").glob("*.json")} >= {"decloco", "scn0", "mlp4"}


_REPRODUCED: dict[bytes, bool] = {}  # by the model's bytes: the tests below re-run models/wave.json once


def reproduces_its_record(path: Path) -> bool:
    document = path.read_bytes()
    if document not in _REPRODUCED:
        _REPRODUCED[document] = _reproduces_its_record(path)
    return _REPRODUCED[document]


def _reproduces_its_record(path: Path) -> bool:
    from decloco.bodies import build_model
    from decloco.evolution.training import SELECTION_STREAM
    from decloco.fitness import evaluate
    from decloco.reporting.evaluation import evaluate_solutions, select_bodies
    from decloco.reporting.runs import load_solution
    from decloco.simulation import make_engine
    from decloco.simulation.perturbation import episode_perturbations

    solution = load_solution(path)
    assert np.isfinite(solution.params).all()
    measured = solution.metadata.get("perturbed")
    body = solution.training_bodies[0] if measured is None else next(iter(measured["bodies"]))
    if measured is None:  # a run from before model selection: its best sample's training episode
        report = evaluate_solutions(solution.controller, solution.params[None], select_bodies(body),
                                    simulation=solution.simulation, fitness=solution.fitness,
                                    training=solution.training_bodies, threads=2)
        recorded = solution.metadata["terms"][body]
        return (report.bodies[body].mean("displacement_x")[0] == pytest.approx(recorded["displacement_x"], abs=1e-9)
                and report.bodies[body].mean("fitness")[0] == pytest.approx(recorded["fitness"], abs=1e-9))
    pool = {candidate.name: candidate for candidate in select_bodies(",".join(solution.training_bodies))}
    robot = build_model(pool[body], **solution.simulation.model_options())
    key = (solution.metadata["config"]["run"]["seed"], SELECTION_STREAM)
    noise = episode_perturbations(body, robot.num_hinges, solution.simulation.num_controls, measured["perturbation"],
                                  key, measured["repeats"], 1)
    with make_engine([robot], solution.simulation, 2) as engine:
        evaluation = evaluate(engine, solution.controller, solution.params[None], solution.fitness,
                              repeats=measured["repeats"], target_noise=[noise])
    recorded = measured["bodies"][body]
    return all(float(np.median(evaluation.per_episode[body][term][0])) == pytest.approx(recorded[term]["median"], abs=1e-9)
               for term in ("displacement_x", "fitness"))


def test_a_selected_model_reproduces_its_perturbed_record_and_a_changed_one_does_not(tmp_path):
    """The check above can fail: the same model with its parameters nudged does not reproduce.
    (A shipped model: runs trained before decloco.portable, such as studies/optimizers/, hold
    records of the arithmetic they ran on; a chaotic one reproduces only there, benchmarks/RESULTS.md §0.)"""
    shipped = Path(__file__).parent.parent / "models" / "wave.json"
    assert reproduces_its_record(shipped)
    document = json.loads(shipped.read_text())
    document["params"][0] += 0.05
    (tmp_path / "nudged.json").write_text(json.dumps(document))
    assert not reproduces_its_record(tmp_path / "nudged.json")


def test_an_evaluations_cache_key_is_the_same_in_every_process():
    """The key is a pure function of the evaluation and the arithmetic below decloco: a process that
    has imported torch (and so numpy's BLAS) or not, and any memory layout, gives the same key."""
    import subprocess
    import sys

    script = ("import sys\n"
              "if sys.argv[1] == 'torch':\n    import torch\n"
              "from decloco.controllers import make_controller, random_params\n"
              "from decloco.fitness import FitnessConfig\n"
              "from decloco.reporting.episode_cache import EpisodeCache\n"
              "from decloco.simulation import SimulationConfig\n"
              "c = make_controller('mlp4')\n"
              "print(EpisodeCache.key(c, random_params(c, 1, 0), SimulationConfig(), FitnessConfig(), repeats=2, "
              "noise=None, perturb=1e-4, seed=0))\n")
    keys = {subprocess.run([sys.executable, "-c", script, mode], capture_output=True, text=True, check=True).stdout
            for mode in ("plain", "torch", "plain")}
    assert len(keys) == 1


def test_a_setting_added_to_the_physics_keeps_every_key_at_its_default_and_is_another_evaluation_away(monkeypatch):
    """The committed cache's keys do not move when a knob is added: the defaults of settings
    newer than the format are left out of the key, and the same evaluation keys as it always did."""
    from dataclasses import dataclass, replace

    from decloco.controllers import make_controller, random_params
    from decloco.fitness import FitnessConfig
    from decloco.reporting import episode_cache
    from decloco.simulation import SimulationConfig

    monkeypatch.setattr(episode_cache, "arithmetic", lambda: {"mujoco": "4.0.1", "libm": "glibc 2.36 fma"})
    controller = make_controller("mlp4")
    params = random_params(controller, 1, 0)

    def key(simulation, fitness=FitnessConfig()):
        return episode_cache.EpisodeCache.key(controller, params, simulation, fitness, repeats=2, noise=None,
                                              perturb=1e-4, seed=0)

    assert key(SimulationConfig()) == "d5623414578da92a822f77c5"  # what this evaluation's key has been since FORMAT 3
    assert key(SimulationConfig(iterations=100, collisions="all")) == key(SimulationConfig())
    assert len({key(SimulationConfig()), key(SimulationConfig(iterations=10)), key(SimulationConfig(cone="elliptic")),
                key(SimulationConfig(collisions="floor")), key(SimulationConfig(seconds=5.0))}) == 5

    @dataclass(frozen=True)
    class Wider(FitnessConfig):
        heading_weight: float = 0.0

    assert key(SimulationConfig(), Wider()) == key(SimulationConfig())
    assert key(SimulationConfig(), replace(Wider(), heading_weight=0.5)) != key(SimulationConfig())


def test_a_caches_memo_of_compiled_models_gives_the_keys_compiling_gives():
    from decloco.bodies import body_set
    from decloco.reporting.episode_cache import body_key
    from decloco.simulation import SimulationConfig

    memo: dict = {}
    for simulation in (SimulationConfig(), SimulationConfig(integrator="implicitfast", timestep=0.002)):
        for body in body_set("spider,gecko,generated:2:4"):
            assert body_key(body, simulation, memo) == body_key(body, simulation)
            assert body_key(body, simulation, memo) == body_key(body, simulation, memo)
    assert len(memo) == 8 and len(set(memo.values())) == 8  # one compiled model per (body, physics), all different
