"""Wall time of one sweep on both trainers, measured back to back on this machine.

``python -m hfbench.studies.trainer_timing --out DIR`` runs

    hfbench run --scenario pendulum --conditions sac,oracle-discrete --seeds 4 --steps 3000
        --out DIR/batched                               (--trainer batched, the default)
    the same with --trainer sb3 --workers 2 --out DIR/sb3

as subprocesses, checks both leaderboards against the schema, prints one line per trainer and
the ratio, and writes the figures to ``--json`` (default ``results/trainer_timing.json``).
A benchmark, not a test: the machine's other load changes the absolute times, not the fact
that both sweeps ran under it one after the other.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from hfbench.records.provenance import git_commit, machine
from hfbench.records.run_files import validate, write_json_atomic

SCENARIO = ["--scenario", "pendulum", "--conditions", "sac,oracle-discrete"]
TRAINERS = {"batched": [], "sb3": ["--trainer", "sb3", "--workers", "2"]}


def time_sweep(out: Path, sweep: list[str], extra: list[str]) -> float:
    """Run one sweep into a fresh ``out``; its wall time [s].

    Raises:
        RuntimeError: The sweep failed.
    """
    shutil.rmtree(out, ignore_errors=True)
    command = [sys.executable, "-m", "hfbench.cli", "run", *sweep, *extra, "--out", str(out)]
    start = time.perf_counter()
    code = subprocess.run(command, check=False).returncode
    seconds = time.perf_counter() - start
    if code != 0:
        raise RuntimeError(f"{' '.join(command)} exited {code}")
    validate(json.loads((out / "leaderboard.json").read_text()), "leaderboard")
    return seconds


def measure(out: Path, seeds: int = 4, steps: int = 3000) -> dict[str, Any]:
    """Both sweeps, batched first; the JSON document of the figures.

    Args:
        out: Folder of the two sweeps (emptied first).
        seeds: Seeds per condition, >= 1 (the must-show figure: 4).
        steps: Env steps per run, >= 1 (the must-show figure: 3000).
    """
    sweep = [*SCENARIO, "--seeds", str(seeds), "--steps", str(steps), "--quiet"]
    seconds = {name: time_sweep(out / name, sweep, extra) for name, extra in TRAINERS.items()}
    return {
        "command": f"hfbench run {' '.join(sweep)}",
        "trainers": {
            name: " ".join(extra) or "--trainer batched" for name, extra in TRAINERS.items()
        },
        "wall_seconds": seconds,
        "speedup_batched_over_sb3": seconds["sb3"] / seconds["batched"],
        "leaderboards_schema_valid": True,
        "machine": machine(),
        "git_commit": git_commit(),
    }


def main(argv: list[str] | None = None) -> int:
    """Measure, print, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/runs/trainer-timing"))
    parser.add_argument("--json", type=Path, default=Path("results/trainer_timing.json"))
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--steps", type=int, default=3000)
    args = parser.parse_args(argv)
    document = measure(args.out, args.seeds, args.steps)
    for name, seconds in document["wall_seconds"].items():
        print(f"{name:8s} {seconds:8.1f} s   ({document['trainers'][name]})")
    print(f"batched is {document['speedup_batched_over_sb3']:.2f}x faster than sb3 --workers 2")
    write_json_atomic(args.json, document)
    print(f"figures: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
