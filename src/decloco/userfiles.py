"""The one reader of files a user hands decloco: body files, params files, configs, manifests, run logs.

Whatever is wrong with the file (missing, a directory, a device or socket, unreadable, not UTF-8
text, e.g. binary or UTF-16) becomes one ``UserError`` line naming the file and what it was
meant to be, never a traceback. A pipe is read (``--config <(...)``); a device such as
``/dev/zero`` is not, since it may never end.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from decloco.errors import UserError


def read_user_text(path: str | Path, what: str) -> str:
    """The UTF-8 text of ``path``; ``what`` names the kind of file in messages ("body file")."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except OSError as error:
        raise UserError(f"{path}: cannot read the {what} ({error.strerror or error})") from None
    if stat.S_ISDIR(mode):
        raise UserError(f"{path}: a directory, not a {what}")
    if not (stat.S_ISREG(mode) or stat.S_ISFIFO(mode)):
        raise UserError(f"{path}: a device or socket, not a {what}")
    try:
        data = path.read_bytes()
    except OSError as error:
        raise UserError(f"{path}: cannot read the {what} ({error.strerror or error})") from None
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise UserError(f"{path}: not a {what}: not UTF-8 text (byte {error.start} is {data[error.start]:#04x})") from None
