"""Where a result came from: package versions, machine, code commit."""

from __future__ import annotations

import functools
import platform
import subprocess
from importlib import metadata
from pathlib import Path
from typing import Any

BF16_CPU_FLAGS = ("avx512_bf16", "amx_bf16")  # either: the CPU computes bf16 natively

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


def cpu_has_native_bf16(cpuinfo: str | None = None) -> bool:
    """Whether the CPU flags (``/proc/cpuinfo``) include avx512_bf16 or AMX-BF16.

    Args:
        cpuinfo: Text of /proc/cpuinfo; read from disk when None.
    """
    if cpuinfo is None:
        try:
            with open("/proc/cpuinfo") as f:
                cpuinfo = f.read()
        except OSError:
            return False
    flags = set()
    for line in cpuinfo.splitlines():
        if line.startswith("flags"):
            flags.update(line.split(":", 1)[1].split())
    return any(flag in flags for flag in BF16_CPU_FLAGS)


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


def machine() -> dict[str, str | int | bool]:
    """Machine facts recorded beside timings: the CPU's model and its kind for torch
    (``cpu_kind``: the vector extension torch's kernels use, ``"AVX2"``, ``"AVX512"``, ...;
    ``native_bf16``: whether ``--precision auto`` is bf16 there), cores and Python."""
    import os

    import torch

    return {
        "cpu": cpu_name(),
        "cpu_kind": torch.backends.cpu.get_cpu_capability(),
        "native_bf16": cpu_has_native_bf16(),
        "cores": os.cpu_count() or 1,
        "python": platform.python_version(),
        "platform": platform.platform(),
    }


def provenance() -> dict[str, Any]:
    """Where a measurement came from, as a result file records it: ``machine``,
    ``versions`` and ``git_commit``."""
    return {"machine": machine(), "versions": package_versions(), "git_commit": git_commit()}
