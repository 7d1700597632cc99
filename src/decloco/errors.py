"""The one error type the CLI turns into a single clear line and a non-zero exit."""


class UserError(Exception):
    """A problem in what the user gave us (a body file, a setting, a run directory)."""


class RunStopped(UserError):
    """A training run stopped by a fault it cannot go past (a full disk, a dead Ray actor); the
    message names the fault and says how to resume, so nothing else needs saying."""
