"""The ``hfbench`` command line: one ``cmd_*`` module per subcommand, parsing only."""

from hfbench.cli.entry import main

__all__ = ["main"]
