"""Issue 38's pilot: which levers make a shared controller carry straight to new bodies?

Each pilot is one seed (0) of one lever at the implicitfast x3 budget judged on RK4: the study
preset's walking formulation with SNES (studies/configs/opt-snes-implicitfast.toml), popsize 32,
60 generations on implicitfast at 1 ms, 2 micro-perturbed episodes per body, the paper's four
training bodies; every centre check and the final selection on RK4. Runs:

- ``wave-forward``: the baseline at this budget (the wave, paying dx);
- ``wave-straight``: the fitness that pays for walking straight, D = w_d (dx - |dy|);
- ``urma-straight``: URMA's hinge descriptions and the core's body-frame state, paying straight;
- ``wave-fresh-straight``: the wave paying straight, on four bodies drawn fresh every generation
  from ``mirrored:generated:400:3`` (400 generated bodies, each beside its left-right mirror; a
  generator seed that is neither the development set's nor the held-out set's), at the same
  episodes per generation as the four fixed bodies.

The first ``urma-straight`` (commit 2719444) read the core's angular velocity unscaled and did not
learn on its own training bodies (docs/fitness-study.md §12 keeps its numbers); ``urma`` now reads
it in units of 10 rad/s, and its run was trained again under the same name. The second round
(``urma-straight`` again and ``wave-fresh-straight``) is judged by the same rule against the same
baseline, written before its runs (2026-12-22, session 24).

Measured on the development set ``generated:20:5`` (never the held-out set), 8 micro-perturbed
RK4 episodes of 6 s per body (seed 0): each body's median dx, median |xy| and median net turn
|yaw| (the core's heading at the end, degrees); the share of bodies whose median dx reaches
0.15 m; and the median over bodies of the net turn.

Decision rule, written before the runs: a lever is taken to three seeds (the study on
generated:100:9, babyb and gecko) when its pilot's share of dev bodies at >= 0.15 m is at least
the baseline's plus 10 points, or its median net turn is at most half the baseline's with a share
no lower. One seed decides nothing about the levers' effects (untested, one seed); it only picks
what the three-seed study runs. Two lanes, one thread each; a stopped run resumes exactly::

    .venv/bin/python studies/levers.py run A & .venv/bin/python studies/levers.py run B
    .venv/bin/python studies/levers.py measure     # studies/levers/measures.json and a table

Round 3 (written 2026-12-24, session 27, before its measurement): by that rule no lever was taken
(``wave-straight`` 50 % against 45 %, a net turn of 48 against 61 deg), but 20 bodies cannot
separate levers: a share's standard error there is about 11 points. So the same four pilot models,
untrained further, are measured on 100 fresh development bodies, ``generated:100:6`` (a generator
seed no run trained on or was measured on: not the round-2 set, the held-out set, nor any pool),
the same 8 episodes per body::

    .venv/bin/python studies/levers.py measure generated:100:6   # studies/levers/measures-generated-100-6.json

Its rule, the same thresholds with a paired interval: a lever is taken to three seeds when its share
of bodies at >= 0.15 m is at least the baseline's plus 10 points and the 95 % paired bootstrap
interval over the bodies of (its share - the baseline's) lies above 0; or when its median net turn
is at most half the baseline's with a share no lower. Still one seed each: it picks, it does not
conclude.

The budget lever on the same 100 bodies (written 2026-12-24, session 28, before its measurement):
every pilot above trains 60 generations; the shipped models/wave.json is the same wave at the
study's 20 generations on RK4 (the report's pick of its three seeds, so if anything favoured). It is
measured the same way, beside the pilots::

    .venv/bin/python studies/levers.py reference generated:100:6   # "shipped-wave" in the same file

and the three times the budget counts as a lever that helps when wave-forward's share is at least
the shipped wave's plus 10 points with the paired interval above 0 (the round-3 rule, the shipped
wave as the baseline).

A portfolio (written 2026-12-24, session 28, before its measurement): the four models that walk
(the shipped wave, wave-forward, wave-straight, urma-straight) walk different bodies. Per body,
the one of the four with the highest median dx on the 8 episodes measured above (seed 0) is
picked, and judged on 8 fresh micro-perturbed RK4 episodes (seed 1), so the pick's luck is not
counted::

    .venv/bin/python studies/levers.py portfolio generated:100:6   # "portfolio" in the same file

It is a lever worth building (a zero-shot pick among shared controllers on a new body) when its
share at >= 0.15 m on the fresh episodes is at least the shipped wave's plus 10 points, with the
paired interval over the bodies above 0. The shipped wave's own share on the fresh episodes is
measured beside it, so both sides are judged on seed 1.

On the development set it was (docs/fitness-study.md §12). The same pick on the held-out set
(written 2026-12-24, session 28, before its measurement; the portfolio's four models were chosen
on the development set and nothing is tuned here): on each body of ``generated:100:9``, the four
models' median dx over 8 episodes (seed 0), the best of them judged on 8 fresh episodes (seed 1),
beside the shipped wave on the same fresh episodes; two lanes of one thread, then the merge::

    .venv/bin/python studies/levers.py held-out LANE 2    # levers/held-out-laneLANE.json
    .venv/bin/python studies/levers.py held-out-merge 2   # levers/held-out.json and the verdict

Read by the same rule: the pick carries better than the shipped wave when its share at >= 0.15 m
is at least the wave's plus 10 points with the paired interval above 0. Beside it the share is
set against issue 38's goal share (50 %), as what a user with a new body gets from a pick, not as
the goal's verdict (the goal asks for one shared controller); and the median net turn is reported.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent / "levers"
DECLOCO = str(Path(sys.executable).with_name("decloco"))
DEV_SET, REPEATS, SEED, GENERATIONS = "generated:20:5", 8, 0, 60
RUNS = {  # name -> (controller, fitness distance, [run] settings beside the base config's)
    "wave-forward": ("wave", "forward", ""),
    "wave-straight": ("wave", "straight", ""),
    "urma-straight": ("urma", "straight", ""),
    "wave-fresh-straight": ("wave", "straight", 'bodies = ["mirrored:generated:400:3"]\nbodies_per_generation = 4\n'),
}
LANES = {"A": ("wave-straight", "wave-forward"), "B": ("urma-straight",), "C": ("wave-fresh-straight",)}


def train(name: str) -> None:
    controller, distance, run_settings = RUNS[name]
    folder = ROOT / f"{name}-s{SEED}"
    if (folder / "checkpoint.pkl").is_file():
        command = [DECLOCO, "train", "--resume", str(folder), "--threads", "1"]
    else:
        ROOT.mkdir(parents=True, exist_ok=True)
        config = ROOT / (f"{name}.toml" if run_settings else f"{distance}.toml")
        base = (Path(__file__).resolve().parent / "configs" / "opt-snes-implicitfast.toml").read_text()
        assert base.count("[run]\n") == 1
        config.write_text(base.replace("[run]\n", "[run]\n" + run_settings) + f'\n[fitness]\ndistance = "{distance}"\n')
        command = [DECLOCO, "train", "--preset", "study", "--config", str(config), "--controller", controller,
                   "--seed", str(SEED), "--generations", str(GENERATIONS), "--threads", "1", "--out", str(folder)]
    subprocess.run(command, check=True)


def net_turns(controller, params, robots, config, seed: int = SEED) -> list[dict]:
    """Per body: median dx, |xy| and |net turn| (degrees) over REPEATS perturbed RK4 episodes
    (the perturbations drawn from ``seed``)."""
    from decloco.simulation import Engine
    from decloco.simulation.perturbation import episode_perturbations

    rows = []
    with Engine(robots, config=config, threads=1) as engine:
        for robot in robots:
            noise = episode_perturbations(robot.body.name, robot.num_hinges, config.num_controls, 1e-4, (seed,),
                                          REPEATS, 1)
            (episodes,) = engine.run(controller, np.tile(params, (REPEATS, 1)), bodies=[robot.body.name],
                                     target_noise=[noise])
            yaw = np.degrees(episodes.net_turn)
            moved = episodes.core_end - episodes.core_start
            rows.append({"body": robot.body.name, "dx": float(np.median(moved[:, 0])),
                         "xy": float(np.median(np.hypot(moved[:, 0], moved[:, 1]))),
                         "turn": float(np.median(np.abs(yaw)))})
    return rows


def summarise(rows: list[dict]) -> dict:
    """``net_turns``' rows with the set's numbers: the share at >= 0.15 m and the medians over bodies."""
    dx = np.array([row["dx"] for row in rows])
    return {"bodies": rows, "share_015": float(np.mean(dx >= 0.15)), "median_dx": float(np.median(dx)),
            "median_xy": float(np.median([row["xy"] for row in rows])),
            "median_turn": float(np.median([row["turn"] for row in rows]))}


def described(summary: dict) -> str:
    return (f"share >= 0.15 m {summary['share_015']:.0%}, median dx {summary['median_dx']:+.3f} m, "
            f"|xy| {summary['median_xy']:.3f} m, net turn {summary['median_turn']:.0f} deg")


PORTFOLIO = ("shipped-wave", "wave-forward", "wave-straight", "urma-straight")


def portfolio_models() -> dict:
    """PORTFOLIO's (controller, params): the pilots' selected models and the shipped wave."""
    from decloco.controllers import read_params

    files = {name: ROOT / f"{name}-s{SEED}" / "best.json" for name in PORTFOLIO if name != "shipped-wave"}
    files["shipped-wave"] = Path(__file__).resolve().parent.parent / "models" / "wave.json"
    return {name: read_params(files[name])[:2] for name in PORTFOLIO}


def measure(dev_set: str = DEV_SET) -> None:
    import decloco
    from decloco.bodies import build_model
    from decloco.controllers import read_params
    from decloco.simulation import SimulationConfig

    robots = [build_model(body) for body in decloco.bodies(dev_set)]
    round_three = dev_set != DEV_SET
    out = ROOT / ("measures.json" if not round_three else f"measures-{dev_set.replace(':', '-')}.json")
    document = {}
    for name in RUNS:
        best = ROOT / f"{name}-s{SEED}" / "best.json"
        if not best.is_file() or json.loads(best.read_text()).get("kind") != "selected":
            print(f"{name}: not finished")
            continue
        controller, params, _ = read_params(best)
        document[name] = summarise(net_turns(controller, params, robots, SimulationConfig()))
        print(f"{name}: {described(document[name])}", flush=True)
    base = document.get("wave-forward")
    for name, row in document.items():
        if base is None or name == "wave-forward":
            continue
        gain = row["share_015"] >= base["share_015"] + 0.10
        if round_three:  # the paired interval over the bodies of the share's difference
            low, high = paired_share_interval(row["bodies"], base["bodies"])
            row["share_difference_interval"] = [low, high]
            print(f"{name} - wave-forward: share {row['share_015'] - base['share_015']:+.0%} "
                  f"[{low:+.0%}, {high:+.0%}]")
            gain = gain and low > 0
        taken = gain or (row["median_turn"] <= base["median_turn"] / 2 and row["share_015"] >= base["share_015"])
        row["taken"] = bool(taken)
        print(f"{name}: {'taken to three seeds' if taken else 'not taken'} by the rule (untested, one seed)")
    # what `reference` and `portfolio` added to the file stays (they read these rows; re-run them after)
    kept = {key: value for key, value in (json.loads(out.read_text()) if out.is_file() else {}).items()
            if key not in RUNS}
    out.write_text(json.dumps({**document, **kept}, indent=1) + "\n")


def reference(dev_set: str) -> None:
    """models/wave.json (20 generations) measured as the pilots are, into the set's measures file,
    against wave-forward (60 generations) by the round-3 rule with the shipped wave as baseline."""
    import decloco
    from decloco.bodies import build_model
    from decloco.controllers import read_params
    from decloco.simulation import SimulationConfig

    out = ROOT / f"measures-{dev_set.replace(':', '-')}.json"
    document = json.loads(out.read_text())
    robots = [build_model(body) for body in decloco.bodies(dev_set)]
    controller, params, _ = read_params(Path(__file__).resolve().parent.parent / "models" / "wave.json")
    shipped = {**summarise(net_turns(controller, params, robots, SimulationConfig())), "reference": "models/wave.json"}
    forward = document["wave-forward"]
    low, high = paired_share_interval(forward["bodies"], shipped["bodies"])
    helps = forward["share_015"] >= shipped["share_015"] + 0.10 and low > 0
    shipped["budget_lever"] = {"difference": forward["share_015"] - shipped["share_015"], "interval": [low, high],
                               "helps": bool(helps)}
    document["shipped-wave"] = shipped
    print(f"shipped-wave: {described(shipped)}")
    print(f"wave-forward (60 generations) - shipped wave (20): share {forward['share_015'] - shipped['share_015']:+.0%} "
          f"[{low:+.0%}, {high:+.0%}]: the budget {'helps' if helps else 'does not help'} by the rule")
    out.write_text(json.dumps(document, indent=1) + "\n")


def portfolio(dev_set: str) -> None:
    """Per body the model of PORTFOLIO with the highest median dx on the measured episodes (seed
    0), judged on 8 fresh episodes (seed 1) beside the shipped wave on the same fresh episodes."""
    import decloco
    from decloco.bodies import build_model
    from decloco.simulation import SimulationConfig

    out = ROOT / f"measures-{dev_set.replace(':', '-')}.json"
    document = json.loads(out.read_text())
    robots = {body.name: build_model(body) for body in decloco.bodies(dev_set)}
    models = portfolio_models()
    measured = {name: {row["body"]: row["dx"] for row in document[name]["bodies"]} for name in PORTFOLIO}
    names = [row["body"] for row in document["shipped-wave"]["bodies"]]
    picks = {body: max(PORTFOLIO, key=lambda name: measured[name][body]) for body in names}  # first on a tie
    fresh, shipped = [], []
    for body in names:
        controller, params = models[picks[body]]
        (row,) = net_turns(controller, params, [robots[body]], SimulationConfig(), seed=1)
        fresh.append({**row, "model": picks[body]})
        controller, params = models["shipped-wave"]
        (row,) = net_turns(controller, params, [robots[body]], SimulationConfig(), seed=1)
        shipped.append(row)
    summary = {}
    for name, rows in (("portfolio", fresh), ("shipped-wave-fresh", shipped)):
        summary[name] = summarise(rows)
        print(f"{name} (fresh episodes, seed 1): {described(summary[name])}")
    low, high = paired_share_interval(fresh, shipped)
    difference = summary["portfolio"]["share_015"] - summary["shipped-wave-fresh"]["share_015"]
    worth = difference >= 0.10 and low > 0
    summary["portfolio"]["against_shipped_wave"] = {"difference": difference, "interval": [low, high],
                                                    "worth_building": bool(worth)}
    summary["portfolio"]["picked"] = {name: sum(pick == name for pick in picks.values()) for name in PORTFOLIO}
    print(f"portfolio - shipped wave: share {difference:+.0%} [{low:+.0%}, {high:+.0%}]: "
          f"{'worth building' if worth else 'not worth building'} by the rule (untested, one seed each)")
    document.update(summary)
    out.write_text(json.dumps(document, indent=1) + "\n")


HELD_OUT = "generated:100:9"


def held_out_lane(lane: int, lanes: int) -> None:
    """The pick on this lane's share of the held-out bodies (every LANES-th from LANE)."""
    import decloco
    from decloco.bodies import build_model
    from decloco.simulation import SimulationConfig

    models = portfolio_models()
    out = ROOT / f"held-out-lane{lane}.json"
    done = json.loads(out.read_text()) if out.is_file() else {}
    for body in decloco.bodies(HELD_OUT)[lane::lanes]:
        if body.name in done:
            continue
        robot = build_model(body)
        measured = {name: net_turns(*models[name], [robot], SimulationConfig())[0] for name in PORTFOLIO}
        pick = max(PORTFOLIO, key=lambda name: measured[name]["dx"])  # the first on a tie
        (shipped,) = net_turns(*models["shipped-wave"], [robot], SimulationConfig(), seed=1)
        judged = shipped if pick == "shipped-wave" else net_turns(*models[pick], [robot], SimulationConfig(), seed=1)[0]
        done[body.name] = {"measured": measured, "pick": pick, "judged": judged, "shipped_fresh": shipped}
        out.write_text(json.dumps(done, indent=1) + "\n")  # a stopped lane goes on from the next body
        print(f"{body.name}: {pick} {judged['dx']:+.3f} m (shipped wave {shipped['dx']:+.3f} m)", flush=True)


