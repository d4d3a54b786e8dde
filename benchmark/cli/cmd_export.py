"""``hfbench export DIR --minari NAME``: a sweep's recorded transitions as a Minari dataset."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from hfbench.records.dataset_export import export_minari


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``export``."""
    p = sub.add_parser(
        "export", help="write the transitions of runs made with --record-transitions as a dataset"
    )
    p.add_argument("dir", type=Path, metavar="DIR", help="sweep folder (with runs/*.json)")
    p.add_argument(
        "--minari",
        required=True,
        metavar="NAME",
        help="Minari dataset id, e.g. hfbench/curvy-loop-v0 (under $MINARI_DATASETS_PATH)",
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Export and print what was written."""
    result = export_minari(args.dir, args.minari)
    if result.left_out:
        print(
            f"hfbench: left out {len(result.left_out)} run(s) without recorded transitions: "
            + ", ".join(result.left_out),
            file=sys.stderr,
        )
    print(
        f"{result.dataset_id}: {result.episodes} episodes, {result.steps} steps of "
        f"{result.runs} run(s) -> {result.path}"
    )
    return 0
