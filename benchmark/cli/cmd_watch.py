"""``hfbench watch``: replay a run's saved policy, print each episode, optionally film it."""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from hfbench.cli.arguments import positive_int
from hfbench.scenarios.common.errors import UserError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``watch``."""
    p = sub.add_parser("watch", help="replay a run's saved policy (prints returns, films it)")
    p.add_argument("run_file", type=Path, help="a run file, DIR/runs/<run>.json")
    p.add_argument("--episodes", type=positive_int, default=1, help="episodes to replay")
    p.add_argument("--video", type=Path, help="write an mp4 of the episodes (H.264, 10 fps)")
    p.add_argument(
        "--with-expert",
        action="store_true",
        help="draw the expert's suggested steering beside the policy's",
    )
    p.add_argument(
        "--compare",
        type=Path,
        nargs="+",
        metavar="RUN_FILE",
        help="more runs of the scenario to show side by side, same spawns (needs --video)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON list of the episodes")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Load the runs, replay, print."""
    from hfbench.drives.watch import format_summary, load_watched_run, watch

    if args.compare and args.video is None:
        raise UserError("--compare writes a video: give --video OUT.mp4")
    runs = [load_watched_run(path) for path in [args.run_file, *(args.compare or [])]]
    printer = None if args.json else (lambda summary: print(format_summary(summary), flush=True))
    summaries = watch(runs, args.episodes, args.video, args.with_expert, printer)
    if args.json:
        print(json.dumps([asdict(s) for s in summaries], indent=1))
    elif args.video is not None:
        print(f"video: {args.video}")
    return 0
