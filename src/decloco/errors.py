"""The one error type the CLI turns into a single clear line and a non-zero exit."""


class UserError(Exception):
    """A problem in what the user gave us (a body file, a setting, a run directory)."""
