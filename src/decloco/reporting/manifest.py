"""A study manifest: the TOML file that names a study's groups of run directories.

::

    title = "DecLoco reproduction study"
    machine = "2 cores (Intel Xeon, shared), MuJoCo 4.0.1"
    goal = "decloco"                # the shipped group whose model the issue's goal is checked on
    paper = "decloco-paper"         # optional: the group trained with the paper's exact formulation
    paper_budget = ["paper-150"]    # optional: groups trained with --preset paper towards its budget
                                    # (generation [run] read_best_at): the report's section on the
                                    # paper's Figures 6 to 8 at the paper's budget
    repeats = 16                    # optional: episodes per (run, body) in the re-runs (default 16)
    perturb = 1e-4                  # optional: their micro-perturbation's σ (default 1e-4; 0: one
                                    # deterministic episode, with repeats = 1)
    transfer = "generated:100:9"    # optional: held-out bodies (a body set nobody trained on) every
                                    # run of the shipped and generalist groups is measured on in the
                                    # report's transfer section
    transfer_repeats = 8            # optional: episodes per held-out body (default: repeats)

    [[group]]
    name = "decloco"                # shipped: models/decloco.json from its best seed; generalist:
                                    # another pool, compared on the held-out bodies
    role = "shipped"                # shipped | generalist | baseline | specialist | calibration | previous
    label = "DecLoco, walking formulation"
    runs = ["walk-decloco-s0", "walk-decloco-s1"]
    note = "optional: one sentence for the fitness-study table"
    machine = "optional: what these runs trained on, where not the study's machine"

    [[group]]
    name = "decloco-implicitfast"   # physics: the same controller and pool trained on other physics
    role = "physics"                # and judged on the shipped group's, measured on the held-out
    against = "decloco"             # bodies and compared seed by seed with the group it names
    runs = ["implicitfast-s0", "implicitfast-s1"]

    [adaptation]                    # optional: the section "A body it has never seen, after N minutes"
    folder = "adaptation/study"     # run directories METHOD/BODY-sSEED (studies/adaptation.py), and
                                    # judged.json beside them if the selected models were re-measured
    pairs = [["wave", "scratch-wave"]]  # (adapted, from scratch) compared at equal physics steps
    ceiling = "specialist"          # optional: each body's ceiling, for the goal's clause
    test = ["babyb", "gecko"]       # optional: the goal's test bodies; its held-out bodies are the
                                    # folder's bodies in the transfer set
    minutes = 1.8                   # the default adaptation's wall time on the study's machine

Reading checks every key and every run directory before anything is simulated.
"""

from __future__ import annotations

import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from decloco.bodies import Body, BodyError, body_set
from decloco.errors import UserError
from decloco.limits import MAX_PERTURBATION, MAX_REPEATS
from decloco.reporting.runs import Run, load_run
from decloco.simulation.perturbation import DEFAULT_SIGMA
from decloco.userfiles import read_user_text

ROLES = ("shipped", "generalist", "physics", "baseline", "specialist", "calibration", "previous")
TOP_KEYS = ("title", "machine", "goal", "paper", "paper_budget", "repeats", "perturb", "transfer", "transfer_repeats", "group",
            "adaptation")
ADAPTATION_KEYS = ("folder", "pairs", "ceiling", "test", "minutes")
TRANSFER_ROLES = ("shipped", "generalist", "physics")  # groups whose every run is measured on the held-out bodies
DEFAULT_REPEATS = 16
GROUP_KEYS = ("name", "role", "label", "runs", "note", "against", "machine")
PLAIN_NAME = re.compile(r"[A-Za-z0-9_][A-Za-z0-9._-]*")


@dataclass(frozen=True)
class GroupEntry:
    """One ``[[group]]``: runs of one configuration (one per seed), loaded."""

    name: str
    role: str
    label: str
    note: str
    runs: tuple[Run, ...]
    against: str | None = None  # physics groups: the shipped group they are compared with, seed by seed
    machine: str | None = None  # what its runs trained on, where not the study's machine


@dataclass(frozen=True)
class AdaptationEntry:
    """The ``[adaptation]`` table: an adaptation study's finished runs, read, and how to compare them."""

    methods: dict  # method name -> reporting.adaptation.Method
    pairs: tuple[tuple[str, str], ...]
    ceiling: str | None
    held_out: tuple[str, ...]  # the folder's bodies in the manifest's transfer set
    test: tuple[str, ...]
    minutes: float


