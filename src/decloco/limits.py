"""Upper bounds on what one command may ask for, checked before any work starts.

Without them a typo (``--generations 1000000000000000000``, ``seconds = 1e9``) runs for a
while and then dies of an overflow or a memory error, possibly leaving a half-written run.
The bounds are far above any sensible experiment (the paper: 6 s episodes, 254 x 400) and
are stated in docs/cli.md ("Every command"); beyond them the answer is one line naming the setting.
"""

from __future__ import annotations

from collections.abc import Sequence

from decloco.bodies.mjcf import TIMESTEP
from decloco.errors import UserError

MAX_SECONDS = 600.0  # simulated seconds per episode (the paper's are 6)
MAX_GENERATIONS = 1_000_000
MAX_POPSIZE = 100_000
MAX_THREADS = 1024
MAX_NEIGHBOURS = 64  # controller sizes: the paper's are 4 neighbours, 16 sinusoids, 16 hidden units
MAX_SINUSOIDS = 1024
MAX_HIDDEN = 1024
MAX_MEMORY_GIB = 4  # what one batch of episodes (or a GIF's frames) holds in memory at once
MAX_FPS = 240.0
MAX_PAIRS = 1000  # timed (engine, rollout) pairs of decloco bench
MAX_FRAME_SIDE = 4096  # pixels, each side of a video frame
MAX_REPEATS = 1000  # episodes per (solution, body) in training, selection and evaluation
MAX_CANDIDATES = 100  # measured at the end of a run
MAX_PERTURBATION = 0.1  # rad: a micro-perturbation is far below this
MAX_RADIUS = 1e6  # the search's initial spread ([optimizer] radius_init): parameters live in about (-1, 1)
_GIB = 2**30


def check_episode(seconds: float, control_period: int, where: str, *, timestep: float = TIMESTEP) -> None:
    """An episode length the engine and the fitness can use: at most MAX_SECONDS, and longer than
    one control period of physics steps (the movement terms compare consecutive targets)."""
    if seconds > MAX_SECONDS:
        raise UserError(f"{where} must be at most {MAX_SECONDS:g} simulated seconds, got {seconds:g}")
    if round(seconds / timestep) <= control_period:
        raise UserError(f"{where} ({seconds:g}) must be longer than one control period ({control_period} steps "
                        f"of {timestep * 1000:g} ms): the fitness compares the targets of consecutive control steps")


def check_batch(episodes: int, num_controls: int, hinges: Sequence[int], *, copies: int = 1,
                what: str = "episodes") -> None:
    """Refuse a batch whose joint targets (episodes x controls x hinges floats per body, ``copies``
    times) would not fit in MAX_MEMORY_GIB: it would fail with a memory error part way through."""
    check_memory(8 * episodes * num_controls * sum(hinges) * copies,
                 f"{episodes} {what} of {num_controls} control steps on these bodies")


def check_memory(nbytes: int, what: str, remedy: str = "ask for fewer or shorter episodes") -> None:
    """Refuse work that would hold more than MAX_MEMORY_GIB in memory at once."""
    if nbytes > MAX_MEMORY_GIB * _GIB:
        raise UserError(f"{what} would hold {nbytes / _GIB:.3g} GiB in memory at once (at most "
                        f"{MAX_MEMORY_GIB} GiB): {remedy}")
