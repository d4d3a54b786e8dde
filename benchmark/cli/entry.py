"""The ``hfbench`` command line. Each subcommand lives in its own ``cmd_*`` module, which
provides ``add_parser(subparsers)`` and ``main(args) -> int``."""

from __future__ import annotations

import argparse
import importlib
import signal
import sys
import threading
from typing import NoReturn

from hfbench.scenarios.common.errors import UserError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT

# Subcommand name → module that implements it.
COMMANDS = {
    "list": "hfbench.cli.cmd_list",
    "run": "hfbench.cli.cmd_run",
    "leaderboard": "hfbench.cli.cmd_leaderboard",
    "drive": "hfbench.cli.cmd_drive",
    "perf": "hfbench.cli.cmd_perf",
    "scenarios": "hfbench.cli.cmd_scenarios",
    "plot": "hfbench.cli.cmd_plot",
    "report": "hfbench.cli.cmd_report",
    "encoder": "hfbench.cli.cmd_encoder",
    "render": "hfbench.cli.cmd_render",
    "export": "hfbench.cli.cmd_export",
    "watch": "hfbench.cli.cmd_watch",
    "human": "hfbench.cli.cmd_human",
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


def _parser_stopped_by_ctrl_c() -> argparse.ArgumentParser:
    """``build_parser``, where a Ctrl-C during the imports stops the command even if an
    imported library swallows the ``KeyboardInterrupt`` (a bare ``except:`` around an
    optional import): the signal is noted, and raised again once the imports are done."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        return build_parser()
    seen: list[int] = []

    def note_and_raise(signum: int, frame: object) -> None:
        seen.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, note_and_raise)
    try:
        parser = build_parser()
    finally:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    if seen:
        raise KeyboardInterrupt
    return parser


def _error(message: object) -> None:
    text = " ".join(str(message).split())  # one line, whatever the exception held
    print(f"hfbench: error: {text}", file=sys.stderr, flush=True)


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``hfbench`` script; returns the exit code.

    Exit codes: 0 success, 2 bad input (one line on stderr), 130 Ctrl-C, 143 SIGTERM of a
    sweep, 1 a sweep whose runs failed or whose worker died.
    """
    try:
        return _run(argv)
    except KeyboardInterrupt:  # also while the commands are still being imported
        print("hfbench: interrupted", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED


def _run(argv: list[str] | None) -> int:
    from hfbench.sweep.work_units import SweepInterrupted

    parser = _parser_stopped_by_ctrl_c()  # imports every command (seconds)
    args = parser.parse_args(argv)
    try:
        return args.handler(args)
    except UserError as error:
        _error(error)
        return EXIT_USAGE
    except SweepInterrupted as error:
        print(f"hfbench: {error}", file=sys.stderr, flush=True)
        return error.exit_code
    except OSError as error:  # a file the user named cannot be written or read
        where = f"{error.filename}: " if error.filename else ""
        _error(f"{where}{error.strerror or error}")
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