@dataclass(frozen=True)
class Manifest:
    title: str
    machine: str
    goal: str
    paper: str | None
    groups: tuple[GroupEntry, ...]
    repeats: int = DEFAULT_REPEATS  # episodes per (run, body) in the re-runs
    perturb: float | None = DEFAULT_SIGMA  # their micro-perturbation; None: one deterministic episode
    transfer: tuple[Body, ...] = ()  # held-out bodies of the transfer section; none: no section
    transfer_set: str = ""  # the body set that named them, for the report's text
    transfer_repeats: int = DEFAULT_REPEATS  # episodes per held-out body
    paper_budget: tuple[str, ...] = ()  # groups trained with the paper's preset towards its budget
    adaptation: AdaptationEntry | None = None  # the adaptation study's section; None: no section


def read_manifest(path: str | Path) -> Manifest:
    """The checked manifest at ``path`` with every run directory loaded; UserError names the problem."""
    path = Path(path)
    if not path.exists():
        raise UserError(f"{path}: no such study manifest")
    text = read_user_text(path, "study manifest")
    try:
        document = tomllib.loads(text)
    except tomllib.TOMLDecodeError as error:
        raise UserError(f"{path}: not valid TOML ({error})") from None
    unknown = set(document) - set(TOP_KEYS)
    if unknown:
        raise UserError(f"{path}: unknown key {sorted(unknown)[0]!r} (known: {', '.join(TOP_KEYS)})")
    entries = document.get("group")
    if not isinstance(entries, list) or not entries:
        raise UserError(f"{path}: no [[group]] of runs")
    groups: list[GroupEntry] = []
    for index, entry in enumerate(entries, start=1):
        groups.append(_group(entry, f"{path}: group {index}", path.parent, {group.name for group in groups}))
    names = [group.name for group in groups]
    for group in groups:
        _check_against(group, groups, f"{path}: group {names.index(group.name) + 1} ({group.name})")
    goal = document.get("goal", "decloco")
    if "goal" not in document and goal not in names:
        raise UserError(f"{path}: no goal = \"GROUP\": name the shipped group the goal is checked on")
    if goal not in names:
        raise UserError(f"{path}: goal {goal!r} is not the name of a group")
    paper = document.get("paper")
    if paper is not None and paper not in names:
        raise UserError(f"{path}: paper {paper!r} is not the name of a group")
    budget = document.get("paper_budget", [])
    budget = [budget] if isinstance(budget, str) else budget
    if not isinstance(budget, list) or not all(isinstance(name, str) for name in budget):
        raise UserError(f"{path}: paper_budget must be a list of group names, got {budget!r}")
    unknown_budget = next((name for name in budget if name not in names), None)
    if unknown_budget is not None:
        raise UserError(f"{path}: paper_budget {unknown_budget!r} is not the name of a group")
    repeats, perturb = document.get("repeats", DEFAULT_REPEATS), document.get("perturb", DEFAULT_SIGMA)
    if isinstance(repeats, bool) or not isinstance(repeats, int) or not 1 <= repeats <= MAX_REPEATS:
        raise UserError(f"{path}: repeats must be a whole number from 1 to {MAX_REPEATS}, got {repeats!r}")
    if isinstance(perturb, bool) or not isinstance(perturb, (int, float)) or not 0 <= perturb <= MAX_PERTURBATION:
        raise UserError(f"{path}: perturb must be a σ from 0 (deterministic) to {MAX_PERTURBATION} rad, got {perturb!r}")
    if perturb == 0 and repeats > 1:
        raise UserError(f"{path}: repeats = {repeats} needs perturb > 0: unperturbed episodes repeat exactly")
    transfer_repeats = document.get("transfer_repeats", repeats)
    if isinstance(transfer_repeats, bool) or not isinstance(transfer_repeats, int) or not (
            1 <= transfer_repeats <= MAX_REPEATS):
        raise UserError(f"{path}: transfer_repeats must be a whole number from 1 to {MAX_REPEATS}, "
                        f"got {transfer_repeats!r}")
    if perturb == 0 and transfer_repeats > 1:
        raise UserError(f"{path}: transfer_repeats = {transfer_repeats} needs perturb > 0: unperturbed episodes "
                        "repeat exactly")
    if "transfer" not in document and any(group.role in ("generalist", "physics") for group in groups):
        role = next(group.role for group in groups if group.role in ("generalist", "physics"))
        raise UserError(f"{path}: {role} groups are compared on held-out bodies: add transfer = \"BODY SET\"")
    transfer = _held_out(document.get("transfer"), groups, path)
    return Manifest(str(document.get("title", "Reproduction study")), str(document.get("machine", "not recorded")),
                    goal, paper, tuple(groups), repeats=repeats, perturb=float(perturb) or None,
                    transfer=transfer, transfer_set=str(document.get("transfer", "")),
                    transfer_repeats=transfer_repeats, paper_budget=tuple(dict.fromkeys(budget)),
                    adaptation=_adaptation(document.get("adaptation"), {body.name for body in transfer}, path))


