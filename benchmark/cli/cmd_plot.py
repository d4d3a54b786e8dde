"""``hfbench plot DIR``: draw the figures of a sweep folder (PNG and SVG)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hfbench.analysis.plots import PLOTS_FOLDER, plot_folder
from hfbench.cli.arguments import add_skip_invalid


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``plot``."""
    p = sub.add_parser("plot", help="draw learning curves, improvement bars and trajectories")
    p.add_argument("dir", type=Path, metavar="DIR", help="sweep folder (with runs/*.json)")
    p.add_argument("--out", type=Path, help=f"where the figures go (default: DIR/{PLOTS_FOLDER})")
    add_skip_invalid(p)
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Draw and list the files written."""
    for path in plot_folder(args.dir, args.out, args.skip_invalid):
        print(path)
    return 0
