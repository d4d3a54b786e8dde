"""The ``hfbench`` command line. Each subcommand lives in its own ``cmd_*`` module, which
provides ``add_parser(subparsers)`` and ``main(args) -> int``."""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

from hfbench.scenarios.errors import UserError

EXIT_USAGE = 2

# Subcommand name → module that implements it.
COMMANDS = {
    "list": "hfbench.cmd_list",
    "run": "hfbench.cmd_run",
    "leaderboard": "hfbench.cmd_leaderboard",
    "drive": "hfbench.cmd_drive",
    "perf": "hfbench.cmd_perf",
    "scenarios": "hfbench.cmd_scenarios",
    "plot": "hfbench.cmd_plot",
    "report": "hfbench.cmd_report",
    "encoder": "hfbench.cmd_encoder",
    "render": "hfbench.cmd_render",
    "export": "hfbench.cmd_export",
    "human": "hfbench.cmd_human",
}


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``hfbench: error: ...`` and exit 2 (argparse would print the usage too)."""
        print(f"hfbench: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        sys.exit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    """The full parser with every subcommand."""
    parser = OneLineParser(
        prog="hfbench",
        description="Benchmark of RL from expert feedback: discrete vs continuous, "
        "steering vs head direction, with Stable-Baselines3 SAC.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for module_name in COMMANDS.values():
        importlib.import_module(module_name).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hfbench`` script; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except UserError as error:
        print(f"hfbench: error: {error}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("hfbench: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
