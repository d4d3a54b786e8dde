"""The ``hfbench`` command line. Each subcommand lives in its own ``cmd_*`` module, which
provides ``add_parser(subparsers)`` and ``main(args) -> int``.

Only the module of the command being run is imported: the others appear in ``hfbench
--help`` through their one-line help in ``COMMANDS`` alone, so ``hfbench --help`` and
``hfbench list`` start without torch, SB3, SciPy or the simulators (under a second).
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import os
import signal
import sys
import threading
from pathlib import Path
from typing import NoReturn

from hfbench.scenarios.common.errors import UserError

EXIT_USAGE = 2
EXIT_INTERRUPTED = 130  # 128 + SIGINT

# Subcommand name → (module that implements it, its line in ``hfbench --help``; the module's
# ``add_parser`` gives the same line: tests/benchmark/cli/test_fast_start.py checks it).
COMMANDS = {
    "list": ("hfbench.cli.cmd_list", "list scenarios, conditions, presets and simulated humans"),
    "run": (
        "hfbench.cli.cmd_run",
        "train SAC with and without feedback, write the leaderboard",
    ),
    "leaderboard": ("hfbench.cli.cmd_leaderboard", "merge run folders into a leaderboard"),
    "drive": (
        "hfbench.cli.cmd_drive",
        "let the simulated human drive a scenario (no learning)",
    ),
    "perf": (
        "hfbench.cli.cmd_perf",
        "measure the throughput of every part against references",
    ),
    "scenarios": ("hfbench.cli.cmd_scenarios", "manage the scenario catalogue's SUMO networks"),
    "plot": (
        "hfbench.cli.cmd_plot",
        "draw learning curves, improvement bars and trajectories",
    ),
    "report": ("hfbench.cli.cmd_report", "write DIR/report.md from a sweep folder"),
    "encoder": ("hfbench.cli.cmd_encoder", "train or evaluate the camera autoencoder"),
    "render": (
        "hfbench.cli.cmd_render",
        "write camera frames (PNG) and a video of a scenario",
    ),
    "export": (
        "hfbench.cli.cmd_export",
        "write the transitions of runs made with --record-transitions as a dataset",
    ),
    "watch": (
        "hfbench.cli.cmd_watch",
        "replay a run's saved policy (prints returns, films it)",
    ),
    "human": (
        "hfbench.cli.cmd_human",
        "replay a human session, or fit a simulated twin to it",
    ),
}
EVERY = "*"  # ``build_parser(EVERY)``: every command's full parser


class OneLineParser(argparse.ArgumentParser):
    """argparse that reports a usage error as one line on stderr and exit code 2."""

    def error(self, message: str) -> NoReturn:
        """Print ``hfbench: error: ...`` and exit 2 (argparse would print the usage too)."""
        print(f"hfbench: error: {message} (see '{self.prog} --help')", file=sys.stderr)
        sys.exit(EXIT_USAGE)


def build_parser(command: str | None = EVERY) -> argparse.ArgumentParser:
    """The parser: every subcommand's full parser (``EVERY``, the default), or only
    ``command``'s, the others as their help line (None: only help lines).

    Args:
        command: A name of ``COMMANDS``, ``EVERY``, or None.
    """
    parser = OneLineParser(
        prog="hfbench",
        description="Benchmark of RL from expert feedback: discrete vs continuous, "
        "steering vs head direction; SAC (the suite's batched SAC, or SB3's) trains.",
    )
    sub = parser.add_subparsers(dest="command", required=True, parser_class=OneLineParser)
    for name, (module_name, help_line) in COMMANDS.items():
        if command in (EVERY, name):
            importlib.import_module(module_name).add_parser(sub)
        else:
            sub.add_parser(name, help=help_line)  # never parsed: its command is not run
    return parser


def command_of(argv: list[str]) -> str | None:
    """The subcommand ``argv`` runs (its first word that names one), or None."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else None
    return None


def _parser_stopped_by_ctrl_c(command: str | None) -> argparse.ArgumentParser:
    """``build_parser``, where a Ctrl-C during the imports stops the command even if an
    imported library swallows the ``KeyboardInterrupt`` (a bare ``except:`` around an
    optional import): the signal is noted, and raised again once the imports are done."""
    if (
        threading.current_thread() is not threading.main_thread()
        or signal.getsignal(signal.SIGINT) is not signal.default_int_handler
    ):
        return build_parser(command)
    seen: list[int] = []

    def note_and_raise(signum: int, frame: object) -> None:
        seen.append(signum)
        raise KeyboardInterrupt

    signal.signal(signal.SIGINT, note_and_raise)
    try:
        parser = build_parser(command)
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
    _bundled_glfw()
    try:
        return _run(argv)
    except KeyboardInterrupt:  # also while the commands are still being imported
        print("hfbench: interrupted", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED


def _remove_created_folders() -> None:
    """A refused command leaves no empty output folder behind (``ensure_writable``)."""
    from hfbench.records.run_files import remove_created_folders

    remove_created_folders()


def _bundled_glfw() -> None:
    """Point pyGLFW (which ``import mujoco`` imports) at the library its wheel bundles.

    Without ``PYGLFW_LIBRARY`` its import starts a Python subprocess to probe library
    versions, in this process and in every worker; a ``kill -9`` of a sweep during that
    probe leaves it printing a ``BrokenPipeError`` traceback. Workers inherit the setting.
    """
    if os.environ.get("PYGLFW_LIBRARY") or not sys.platform.startswith("linux"):
        return
    if os.environ.get("XDG_SESSION_TYPE") == "wayland":
        return  # pyGLFW's own choice of its Wayland build
    spec = importlib.util.find_spec("glfw")  # finds the package without importing it
    if spec is None or not spec.submodule_search_locations:
        return
    library = Path(next(iter(spec.submodule_search_locations))) / "x11" / "libglfw.so"
    if library.is_file():
        os.environ["PYGLFW_LIBRARY"] = str(library)


def _run(argv: list[str] | None) -> int:
    from hfbench.sweep.work_units import SweepInterrupted

    words = sys.argv[1:] if argv is None else argv
    parser = _parser_stopped_by_ctrl_c(command_of(words))  # imports that command only
    args = parser.parse_args(words)
    try:
        return args.handler(args)
    except UserError as error:
        _error(error)
        _remove_created_folders()
        return EXIT_USAGE
    except SweepInterrupted as error:
        print(f"hfbench: {error}", file=sys.stderr, flush=True)
        return error.exit_code
    except OSError as error:  # a file the user named cannot be written or read
        where = f"{error.filename}: " if error.filename else ""
        _error(f"{where}{error.strerror or error}")
        _remove_created_folders()
        return EXIT_USAGE


if __name__ == "__main__":
    sys.exit(main())
