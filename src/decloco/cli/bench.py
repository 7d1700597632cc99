"""``decloco bench``: the closed-loop engine against MuJoCo's open-loop rollout, same episodes."""

from __future__ import annotations

import json

import click
import mujoco
from rich.console import Console
from rich.table import Table

from decloco.bodies import build_model, resolve_body
from decloco.benchmark import (MIN_PAIRS, PAPER_STEPS, SCALING_EPISODES, SWEEP_WORLDS, WORKLOADS, PairedTiming,
                               batch_sweep, physics_ladder, rk4_like, run_bench)
from decloco.controllers import make_controller, random_params
from decloco.evolution.config import PRESETS, load_config
from decloco.cli.options import SECONDS, SEED, IntRange, backend_options, threads_option
from decloco.errors import UserError
from decloco.limits import MAX_PAIRS, MAX_POPSIZE, check_episode, check_memory
from decloco.simulation import SimulationConfig, default_threads


def register(cli: click.Group) -> None:
    cli.add_command(bench)


@click.command()
@click.option("--json", "as_json", is_flag=True, help="Print one JSON document instead of tables.")
@click.option("--episodes", type=IntRange(min=1), default=64, show_default=True, help="Episodes run together.")
@threads_option()
@click.option("--seconds", type=SECONDS, default=6.0, show_default=True, help="Episode length.")
@click.option("--body", default="spider", show_default=True, help="A standard body or a body file.")
@click.option("--workload", type=click.Choice(WORKLOADS), default="decloco", show_default=True,
              help="decloco: random DecLoco parameters (evaluate --random); sine: Revolve2's sine brain.")
@click.option("--pairs", type=IntRange(max=MAX_PAIRS), default=5, show_default=True,
              help=f"Interleaved (engine, rollout) pairs timed (at least {MIN_PAIRS}); the median ratio is reported.")
@click.option("--scaling/--no-scaling", default=None,
              help="Also time over thread counts and over 16, 64, 254 episodes (default: on for tables, off for --json).")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the decloco workload's parameters.")
@click.option("--no-torque-limit", is_flag=True, help="Lift the servo torque limit (as Revolve2's model has none).")
@backend_options
@click.option("--batches", default=",".join(map(str, SWEEP_WORLDS)), show_default=True, metavar="N,N,...",
              help="With --backend warp: episodes per batch to time, comma-separated.")
@click.option("--preset", type=click.Choice(PRESETS), default=None,
              help="Time this preset's search physics against RK4 at 1 ms on the same episodes, interleaved "
                   "(--json: search_vs_rk4, the ratio of simulated seconds per core-second).")
def bench(as_json, episodes, threads, seconds, body, workload, pairs, scaling, seed, no_torque_limit, backend,
          warp_device, batches, preset) -> None:
    """Physics steps per second of the closed-loop engine and of MuJoCo's open-loop rollout
    replaying the same episodes (same body, controls, start states and threads), interleaved.
    With --backend warp: steps per second of MuJoCo Warp against the batch size, and the paper's
    experiment projected from them. With --preset: that preset's search physics against RK4."""
    if preset is not None:
        _bench_preset(preset, body, episodes, threads or default_threads(), seconds, pairs, seed,
                      not no_torque_limit, as_json)
        return
    robot = build_model(resolve_body(body), torque_limited=not no_torque_limit)
    if backend == "warp":
        _bench_warp(robot, seconds, batches, warp_device or "cuda", seed, pairs, as_json)
        return
    cores = default_threads()
    threads = threads or cores  # 0 or not given: every core
    scaling = (not as_json) if scaling is None else scaling
    check_episode(seconds, SimulationConfig.control_period, "--seconds")
    most = max(episodes, *SCALING_EPISODES) if scaling else episodes
    # The open-loop rollout keeps every physics step's state and sensors of every episode.
    per_step = mujoco.mj_stateSize(robot.model, mujoco.mjtState.mjSTATE_FULLPHYSICS.value) + robot.model.nsensordata
    check_memory(8 * most * SimulationConfig(seconds=seconds).steps * per_step, f"{most} episodes of {seconds:g} s")
    console = Console(stderr=True)
    report = run_bench(
        robot, workload_name=workload, episodes=episodes, threads=threads, seconds=seconds, pairs=pairs,
        scaling=scaling, seed=seed, cores=cores,
        progress=None if as_json else (lambda message: console.print(f"[dim]timing {message}[/dim]")),
    )
    if as_json:
        click.echo(json.dumps(report.as_dict()))
        return
    machine = report.machine
    out = Console()
    out.print(
        f"{robot.body.name}, workload {workload}, {seconds:g} s episodes, "
        f"torque limit {'on' if robot.torque_limited else 'off'}; {machine['cpu']}, {machine['cores']} cores, "
        f"MuJoCo {machine['mujoco']}, load {machine['load_1min_before']:.2f} before, "
        f"{machine['load_1min_after']:.2f} after"
    )
    main = report.main
    out.print(_table("engine vs open-loop rollout, physics steps/s", [main]))
    out.print(
        f"ratio = engine / rollout of the pair with the median ratio, of {len(main.ratios)} interleaved pairs "
        f"(by CPU time instead: {main.cpu_ratio:.3f}); {main.mean_contacts:.2f} contacts per step; "
        f"the two left each core within "
        f"{main.max_end_difference_m:.1e} m of each other"
    )
    if report.threads_scaling:
        out.print(_table(f"scaling with threads ({episodes} episodes)", report.threads_scaling))
        out.print(_table(f"scaling with episodes ({threads} threads)", report.episodes_scaling))

