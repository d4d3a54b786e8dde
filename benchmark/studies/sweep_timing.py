"""The ``curvy_loop`` latent 10-run sweep, this code against the code before this round's
speed work, side by side in one run (``results/sweep_timing.json``).

``python -m hfbench.studies.sweep_timing [FILE]`` extracts ``BASELINE_COMMIT``'s package
from git into a temporary folder and times the sweep of ``studies.trainer_perf`` (the five
driving conditions × 2 seeds, latent mode, the batched trainer, ``--workers`` = cores, as
the published sweep ran) once with that code and once with this one, each in a fresh Python
process (its imports and process starts counted), in alternating rounds; each code's figure
is its best round. Both run the same torch, pybullet and SUMO of this environment, at the
precision ``--precision auto`` picks here; each runs its own default car (the baseline had
only the kinematic one), so a third figure runs this code on ``--vehicle kinematic``, and a
fourth with ``--workers 1`` (one batch on every core, the layout the default replaced), and
the baseline runs once more at its own default (no ``--workers``: one batch), so that the
default command is compared with the default command.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path
from typing import Any

from hfbench.records.provenance import provenance
from hfbench.studies.study_output import write_result

# The last commit of round two (2026-12-13): the code the issue on speed measured.
BASELINE_COMMIT = "aa43752853f6d723d3edfe36e30aba991b6dbc47"
PACKAGE_FOLDERS = ("benchmark", "scenarios", "encoders", "oracles", "human")
SUBPACKAGES = ("scenarios", "encoders", "oracles", "human")  # hfbench.<name> = <name>/
ROUNDS = 2
STEPS = 1000  # env steps per run

_RATE = """
import pathlib, sys
import hfbench.{module} as perf
rate = perf.sweep_rate("curvy_loop", "latent", "batched", "{precision}", {steps}, {workers}{extra})
root = pathlib.Path({root!r}).resolve()
strays = [
    name for name, module in list(sys.modules.items())
    if name.startswith("hfbench") and getattr(module, "__file__", None)
    and not pathlib.Path(module.__file__).resolve().is_relative_to(root)
]
if strays:
    sys.exit(f"modules from outside {{root}}: {{strays[:3]}}")
print(rate)
"""


def baseline_package(folder: Path) -> Path | None:
    """``BASELINE_COMMIT``'s ``hfbench`` laid out as an importable folder under ``folder``
    (the package's folders, with ``hfbench/<sub>`` linked to ``<sub>/`` as the project's
    ``package-dir`` maps them); the folder to put first on ``PYTHONPATH``, or None where git
    or the commit is missing (an installed copy, a shallow clone)."""
    root = Path(__file__).resolve().parents[2]
    try:
        archive = subprocess.run(
            ["git", "-C", str(root), "archive", BASELINE_COMMIT, *PACKAGE_FOLDERS],
            capture_output=True,
            timeout=60,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if archive.returncode != 0:
        return None
    source = folder / "source"
    with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
        tar.extractall(source, filter="data")
    site = folder / "site"
    package = site / "hfbench"
    package.mkdir(parents=True)
    for entry in (source / "benchmark").iterdir():
        (package / entry.name).symlink_to(entry)
    for sub in SUBPACKAGES:
        (package / sub).symlink_to(source / sub)
    return site


def sweep_rate_in_process(
    site: Path | None,
    module: str,
    steps: int,
    workers: int | None,
    precision: str,
    extra: str = "",
) -> float:
    """Env steps/s of the 10-run sweep in a fresh Python process: the baseline's package at
    ``site`` (first on ``PYTHONPATH``) or, for None, this one. ``module`` is the module of
    ``sweep_rate`` under ``hfbench``; ``extra`` more of its keyword arguments
    (``', vehicle="kinematic"'``)."""
    env = dict(os.environ)
    if site is not None:
        env["PYTHONPATH"] = os.pathsep.join([str(site), env.get("PYTHONPATH", "")]).rstrip(
            os.pathsep
        )
    root = site.parent if site is not None else Path(__file__).resolve().parents[2]
    code = _RATE.format(
        module=module,
        steps=steps,
        workers=workers,
        precision=precision,
        extra=extra,
        root=str(root),
    )
    with tempfile.TemporaryDirectory(prefix="hfbench-sweep-timing-") as cwd:
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, cwd=cwd, capture_output=True, text=True
        )
    if out.returncode != 0:
        raise RuntimeError(f"the {module} sweep failed: {out.stderr.strip().splitlines()[-1:]}")
    return float(out.stdout.strip().splitlines()[-1])


def measure(steps: int = STEPS, rounds: int = ROUNDS) -> dict[str, Any]:
    """Best-of-``rounds`` sweep rates of the baseline, this code and this code's kinematic
    car, and their ratios.

    Raises:
        RuntimeError: The baseline cannot be extracted (no git, no such commit).
    """
    import torch

    from hfbench.training.batched.sac import resolve_precision

    precision = resolve_precision("auto", torch.device("cpu"))
    workers = os.cpu_count() or 1
    best: dict[str, float] = {}
    with tempfile.TemporaryDirectory(prefix="hfbench-baseline-") as folder:
        site = baseline_package(Path(folder))
        if site is None:
            raise RuntimeError(f"commit {BASELINE_COMMIT[:12]} cannot be read from git here")
        plan = {
            "baseline": (site, "trainer_perf", workers, ""),
            "baseline_default": (site, "trainer_perf", None, ""),
            "current": (None, "studies.trainer_perf", workers, ""),
            "current_kinematic": (None, "studies.trainer_perf", workers, ', vehicle="kinematic"'),
            "current_one_batch": (None, "studies.trainer_perf", 1, ""),
        }
        for _ in range(rounds):
            for name, (where, module, batches, extra) in plan.items():
                value = sweep_rate_in_process(where, module, steps, batches, precision, extra)
                best[name] = max(best.get(name, 0.0), value)
                print(f"[sweep timing] {name:18s} {value:7.1f} steps/s", flush=True)
    return {
        "what": (
            "curvy_loop latent 10-run sweep (5 driving conditions x 2 seeds, batched trainer, "
            f"--workers {workers}, {steps} env steps a run, no evaluation), env steps summed "
            "over runs per second of wall time in a fresh process each (imports, process "
            f"starts included); best of {rounds} alternating rounds. baseline is commit "
            f"{BASELINE_COMMIT[:12]} (its default: the kinematic car), current this code "
            "(the dynamic car), current_kinematic this code on the kinematic car, "
            "current_one_batch this code with --workers 1 (one batch on every core: the "
            "default before orchestrator.default_batches), baseline_default the baseline "
            "without --workers (its default, one batch); current is this code's default"
        ),
        "baseline_commit": BASELINE_COMMIT,
        "baseline_default_workers": "None (its default: one batch on every core)",
        "steps_per_run": steps,
        "precision": precision,
        "workers": workers,
        "steps_per_s": best,
        "ratios": {
            "current_vs_baseline": best["current"] / best["baseline"],
            "current_kinematic_vs_baseline": best["current_kinematic"] / best["baseline"],
            "current_vs_current_one_batch": best["current"] / best["current_one_batch"],
            "current_default_vs_baseline_default": best["current"] / best["baseline_default"],
        },
        **provenance(),
    }


def main(argv: list[str] | None = None) -> int:
    """Print the figures, or write them to ``argv[0]``."""
    return write_result(measure(), sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    raise SystemExit(main())
