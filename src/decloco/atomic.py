"""Files written whole or not at all: a crash never leaves half a file behind.

Every command that writes goes through here. The target must be absent or a regular file; a
symbolic link is written through (the file it points to is replaced, the link stays), and
anything else (a directory, a FIFO, a device such as ``/dev/null``, a socket) is refused with
one line before anything is written, since replacing it with a file is never what was meant.
"""

from __future__ import annotations

import contextlib
import errno
import os
import stat
import tempfile
from collections.abc import Iterator
from pathlib import Path

from decloco.errors import UserError


def write_error(message: str, error: OSError) -> UserError:
    """UserError(message) keeping the OSError's errno, which ``remedy`` reads."""
    problem = UserError(message)
    problem.errno = error.errno
    return problem


def remedy(error: UserError) -> str:
    """What to do about a write that failed, by its cause: room for a full disk or quota, the
    right to write for a permission or a read-only disk, else to put right what the message names."""
    code = getattr(error, "errno", None)
    if code in (errno.ENOSPC, errno.EDQUOT):
        return "make room"
    if code in (errno.EACCES, errno.EPERM, errno.EROFS):
        return "make it writable"
    return "put that right"


def output_target(path: str | Path) -> Path:
    """The file a write to ``path`` replaces (a symlink's target); UserError if it is not a regular file."""
    path = Path(path)
    target = Path(os.path.realpath(path)) if path.is_symlink() else path
    try:
        mode = os.stat(target).st_mode
    except FileNotFoundError:
        return target
    except OSError as error:
        raise write_error(f"{path}: cannot write there ({error.strerror or error})", error) from None
    if not stat.S_ISREG(mode):
        kind = "a directory" if stat.S_ISDIR(mode) else "not a regular file (a FIFO, device or socket)"
        raise UserError(f"{path}: {kind}; decloco only writes regular files, give a file path")
    return target


@contextlib.contextmanager
def atomic_output(path: str | Path) -> Iterator[Path]:
    """A temporary path beside ``path``'s target to write into; renamed onto it when the block ends.

    On any error (or a signal the CLI turns into an exception) the temporary file is removed.
    """
    target = output_target(path)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=target.suffix)
    except OSError as error:
        raise write_error(f"{path}: cannot write there ({error.strerror or error})", error) from None
    os.close(handle)
    try:
        yield Path(temporary)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(temporary, 0o666 & ~umask)  # mkstemp makes files private; give the usual mode
        output_target(path)  # still a regular file or absent: nothing swapped in meanwhile
        os.replace(temporary, target)
    except OSError as error:  # a full disk (ENOSPC), a quota, an I/O error: the old file stays whole
        Path(temporary).unlink(missing_ok=True)
        raise write_error(f"{path}: cannot write ({error.strerror or error}); the previous file, if any, "
                          "is unchanged", error) from None
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file in the same folder and a rename."""
    atomic_write_bytes(path, text.encode())


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` via a temporary file in the same folder and a rename."""
    with atomic_output(path) as temporary:
        try:
            with open(temporary, "wb") as stream:
                stream.write(data)
                stream.flush()
                os.fsync(stream.fileno())
        except OSError as error:
            raise write_error(f"{path}: cannot write ({error.strerror or error})", error) from None
