"""Does training keep up with a human session's real time on this machine?

``python -m hfbench.studies.human_timing`` runs, for ``--obs truth`` and ``latent``,

    hfbench run --scenario curvy_loop --obs OBS --conditions steer-discrete --human simulated
        --seeds 1 --steps 600 --realtime-factor 1 --eval-episodes 0

with SDL's dummy video driver (the window is drawn, not shown), and writes each session's
timing to ``--json`` (default ``results/human_realtime.json``): the run file's margins (one
minus a step's work as a share of the 0.1 s step) and, from the session recording, the median
work before and after SAC's gradient steps begin (``learning_starts``). A benchmark, not a
test: run it on a quiet machine; the load average is recorded beside the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.protocol.config import SACConfig
from hfbench.records.provenance import git_commit, machine
from hfbench.records.run_files import runs_dir, write_json_atomic

STEPS = 600
SWEEP = (
    "--scenario curvy_loop --conditions steer-discrete --human simulated --seeds 1 "
    f"--steps {STEPS} --realtime-factor 1 --eval-episodes 0 --quiet"
).split()


def phase_medians(session: Path, learning_starts: int) -> dict[str, Any]:
    """Median work per step [s] before and after the gradient steps begin, from a recording.

    Args:
        session: The session's Parquet recording (``compute``, ``frame``, ``slack`` [s]).
        learning_starts: Env steps of uniform random actions before the first update.
    """
    import pandas as pd

    rows = pd.read_parquet(session)
    phases = {}
    for name, part in (
        ("before_learning_starts", rows[rows["step"] < learning_starts]),
        ("after_learning_starts", rows[rows["step"] >= learning_starts]),
    ):
        phases[name] = {
            "steps": len(part),
            "compute_median_s": float(np.nanmedian(part["compute"])),
            "frame_median_s": float(np.nanmedian(part["frame"])),
            "late_steps": int((part["slack"] < 0).sum()),
        }
    return phases


def measure(out: Path, obs: str) -> dict[str, Any]:
    """One session into a fresh ``out/obs``; its timing figures."""
    folder = out / obs
    shutil.rmtree(folder, ignore_errors=True)
    environment = {**os.environ, "SDL_VIDEODRIVER": "dummy"}
    command = [sys.executable, "-m", "hfbench.cli", "run", *SWEEP, "--obs", obs]
    code = subprocess.run([*command, "--out", str(folder)], env=environment, check=False)
    if code.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} exited {code.returncode}")
    (run_file,) = sorted(runs_dir(folder).glob("*.json"))
    human = json.loads(run_file.read_text())["human"]
    session = run_file.with_name(run_file.stem + ".session.parquet")
    return {**human, **phase_medians(session, SACConfig().learning_starts)}


def main(argv: list[str] | None = None) -> int:
    """Measure both observation modes, print the margins, write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/runs/human-timing"))
    parser.add_argument("--json", type=Path, default=Path("results/human_realtime.json"))
    args = parser.parse_args(argv)
    runs = {obs: measure(args.out, obs) for obs in ("truth", "latent")}
    document = {
        "what": (
            "Real-time margin of human sessions: hfbench run "
            f"{' '.join(SWEEP).replace('--quiet', '--obs OBS')} (SDL_VIDEODRIVER=dummy, "
            "window with camera frame drawn)"
        ),
        "command": "python -m hfbench.studies.human_timing",
        "load_average_after": list(os.getloadavg()),
        "cpus": os.cpu_count(),
        "runs": runs,
        "machine": machine(),
        "git_commit": git_commit(),
    }
    write_json_atomic(args.json, document)
    for obs, run in runs.items():
        print(
            f"{obs:7s} margin median {run['margin_median']:+.0%}, p95 {run['margin_p95']:+.0%}; "
            f"late steps {run['late_steps']} of {run['steps']}"
        )
    print(f"figures: {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