def _adaptation(table, transfer: set[str], path: Path) -> AdaptationEntry | None:
    """The checked ``[adaptation]`` table with its folder's finished runs read (nothing simulated)."""
    from decloco.reporting.adaptation import read_adaptation, read_judged

    if table is None:
        return None
    where = f"{path}: [adaptation]"
    if not isinstance(table, dict):
        raise UserError(f"{where} must be a table")
    unknown = set(table) - set(ADAPTATION_KEYS)
    if unknown:
        raise UserError(f"{where}: unknown key {sorted(unknown)[0]!r} (known: {', '.join(ADAPTATION_KEYS)})")
    folder = table.get("folder")
    if not isinstance(folder, str) or not folder.strip():
        raise UserError(f"{where}: folder must name the folder of its run directories, got {folder!r}")
    folder = path.parent / folder
    methods = read_adaptation(folder, read_judged(folder))
    if not methods:
        raise UserError(f"{where}: {folder} holds no finished run (METHOD/BODY-sSEED with its selection)")
    pairs = table.get("pairs", [])
    if not isinstance(pairs, list) or not all(
            isinstance(pair, list) and len(pair) == 2 and all(isinstance(name, str) for name in pair) for pair in pairs):
        raise UserError(f"{where}: pairs must be a list of [adapted, from scratch] method names, got {pairs!r}")
    ceiling = table.get("ceiling")
    named = [name for pair in pairs for name in pair] + ([ceiling] if ceiling is not None else [])
    if ceiling is not None and not isinstance(ceiling, str):
        raise UserError(f"{where}: ceiling must be a method name, got {ceiling!r}")
    missing = next((name for name in named if name not in methods), None)
    if missing is not None:
        raise UserError(f"{where}: no finished run of the method {missing!r} in {folder} "
                        f"(there: {', '.join(methods)})")
    for adapted, scratch in pairs:
        if not methods[adapted].adapted or methods[scratch].adapted:
            raise UserError(f"{where}: the pair [{adapted!r}, {scratch!r}] must be an adaptation and a search "
                            "from scratch, in that order")
    test = table.get("test", [])
    if not isinstance(test, list) or not all(isinstance(name, str) for name in test):
        raise UserError(f"{where}: test must be a list of body names, got {test!r}")
    minutes = table.get("minutes")
    if isinstance(minutes, bool) or not isinstance(minutes, (int, float)) or not 0 < minutes < 1e4:
        raise UserError(f"{where}: minutes must be the default adaptation's wall time in minutes, got {minutes!r}")
    bodies = {run.body for method in methods.values() for run in method.runs.values()}
    return AdaptationEntry(methods=methods, pairs=tuple(tuple(pair) for pair in pairs),
                           ceiling=ceiling, held_out=tuple(sorted(bodies & transfer - set(test))),
                           test=tuple(test), minutes=float(minutes))


def _held_out(selection, groups: list[GroupEntry], path: Path) -> tuple[Body, ...]:
    """The transfer section's bodies: a body set no shipped or generalist group's runs trained on."""
    if selection is None:
        return ()
    if not isinstance(selection, str):
        raise UserError(f"{path}: transfer must be a body set such as \"generated:100:9\", got {selection!r}")
    try:
        bodies = body_set(selection)
    except BodyError as error:
        raise UserError(f"{path}: transfer: {error}") from None
    names = {body.name for body in bodies}
    for group in groups:
        if group.role not in TRANSFER_ROLES:
            continue
        seen = sorted({name for run in group.runs for name in run.pool} & names)
        if seen:
            raise UserError(f"{path}: transfer: {group.name} trained on {seen[0]!r}, so it is not held out")
    return tuple(bodies)


