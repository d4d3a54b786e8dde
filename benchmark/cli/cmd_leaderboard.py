"""``hfbench leaderboard DIR...``: merge run folders into one leaderboard and print it."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from hfbench.analysis import leaderboard
from hfbench.cli.arguments import add_skip_invalid
from hfbench.records.run_record import load_records
from hfbench.scenarios.common.errors import UserError

FORMATS = ("table", "json", "markdown", "csv")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``leaderboard``."""
    p = sub.add_parser("leaderboard", help="merge run folders into a leaderboard")
    p.add_argument("dirs", nargs="+", type=Path, metavar="DIR", help="sweep folders")
    p.add_argument("--format", choices=FORMATS, default="table")
    add_skip_invalid(p)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Build and print."""
    for folder in args.dirs:
        if not folder.is_dir():
            raise UserError(f"no such folder: {folder}")
    runs = load_records(args.dirs, skip_invalid=args.skip_invalid, warn=sys.stderr)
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
        leaderboard.print_table(document)
    return 0
