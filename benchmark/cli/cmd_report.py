"""``hfbench report DIR``: write ``DIR/report.md`` (tables, figures, regeneration command)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hfbench.cli.arguments import add_skip_invalid
from hfbench.report.html_page import HTML_FILE
from hfbench.report.markdown import write_report


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``report``."""
    p = sub.add_parser("report", help="write DIR/report.md from a sweep folder")
    p.add_argument("dir", type=Path, metavar="DIR", help="sweep folder (with runs/*.json)")
    p.add_argument(
        "--html",
        action="store_true",
        help=f"also write DIR/{HTML_FILE}: one self-contained page (figures and videos inlined)",
    )
    add_skip_invalid(p)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Write the report and print its path (and the HTML page's)."""
    path = write_report(args.dir, args.skip_invalid, html=args.html)
    print(path)
    if args.html:
        print(path.with_name(HTML_FILE))
    return 0
