"""Where a result came from: package versions, machine, code commit."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

TRACKED_PACKAGES = (
    "hfbench",
    "stable-baselines3",
    "torch",
    "gymnasium",
    "mujoco",
    "numpy",
    "scipy",
    "libsumo",
    "sumolib",
    "pybullet",
    "filterpy",
)


def package_versions() -> dict[str, str | None]:
    """Installed version of each tracked package (None where it is not installed)."""
    versions: dict[str, str | None] = {}
    for name in TRACKED_PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def cpu_name() -> str:
    """The CPU model, e.g. ``"Intel(R) Xeon(R) ..."``, or the platform's processor string."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or platform.machine()


@functools.cache
def git_commit() -> str | None:
    """Commit of the source tree hfbench runs from, if it is a git checkout: read once per
    process, so a run records the commit its process started training with, not the one
    checked out when it ends (workers call this before they train)."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() or None if out.returncode == 0 else None


def machine() -> dict[str, str | int]:
    """Machine facts recorded beside timings."""
    import os

    return {
        "cpu": cpu_name(),
        "cores": os.cpu_count() or 1,
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def provenance() -> dict[str, Any]:
    """Where a measurement came from, as a result file records it: ``machine``,
    ``versions`` and ``git_commit``."""
    return {"machine": machine(), "versions": package_versions(), "git_commit": git_commit()}