def _group(entry, where: str, folder: Path, taken: set[str]) -> GroupEntry:
    if not isinstance(entry, dict):
        raise UserError(f"{where}: must be a table")
    unknown = set(entry) - set(GROUP_KEYS)
    if unknown:
        raise UserError(f"{where}: unknown key {sorted(unknown)[0]!r}")
    name, role = entry.get("name"), entry.get("role", "calibration")
    if not isinstance(name, str) or not name or name in taken:
        raise UserError(f"{where}: needs a unique name, got {name!r}")
    if not PLAIN_NAME.fullmatch(name):  # it names files: models/NAME.json, results/displacement_NAME.png
        raise UserError(f"{where}: name {name!r} must be a plain file name (letters, digits, '.', '_', '-', "
                        "not starting with '.')")
    if role not in ROLES:
        raise UserError(f"{where} ({name}): role must be one of {', '.join(ROLES)}, got {role!r}")
    runs = entry.get("runs")
    if not isinstance(runs, list) or not runs or not all(isinstance(run, str) for run in runs):
        raise UserError(f"{where} ({name}): runs must be a non-empty list of run directories")
    places = [(folder / run).resolve() for run in runs]
    twice = next((run for index, run in enumerate(runs) if places[index] in places[:index]), None)
    if twice is not None:
        raise UserError(f"{where} ({name}): lists the run {twice!r} twice")
    loaded = tuple(load_run(folder / run) for run in runs)
    controllers = {run.controller_name for run in loaded}
    if len(controllers) > 1:
        raise UserError(f"{where} ({name}): its runs train different controllers ({', '.join(sorted(controllers))})")
    against = entry.get("against")
    if (against is None) != (role != "physics"):
        raise UserError(f"{where} ({name}): " + ("a physics group needs against = \"GROUP\", the shipped group "
                                                 "it is compared with" if against is None else
                                                 "against is for physics groups only"))
    if against is not None and not isinstance(against, str):
        raise UserError(f"{where} ({name}): against must name a group, got {against!r}")
    machine = entry.get("machine")
    if machine is not None and (not isinstance(machine, str) or not machine.strip()):
        raise UserError(f"{where} ({name}): machine must say in words what its runs trained on, got {machine!r}")
    return GroupEntry(name, role, str(entry.get("label", name)), str(entry.get("note", "")), loaded, against,
                      machine)


def _check_against(group: GroupEntry, groups: list[GroupEntry], where: str) -> None:
    """A physics group names a shipped group of the same controller and pool, judged on the same
    physics and trained on other physics, with a run of every seed it has (the pairs)."""
    if group.against is None:
        return
    other = next((entry for entry in groups if entry.name == group.against), None)
    if other is None or other.role != "shipped":
        raise UserError(f"{where}: against {group.against!r} is not the name of a shipped group")
    mine, theirs = group.runs[0], other.runs[0]
    if mine.controller_name != theirs.controller_name or mine.pool != theirs.pool:
        raise UserError(f"{where}: trains {mine.controller_name} on {', '.join(mine.pool)}, but {other.name} "
                        f"trains {theirs.controller_name} on {', '.join(theirs.pool)}")
    for run in group.runs:
        trained = (run.best.training_simulation or run.best.simulation).physics
        if run.best.simulation.physics != theirs.best.simulation.physics:
            raise UserError(f"{where}: {run.name} is judged on {run.best.simulation.physics}, {other.name} on "
                            f"{theirs.best.simulation.physics}: compare them on the same physics")
        if trained == (theirs.best.training_simulation or theirs.best.simulation).physics:
            raise UserError(f"{where}: {run.name} trained on the same physics as {other.name} "
                            f"({trained}): a physics group trains on other physics")
    seeds = {run.seed for run in other.runs}
    missing = next((run for run in group.runs if run.seed not in seeds), None)
    if missing is not None:
        raise UserError(f"{where}: {other.name} has no run of seed {missing.seed} to pair {missing.name} with")
