"""Start or continue a training run in a run directory, with Ray when it has actors.

``train`` and ``resume`` check everything they can (config, run directory, checkpoint, Ray)
before the first generation, then step the search with the run directory and the caller's
observers attached: the run directory records each generation, checkpoints every ``[run]
checkpoint_every`` generations and on the way out (normal end, Ctrl-C or error: the state
taken right after the last finished generation), and the other observers hear of it.
"""

from __future__ import annotations

import contextlib
import pickle
from pathlib import Path

from decloco.atomic import remedy
from decloco.errors import RunStopped, UserError
from decloco.evolution.cluster import cluster_address, ray_session
from decloco.evolution.config import Config, config_from_dict
from decloco.evolution.rundir import RunDirectory, check_new_run_directory
from decloco.evolution.records import GenerationStats, Observer, RunInfo
from decloco.evolution.training import Training


def check_distribution(config: Config, ray_address: str | None) -> str | None:
    """The Ray cluster to join (None: local), checking that a given address has actors to use it."""
    address = cluster_address(ray_address)
    if ray_address and config.run.actors < 2:
        raise UserError("--ray-address needs --actors N with N >= 2 (the actors are what runs on the cluster)")
    return address


def train(config: Config, out: str | Path, *, ray_address: str | None = None,
          observers: tuple[Observer, ...] = ()) -> Path:
    """Run a new training of ``config`` into the run directory ``out``; returns its path."""
    path = check_new_run_directory(out)
    address = check_distribution(config, ray_address)
    with contextlib.ExitStack() as stack:
        where = _open_cluster(stack, config, address)
        training = stack.enter_context(Training.start(config))
        run = stack.enter_context(RunDirectory.create(path, config))
        _drive(run, training, where, observers)
    return path


def resume(path: str | Path, *, generations: int | None = None, threads: int | None = None,
           actors: int | None = None, ray_address: str | None = None,
           observers: tuple[Observer, ...] = ()) -> Path:
    """Continue the run in ``path`` from its checkpoint until ``generations`` (default: its own)."""
    with contextlib.ExitStack() as stack:
        run, checkpoint = RunDirectory.resume(path)  # checked and locked; nothing changed yet
        stack.enter_context(run)
        changes = {key: value for key, value in (("generations", generations), ("threads", threads),
                                                 ("actors", actors)) if value is not None}
        for key, value in changes.items():
            least = 1 if key == "generations" else 0
            if value < least:
                raise UserError(f"--{key} must be at least {least}, got {value}")
        settings = checkpoint.config.as_dict()
        settings["run"].update(changes)
        config = config_from_dict(settings, source=str(run.path))  # every check again, with the changes
        if config.run.generations < checkpoint.generation:
            raise UserError(f"{run.path} already has {checkpoint.generation} generations: "
                            f"--generations must be at least that, got {config.run.generations}")
        address = check_distribution(config, ray_address)
        finished = config.run.generations == checkpoint.generation  # no cluster needed to say so
        where = "this process" if finished else _open_cluster(stack, config, address)
        training = stack.enter_context(Training.start(config, actors=0 if finished else None))
        try:
            training.restore(pickle.loads(checkpoint.state))
        except Exception as error:
            raise UserError(f"{run.path / 'checkpoint.pkl'}: corrupt checkpoint, cannot resume "
                            f"({type(error).__name__})") from None
        try:
            run.set_config(config)
            run.rewind(training.best, training.generation)
        except UserError as error:  # cannot write (a full disk): every file is still the checkpoint's or whole
            raise RunStopped(f"{error}: nothing of the run was lost; {remedy(error)}, then decloco train --resume "
                             f"{run.path}") from None
        _drive(run, training, where, observers)
    return run.path


def _open_cluster(stack: contextlib.ExitStack, config: Config, address: str | None) -> str:
    if config.run.actors < 2:
        return "this process"
    cluster = stack.enter_context(ray_session(address))
    return f"{config.run.actors} actors on the {cluster}"


def _drive(run: RunDirectory, training: Training, where: str, observers: tuple[Observer, ...]) -> None:
    config = run.config
    info = RunInfo(path=run.path, config=config, done=training.generation, total=config.run.generations,
                   where=where, engine_threads=None if training.problem.num_actors >= 2 else training.problem.engine_threads)
    run.attach(training.state)
    everyone = (run, *observers)  # the run directory first: a generation is on disk before it is shown

    def on_generation(stats: GenerationStats) -> None:
        for observer in everyone:
            observer.generation(stats)

    started: list[Observer] = []  # told that the run started: these, and only these, hear that it finished
    completed = False
    try:
        for observer in everyone:
            observer.started(info)  # a tracker may fail to open (its store, its network): the ones before it close
            started.append(observer)
        try:
            training.run(info.total, on_generation)
        except Exception as error:
            if not _is_dead_actor(error):
                raise
            raise RunStopped(
                f"a Ray actor died during generation {training.generation + 1} ({type(error).__name__}: "
                f"{_first_line(error)}): the run stopped; {run.path} holds every generation up to its checkpoint "
                f"({run.checkpointed or 0}); continue with decloco train --resume {run.path}") from None
        if not run.has_selection(training.generation):  # also when a stop came between the last generation and this
            selection = training.select()
            for observer in everyone:
                observer.selected(selection)
        completed = True
    except RunStopped:
        info.resume_told = True
        raise
    finally:
        for observer in started:
            observer.finished(info, completed)


def _is_dead_actor(error: BaseException) -> bool:
    """Ray's word that an actor is gone (killed, out of memory, its node lost): RayActorError and
    its subclasses (ActorDiedError, ActorUnavailableError), without importing Ray for a run that
    has none. The run stops rather than re-creating the actor: EvoTorch 0.6.1 keeps its actors for
    the whole run, and an actor that died once (a node out of memory) usually dies again."""
    return any(cls.__module__.startswith("ray.") and cls.__name__ in ("RayActorError", "ActorDiedError",
                                                                      "ActorUnavailableError")
               for cls in type(error).__mro__)


def _first_line(error: BaseException) -> str:
    text = str(error).strip().splitlines()
    return text[0][:200] if text else "no message"
