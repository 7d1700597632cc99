"""The ``decloco`` command line: a thin layer over the package.

Each capability's commands live in their own module below; user errors (``UserError``) become
one line on stderr and exit status 1, a command line click cannot parse one line and exit
status 2, never a traceback. SIGTERM unwinds like Ctrl-C, so temporary files are removed and a
training run writes its checkpoint.
"""

from __future__ import annotations

import importlib
import signal
import sys
import threading

import click

from decloco import __version__
from decloco.errors import UserError

# Modules that each define ``register(group)``; one per capability.
COMMAND_MODULES = ("bodies", "evaluate", "plot", "render", "view", "compare", "train", "adapt", "bench", "demo", "report")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="decloco")
def cli() -> None:
    """Learn one controller, shared by every joint, that makes many modular robots walk."""


for _name in COMMAND_MODULES:
    importlib.import_module(f"decloco.cli.{_name}").register(cli)


class Terminated(SystemExit):
    """Raised in the main thread on SIGTERM: cleanup (``finally``, ``except BaseException``) runs."""


def _terminate(signum, frame) -> None:
    # Python drops an exception raised inside a fork hook: a second SIGTERM then ends the process at once.
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    raise Terminated(128 + signum)


def main(argv: list[str] | None = None) -> None:
    """Console entry point."""
    main_thread = threading.current_thread() is threading.main_thread()  # only it may set handlers
    previous = signal.signal(signal.SIGTERM, _terminate) if main_thread else None
    try:
        cli.main(args=argv, prog_name="decloco", standalone_mode=False)
    except Terminated as terminated:
        click.echo("decloco: terminated", err=True)
        sys.exit(terminated.code)
    except click.exceptions.Abort:
        click.echo("decloco: interrupted", err=True)
        sys.exit(130)
    except click.exceptions.NoArgsIsHelpError as error:
        error.show()  # `decloco train` alone: the help, as asked for
        sys.exit(error.exit_code)
    except click.ClickException as error:
        click.echo(f"decloco: error: {_one_line(error)}", err=True)
        sys.exit(error.exit_code)
    except UserError as error:
        click.echo(f"decloco: error: {error}", err=True)
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo("decloco: interrupted", err=True)
        sys.exit(130)
    finally:
        if main_thread:
            signal.signal(signal.SIGTERM, previous)


def _one_line(error: click.ClickException) -> str:
    """click's message on one line, pointing to the command's --help for a usage error."""
    message = " ".join(error.format_message().split())
    context = getattr(error, "ctx", None)
    if isinstance(error, click.UsageError) and context is not None:
        message += f" (see '{context.command_path} --help')"
    return message
