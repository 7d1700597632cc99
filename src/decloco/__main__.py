"""``python -m decloco``: the same command line as ``decloco``."""

from decloco.cli import main

main()