def held_out_merge(lanes: int) -> None:
    import decloco

    done = {}
    for lane in range(lanes):
        done.update(json.loads((ROOT / f"held-out-lane{lane}.json").read_text()))
    names = [body.name for body in decloco.bodies(HELD_OUT)]
    missing = [name for name in names if name not in done]
    if missing:
        sys.exit(f"{len(missing)} held-out bodies not measured yet (first: {missing[0]})")
    summary = {"set": HELD_OUT, "portfolio": list(PORTFOLIO)}
    for key, label in (("judged", "pick"), ("shipped_fresh", "shipped-wave")):
        summary[label] = summarise([{"body": name, **done[name][key]} for name in names])
        print(f"{label} (fresh episodes, seed 1): {described(summary[label])}")
    low, high = paired_share_interval(summary["pick"]["bodies"], summary["shipped-wave"]["bodies"])
    difference = summary["pick"]["share_015"] - summary["shipped-wave"]["share_015"]
    better = difference >= 0.10 and low > 0
    summary["pick"]["against_shipped_wave"] = {"difference": difference, "interval": [low, high],
                                               "carries_better": bool(better)}
    summary["pick"]["picked"] = {name: sum(done[body]["pick"] == name for body in names) for name in PORTFOLIO}
    print(f"pick - shipped wave: share {difference:+.0%} [{low:+.0%}, {high:+.0%}]: "
          f"{'carries better' if better else 'does not carry better'} by the rule; against issue 38's 50 %: "
          f"{summary['pick']['share_015']:.0%} (a pick among four, not one controller)")
    (ROOT / "held-out.json").write_text(json.dumps(summary, indent=1) + "\n")


