"""``hfbench perf [--json FILE]``: the performance harness (a benchmark, not a test)."""

from __future__ import annotations

import argparse
from pathlib import Path

from hfbench.cli.arguments import non_negative_int, positive_float, positive_int
from hfbench.records.run_files import write_json_atomic
from hfbench.studies.perf import PerfConfig, measure_all

DEFAULT_FILE = Path("results/perf.json")


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``perf``."""
    p = sub.add_parser("perf", help="measure the throughput of every part against references")
    p.add_argument(
        "--json",
        type=Path,
        default=DEFAULT_FILE,
        metavar="FILE",
        help=f"where the figures go (default: {DEFAULT_FILE})",
    )
    p.add_argument(
        "--seconds",
        type=positive_float,
        default=PerfConfig.seconds,
        help="measurement window per figure [s]",
    )
    p.add_argument(
        "--train-steps",
        type=positive_int,
        default=PerfConfig.train_steps,
        help="env steps per training measurement",
    )
    p.add_argument(
        "--sweep-steps",
        type=non_negative_int,
        default=PerfConfig.sweep_steps,
        help="env steps per run of the trainers' 10-run sweeps (0: leave them out)",
    )
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Measure, print, write the JSON."""
    from hfbench.records.run_files import ensure_writable

    ensure_writable(args.json.parent if str(args.json.parent) else Path("."))
    document = measure_all(PerfConfig(args.seconds, args.train_steps, args.sweep_steps))
    write_json_atomic(args.json, document)
    print(f"figures: {args.json}")
    return 0
