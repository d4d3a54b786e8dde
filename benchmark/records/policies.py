"""Saved agents: every run's final policy, in Stable-Baselines3's zip format.

The convention every trainer of the suite follows: the policy of the run whose file is
``DIR/runs/<stem>.json`` lives at ``DIR/policies/<stem>.zip`` and loads with
``stable_baselines3.SAC.load``; the run file's ``"policy_file"`` holds that path relative
to ``DIR`` (``"policies/<stem>.zip"``), or ``null`` when the sweep ran with
``--no-save-policy``. The zip is written before the run file and atomically (temp file,
then rename), so a complete run file never names a half-written policy.
"""

from __future__ import annotations

import io
import zipfile
from pathlib import Path
from typing import TYPE_CHECKING

from hfbench.records.held_signals import stop_signals_held
from hfbench.scenarios.common.atomic_file import atomic_open
from hfbench.scenarios.common.errors import UserError

if TYPE_CHECKING:
    from stable_baselines3 import SAC
    from stable_baselines3.common.base_class import BaseAlgorithm

    from hfbench.protocol.config import RunConfig

POLICIES_FOLDER = "policies"
POLICY_SUFFIX = ".zip"


def policy_file(config: RunConfig) -> str:
    """The run record's ``"policy_file"``: ``policies/<run file stem>.zip`` (relative to DIR)."""
    stem = config.file_name().removesuffix(".json")
    return f"{POLICIES_FOLDER}/{stem}{POLICY_SUFFIX}"


def policy_bytes(model: BaseAlgorithm) -> bytes:
    """The model in SB3's zip format (``model.save``), as bytes (to write or send)."""
    buffer = io.BytesIO()
    with stop_signals_held():  # a stop inside SB3's zip writer would read as a crash
        model.save(buffer)
    return buffer.getvalue()


def write_policy(out: Path, config: RunConfig, data: bytes) -> str:
    """Write a policy zip atomically to ``out/policies/``; returns its ``policy_file``.

    Args:
        out: Sweep folder (``DIR``).
        config: The run.
        data: ``policy_bytes`` of the trained model.
    """
    relative = policy_file(config)
    with atomic_open(out / relative) as f:
        f.write(data)
    return relative


def load_policy(path: Path) -> SAC:
    """Load a saved policy on the CPU.

    Raises:
        UserError: The file is missing or not a loadable SB3 SAC zip.
    """
    from stable_baselines3 import SAC

    if not path.is_file():
        raise UserError(f"policy file not found: {path}")
    try:
        return SAC.load(path, device="cpu")
    except (zipfile.BadZipFile, EOFError, KeyError, ValueError, RuntimeError, OSError) as error:
        raise UserError(f"{path}: not a loadable SAC policy ({type(error).__name__})") from None