def _bench_preset(name: str, body: str, episodes: int, threads: int, seconds: float, pairs: int, seed: int,
                  torque_limited: bool, as_json: bool) -> None:
    """The preset's search physics (its [simulation] integrator, timestep and control period)
    against RK4 at 1 ms with the same control period in seconds: the preset's controller kind,
    ``episodes`` random solutions from rest, the same on both, timed in interleaved rounds."""
    from dataclasses import replace

    config = load_config(preset=name)
    search = replace(config.simulation, seconds=seconds, torque_limited=torque_limited, perturbation=0.0,
                     backend="mujoco")
    check_episode(seconds, search.control_period, "--seconds", timestep=search.timestep)
    run = config.run
    controller = make_controller(run.controller, neighbours=run.neighbours, sinusoids=run.sinusoids, hidden=run.hidden)
    params = random_params(controller, episodes, seed)
    rk4, searched = physics_ladder(resolve_body(body), [rk4_like(search), search], controller, params,
                                   threads=threads, pairs=max(pairs, MIN_PAIRS))
    document = {"preset": name, "body": body, "controller": controller.name, "episodes": episodes, "threads": threads,
                "seconds": seconds, "search": searched, "rk4": rk4, "search_vs_rk4": searched["vs_first"]}
    if as_json:
        click.echo(json.dumps(document))
        return
    table = Table(title=f"preset {name}: its search physics against RK4 at 1 ms, {body}, {episodes} {controller.name} "
                        f"episodes of {seconds:g} s, {threads} thread(s)")
    for column in ("physics", "simulated s per core-s", "diverged", "rounds"):
        table.add_column(column, justify="right")
    for row in (rk4, searched):
        table.add_row(row["physics"], f"{row['simulated_s_per_core_s']:.2f}", str(row["diverged"]), str(len(row["wall_s"])))
    Console().print(table)
    Console().print(f"search_vs_rk4 = {searched['vs_first']:.2f} (median over interleaved rounds of RK4's wall time "
                    "over the search's, same episodes)")


def _bench_warp(robot, seconds: float, batches: str, device: str, seed: int, repeats: int, as_json: bool) -> None:
    try:
        worlds = [int(part) for part in batches.split(",")]
    except ValueError:
        raise UserError(f"--batches {batches!r}: give whole numbers of episodes, separated by commas") from None
    if not worlds or min(worlds) < 1 or max(worlds) > MAX_POPSIZE:
        raise UserError(f"--batches: each batch must be 1 to {MAX_POPSIZE} episodes, got {batches!r}")
    check_episode(seconds, SimulationConfig.control_period, "--seconds")
    config = SimulationConfig(seconds=seconds, torque_limited=robot.torque_limited, backend="warp", warp_device=device)
    console = Console(stderr=True)
    rows = batch_sweep([robot], config, worlds, repeats=max(1, min(repeats, 5)), seed=seed,
                       progress=None if as_json else (lambda message: console.print(f"[dim]timing {message}[/dim]")))
    from decloco.benchmark import workload
    from decloco.controllers import controller_names, make_controller
    from decloco.simulation.warp_engine import placement

    kinds = [make_controller(name) for name in controller_names()] + [workload("sine", 1)[0]]
    document = {"backend": "warp", "device": device, "body": robot.body.name, "seconds": seconds,
                "paper_steps": PAPER_STEPS, "rows": rows,
                "controllers": {kind.name: "device" if kind.on_device else "host" for kind in kinds}}
    if as_json:
        click.echo(json.dumps(document))
        return
    table = Table(title=f"MuJoCo Warp on {device}: {robot.body.name}, {seconds:g} s episodes, physics steps/s")
    for column in ("episodes", "steps/s", "first run (s)", "diverged", "paper experiment (h)"):
        table.add_column(column, justify="right")
    for row in rows:
        table.add_row(str(row["worlds_per_body"]), f"{row['steps_per_s']:,.0f}", f"{row['first_run_s']:.1f}",
                      str(row["diverged"]), f"{row['paper_experiment_hours']:.2f}")
    Console().print(table)
    Console().print(f"paper experiment: {PAPER_STEPS:.3g} RK4 steps (254 solutions x 4 bodies x 400 generations x 6000)")
    Console().print("where each controller's targets run on warp (timed above: decloco):")
    for kind in kinds:
        Console().print(f"  {placement(kind)}")


def _table(title: str, rows: list[PairedTiming]) -> Table:
    table = Table(title=title)
    for column in ("episodes", "threads", "engine", "rollout", "ratio", "ratio range", "pairs"):
        table.add_column(column, justify="right")
    for row in rows:
        table.add_row(
            str(row.episodes), str(row.threads), f"{row.engine_steps_per_s:,.0f}", f"{row.rollout_steps_per_s:,.0f}",
            f"{row.ratio:.3f}", f"{min(row.ratios):.3f}-{max(row.ratios):.3f}", str(len(row.ratios)),
        )
    return table
