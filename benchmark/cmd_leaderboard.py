"""``hfbench leaderboard DIR...``: merge run folders into one leaderboard and print it."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from rich.console import Console
from rich.table import Table

from hfbench import leaderboard
from hfbench.records import load_records
from hfbench.scenarios.errors import UserError

FORMATS = ("table", "json", "markdown", "csv")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``leaderboard``."""
    p = sub.add_parser("leaderboard", help="merge run folders into a leaderboard")
    p.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="sweep folders")
    p.add_argument("--format", choices=FORMATS, default="table")
    p.set_defaults(handler=main)


def wide_console() -> Console:
    """A console for tables: the terminal's width, or 200 columns when piped to a file."""
    console = Console()
    return console if console.is_terminal else Console(width=200)


def print_table(document: dict) -> None:
    """The leaderboard as a rich table on stdout."""
    table = Table(title="hfbench leaderboard (returns per episode)")
    for column in leaderboard.COLUMNS:
        table.add_column(column)
    for row in leaderboard.rows(document):
        table.add_row(*row)
    wide_console().print(table)


def main(args: argparse.Namespace) -> int:
    """Build and print."""
    for folder in args.dirs:
        if not folder.is_dir():
            raise UserError(f"no such folder: {folder}")
    runs = load_records(args.dirs)
    if not runs:
        raise UserError(f"no run files under {', '.join(str(d) for d in args.dirs)}")
    document = leaderboard.build(runs)
    if args.format == "json":
        print(json.dumps(document, indent=1))
    elif args.format == "markdown":
        print(leaderboard.to_markdown(document), end="")
    elif args.format == "csv":
        print(leaderboard.to_csv(document), end="")
    else:
        print_table(document)
    return 0