def paired_share_interval(rows: list[dict], base: list[dict]) -> tuple[float, float]:
    """95 % percentile bootstrap interval of (share at >= 0.15 m) - (the baseline's), bodies resampled
    in pairs (the same body under both models): the report's own bootstrap."""
    from decloco.reporting.statistics import _difference, percentile_interval

    assert [row["body"] for row in rows] == [row["body"] for row in base]
    walks = [(np.array([row["dx"] for row in side]) >= 0.15).astype(float) for side in (rows, base)]
    return percentile_interval(tuple(walks), _difference, paired=True)


if __name__ == "__main__":
    if sys.argv[1:2] == ["run"]:
        for run_name in LANES[sys.argv[2]]:
            train(run_name)
    elif sys.argv[1:2] == ["measure"]:
        measure(*sys.argv[2:3])
    elif sys.argv[1:2] == ["reference"] and len(sys.argv) == 3:
        reference(sys.argv[2])
    elif sys.argv[1:2] == ["portfolio"] and len(sys.argv) == 3:
        portfolio(sys.argv[2])
    elif sys.argv[1:2] == ["held-out"] and len(sys.argv) == 4:
        held_out_lane(int(sys.argv[2]), int(sys.argv[3]))
    elif sys.argv[1:2] == ["held-out-merge"] and len(sys.argv) == 3:
        held_out_merge(int(sys.argv[2]))
    else:
        sys.exit(__doc__)
