"""The Python API at the top: what the commands do, as functions that return the objects they print.

    import decloco

    decloco.bodies("train,generated:10:1")            # [Body, ...]: any body set, as --bodies takes it
    run = decloco.train("runs/mine", preset="smoke", controller="wave", generations=2)   # a Run
    run = decloco.adapt("generalist", "my-body.json", "runs/my-body")   # a shared start, searched on a new body
    model = decloco.load("models/decloco.json")       # a run directory -> Run, a params file -> SavedSolution
    report = decloco.evaluate(model, "babyb,gecko", repeats=8)   # a Report, as decloco evaluate prints it
    report.bodies["gecko"].median("displacement_x")    # (solutions,): metres along x

``import decloco`` stays light: these load the engine (and torch, for training) when first called.
Errors are ``decloco.UserError``: the one line the command line would print.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from decloco.bodies import TRAIN_BODIES, Body, body_set
from decloco.controllers import Controller, make_controller
from decloco.errors import UserError
from decloco.evolution import Config, Observer, load_config
from decloco.evolution.config import judge_control_period
from decloco.fitness import FitnessConfig
from decloco.limits import check_episode
from decloco.reporting.evaluation import Report, evaluate_solutions
from decloco.reporting.runs import Run, SavedSolution, load_run, load_solution
from decloco.simulation import SimulationConfig
from decloco.simulation.perturbation import DEFAULT_SIGMA

Source = str | Path | Run | SavedSolution


def load(path: str | Path) -> Run | SavedSolution:
    """A run directory as a ``Run`` (``.best``: its selected solution; ``.generations``: its
    log, column -> array), or a params file (``best.json``, ``models/*.json``) as a
    ``SavedSolution`` (``.controller``, ``.params``, and the settings it was trained with)."""
    path = Path(path)
    return load_run(path) if path.is_dir() else load_solution(path)


def train(out: str | Path, *, preset: str = "quick", config: str | Path | Config | None = None,
          sections: dict[str, dict] | None = None, observers: Sequence[Observer] = (), progress: bool = True,
          ray_address: str | None = None, **run) -> Run:
    """Train a new run into the run directory ``out`` (it must not exist or be empty); returns it.

    preset: the settings to start from (a preset: paper, demo, quick, smoke, study); config: a TOML file (its values
    override the preset's) or a ``Config`` used as it is; ``**run``: [run] keys, as
    ``decloco train``'s flags set them (controller, bodies, generations, popsize, seed, threads,
    actors, ...); sections: any other section's keys, e.g. ``{"simulation": {"backend": "warp"}}``.
    Every value is checked as the command line checks it; ``log=["tensorboard", ...]`` (``[run]
    log``) logs to those experiment trackers too (docs/trackers.md). observers: more
    ``evolution.Observer``s told of every generation; progress: the command line's progress display.
    """
    from decloco.evolution.runner import train as run_training
    from decloco.trackers import make_trackers

    if isinstance(config, Config):
        if run or sections:
            raise UserError("train: with a Config, set its values in it, not as keywords")
        settings = config
    else:
        overrides = {section: dict(values) for section, values in (sections or {}).items()}
        if run:
            if isinstance(run.get("bodies"), str):
                run["bodies"] = [name.strip() for name in run["bodies"].split(",") if name.strip()]
            overrides["run"] = {**overrides.get("run", {}), **run}
        settings = load_config(preset=preset, config_file=config, overrides=overrides or None)
    trackers = make_trackers(settings.run.log)  # each library imports, before anything is written
    path = run_training(settings, out, ray_address=ray_address,
                        observers=_observers((*trackers, *observers), progress))
    return load_run(path)


def resume(path: str | Path, *, generations: int | None = None, threads: int | None = None,
           actors: int | None = None, observers: Sequence[Observer] = (), progress: bool = True,
           ray_address: str | None = None) -> Run:
    """Continue the run in ``path`` exactly where its checkpoint left it (to ``generations`` in
    all, default its own), with the experiment trackers it was started with; returns it."""
    from decloco.evolution.runner import resume as resume_training
    from decloco.trackers import make_trackers, recorded_trackers

    trackers = make_trackers(recorded_trackers(path))
    resume_training(path, generations=generations, threads=threads, actors=actors, ray_address=ray_address,
                    observers=_observers((*trackers, *observers), progress))
    return load_run(path)


def adaptation_config(source: Source, bodies: str | Sequence[str], *, space: str | None = None,
                      radius: float | None = None, generations: int | None = None, popsize: int | None = None,
                      seed: int | None = None, threads: int | None = None, log: Sequence[str] = (),
                      sections: dict[str, dict] | None = None) -> Config:
    """The checked Config of ``decloco adapt``: the ``adapt`` preset's search on ``bodies`` (a body
    set: names, files, ``gen-S-IIII``), starting from ``source`` (a run directory, a params file,
    a shipped model's name such as ``generalist``, a ``Run`` or a ``SavedSolution``), in the space
    ``space`` (``controllers.adaptation.SPACES``, default ``DEFAULT_SPACE``) at ``radius`` (default
    that space's ``DEFAULT_RADIUS``). Every value is checked as the command line checks it."""
    from decloco.controllers.adaptation import DEFAULT_RADIUS, DEFAULT_SPACE, SPACES

    if isinstance(source, Run):
        solution, words = source.best, str(source.path)
    elif isinstance(source, SavedSolution):
        solution, words = source, str(source.path)
    elif not str(source).strip():
        raise UserError("SOURCE is empty: give a run directory, a params file or a shipped model's name")
    else:
        solution, words = load_solution(source), str(source)
    space = DEFAULT_SPACE if space is None else space
    if space not in SPACES:
        raise UserError(f"unknown search space {space!r} (known: {', '.join(SPACES)})")
    radius = DEFAULT_RADIUS[space] if radius is None else radius
    if isinstance(radius, bool) or not isinstance(radius, numbers.Real) or not float(radius) > 0 \
            or not math.isfinite(float(radius)):
        raise UserError(f"the radius must be a positive number, got {radius!r}")
    if "adapt" in (sections or {}):
        raise UserError("sections cannot set [adapt]: the source, space and start are adapt's own arguments")
    controller = solution.controller
    if isinstance(bodies, str):
        bodies = bodies.split(",")
    bodies = [str(name).strip() for name in bodies]
    if not any(bodies) or not all(bodies):
        raise UserError(f"--body: {'an empty name' if any(bodies) else 'no body named'}: give body names, "
                        "body files or a body set, separated by commas")
    trained = solution.training_simulation or solution.simulation
    # The start's own time base: its sinusoids' ω are per control step, so the search's control
    # step lasts as long as the start's (in steps of the search's timestep), and its servos as it was trained.
    timestep = (sections or {}).get("simulation", {}).get("timestep")
    if not (isinstance(timestep, (int, float)) and not isinstance(timestep, bool) and timestep > 0):
        timestep = load_config(preset="adapt").simulation.timestep  # (a bad one is refused by the check below)
    own = {"control_period": judge_control_period(
               trained, float(timestep), who=f"{words}: the search's",
               keeps="the search keeps the control period the start was trained with"),
           "torque_limited": trained.torque_limited}
    run = {"controller": controller.name, **controller.sizes(), "bodies": list(bodies)}
    for key, value in (("generations", generations), ("popsize", popsize), ("seed", seed), ("threads", threads)):
        if value is not None:
            run[key] = value
    if log:
        run["log"] = list(log)
    overrides = {section: dict(values) for section, values in (sections or {}).items()}
    overrides["run"] = {**overrides.get("run", {}), **run}
    overrides["optimizer"] = {**overrides.get("optimizer", {}), "radius_init": float(radius)}
    overrides["simulation"] = {**own, **overrides.get("simulation", {})}
    overrides["adapt"] = {"source": words, "space": space, "start": solution.params.tolist()}
    config = load_config(preset="adapt", overrides=overrides)
    _check_drives(config, words)
    return config


def _check_drives(config: Config, source: str) -> None:
    """The start prepared on every body once (what the engine does first), so that a start that
    cannot drive a body is one line before anything is written."""
    from decloco.bodies import build_model, hinge_layout

    controller, start = config.controller(), np.asarray(config.adapt.start, dtype=np.float64)[None]
    for body in config.bodies():
        try:
            layout = hinge_layout(build_model(body, **config.simulation.model_options()))
            controller.prepare(start, layout, config.simulation.num_controls)
        except UserError as error:
            raise UserError(f"{source} ({controller.name}) cannot drive {body.name}: {error}") from None
        except (ValueError, IndexError) as error:
            raise UserError(f"{source} ({controller.name}) cannot drive {body.name} "
                            f"({type(error).__name__}: {error})") from None


def adapt(source: Source, bodies: str | Sequence[str], out: str | Path, *, space: str | None = None,
          radius: float | None = None, generations: int | None = None, popsize: int | None = None,
          seed: int | None = None, threads: int | None = None, log: Sequence[str] = (),
          sections: dict[str, dict] | None = None, observers: Sequence[Observer] = (), progress: bool = True) -> Run:
    """Adapt a trained controller to ``bodies``, as ``decloco adapt`` does: a short search on
    them starting from ``source`` (``adaptation_config`` says what each argument takes), into the
    run directory ``out``, an ordinary run (``resume``, ``evaluate``, ``load`` read it); returns it."""
    from decloco.evolution.runner import train as run_training
    from decloco.trackers import make_trackers

    config = adaptation_config(source, bodies, space=space, radius=radius, generations=generations,
                               popsize=popsize, seed=seed, threads=threads, log=log, sections=sections)
    trackers = make_trackers(config.run.log)
    path = run_training(config, out, observers=_observers((*trackers, *observers), progress))
    return load_run(path)


def evaluate(source: Source | np.ndarray, bodies: str | Sequence[str] | Sequence[Body] | None = None, *,
             controller: str | Controller | None = None, repeats: int = 16, perturb: float | None = DEFAULT_SIGMA,
             noise: float | None = None, seed: int = 0, seconds: float | None = None, threads: int | None = None,
             simulation: SimulationConfig | None = None) -> Report:
    """Each body's distribution of displacement and fitness over micro-perturbed episodes, as
    ``decloco evaluate`` measures it (same defaults: 16 repeats at σ = 1e-4 rad).

    source: a run directory or params file (path), a ``Run`` or ``SavedSolution``, or an array
    of parameter vectors (solutions x params, e.g. ``controllers.random_params``) with
    ``controller``. bodies: a body set (``"train,test"``, the default for a solution; ``train``
    is the run's own training bodies) or Body objects. perturb: None for the unperturbed,
    deterministic episode (the paper's); noise: instead, a random initial yaw and N(0, noise)
    target noise. simulation: the physics (default: the solution's judge, else RK4 at 1 ms);
    seconds: the episode length within it.
    """
    if isinstance(source, np.ndarray):
        if controller is None:
            raise UserError("evaluate: an array of parameters needs controller= (a name or a Controller)")
        chosen = make_controller(controller) if isinstance(controller, str) else controller
        params, physics, fitness, training = source, SimulationConfig(), FitnessConfig(), TRAIN_BODIES
    else:
        solution = source.best if isinstance(source, Run) else (
            source if isinstance(source, SavedSolution) else load_solution(source))
        chosen, params = solution.controller, solution.params[None]
        if controller is not None and getattr(controller, "name", controller) != chosen.name:
            raise UserError(f"{solution.path}: holds {chosen.name} parameters, not {getattr(controller, 'name', controller)}")
        physics, fitness, training = solution.simulation, solution.fitness, solution.training_bodies
    physics = simulation or physics
    if seconds is not None:
        check_episode(seconds, physics.control_period, "seconds", timestep=physics.timestep)
        physics = dataclasses.replace(physics, seconds=seconds)
    if bodies is None:
        bodies = "train,test" if not isinstance(source, np.ndarray) else "train"
    if not isinstance(bodies, str) and all(isinstance(body, str) for body in bodies):
        bodies = ",".join(bodies)  # names, sets or body files, as in a comma-separated body set
    selected = body_set(bodies, training) if isinstance(bodies, str) else list(bodies)
    return evaluate_solutions(chosen, params, selected, simulation=physics, fitness=fitness, training=training,
                              repeats=repeats, noise=noise, perturb=None if noise is not None else perturb,
                              seed=seed, threads=threads)


def _observers(observers: Sequence[Observer], progress: bool) -> tuple[Observer, ...]:
    if not progress:
        return tuple(observers)
    from rich.console import Console

    from decloco.cli.train import ProgressDisplay

    return (ProgressDisplay(Console()), *observers)
