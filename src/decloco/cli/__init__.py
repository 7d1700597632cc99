"""The ``decloco`` command line: a thin layer over the package.

Each capability's commands live in their own module below; user errors (``UserError``) become
one line on stderr and exit status 1, never a traceback.
"""

from __future__ import annotations

import importlib
import sys

import click

from decloco import __version__
from decloco.errors import UserError

# Modules that each define ``register(group)``; one per capability.
COMMAND_MODULES = ("bodies", "evaluate", "plot", "render", "compare", "train", "bench", "demo", "report")


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="decloco")
def cli() -> None:
    """Learn one controller, shared by every joint, that makes many modular robots walk."""


for _name in COMMAND_MODULES:
    importlib.import_module(f"decloco.cli.{_name}").register(cli)


def main(argv: list[str] | None = None) -> None:
    """Console entry point."""
    try:
        cli.main(args=argv, prog_name="decloco", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("decloco: interrupted", err=True)
        sys.exit(130)
    except click.ClickException as error:
        error.show()
        sys.exit(error.exit_code)
    except UserError as error:
        click.echo(f"decloco: error: {error}", err=True)
        sys.exit(1)
    except KeyboardInterrupt:
        click.echo("decloco: interrupted", err=True)
        sys.exit(130)
