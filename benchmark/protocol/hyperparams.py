"""SAC hyper-parameter files (``hfbench run --hyperparams FILE``), as RL Zoo users keep them.

A TOML or YAML file of ``SACConfig`` fields, for example::

    learning_rate = 1e-3
    batch_size = 512
    net_arch = [400, 300]

Fields left out keep their defaults (SB3's). RL Zoo's per-env nesting (a top-level table
named after the env, e.g. ``[curvy_loop]``) is accepted when the file holds exactly one
such table. The resulting ``SACConfig`` is part of every run's config, hence of its run id
and its run file. Both trainers read it.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import fields
from pathlib import Path
from typing import Any

from hfbench.protocol.config import SACConfig
from hfbench.scenarios.common.errors import UserError

_INTEGERS = ("buffer_size", "learning_starts", "batch_size", "torch_threads")
_POSITIVE = ("learning_rate", "buffer_size", "batch_size", "torch_threads")


def _read(path: Path) -> dict[str, Any]:
    """The file's mapping (TOML, or YAML by suffix).

    Raises:
        UserError: Unreadable, not a mapping, or YAML without PyYAML installed.
    """
    try:
        text = path.read_text()
    except OSError as error:
        raise UserError(f"{path}: {error.strerror or error}") from None
    if path.suffix.lower() in (".yml", ".yaml"):
        try:
            import yaml  # type: ignore[import-untyped]  # PyYAML ships no stubs
        except ModuleNotFoundError:
            raise UserError(
                f"{path}: YAML needs PyYAML (pip install pyyaml), or use TOML"
            ) from None
        try:
            data = yaml.safe_load(text)
        except yaml.YAMLError as error:
            raise UserError(f"{path}: not valid YAML ({str(error).splitlines()[0]})") from None
    else:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as error:
            raise UserError(f"{path}: not valid TOML ({error})") from None
    if not isinstance(data, dict):
        raise UserError(f"{path}: a hyper-parameter file holds a mapping of SAC settings")
    return data


def load_hyperparams(path: Path) -> SACConfig:
    """The ``SACConfig`` of a hyper-parameter file.

    Args:
        path: A ``.toml``, ``.yml`` or ``.yaml`` file.

    Raises:
        UserError: Unknown keys, wrong types or out-of-range values, named.
    """
    data = _read(path)
    known = {f.name for f in fields(SACConfig)}
    nested = [v for k, v in data.items() if isinstance(v, dict) and k not in known]
    if len(data) == 1 and len(nested) == 1:
        data = nested[0]
    unknown = sorted(set(data) - known)
    if unknown:
        raise UserError(
            f"{path}: unknown SAC setting(s) {', '.join(unknown)} "
            f"(known: {', '.join(sorted(known))})"
        )
    values: dict[str, Any] = {}
    for name, value in data.items():
        if name == "net_arch":
            if not (
                isinstance(value, list)
                and value
                and all(isinstance(v, int) and not isinstance(v, bool) and v > 0 for v in value)
            ):
                raise UserError(f"{path}: net_arch must be a list of positive layer sizes")
            values[name] = tuple(value)
            continue
        integer = name in _INTEGERS
        if isinstance(value, bool) or not isinstance(value, int if integer else int | float):
            kind = "an integer" if integer else "a number"
            raise UserError(f"{path}: {name} must be {kind}, got {value!r}")
        if not math.isfinite(value) or value < 0 or (name in _POSITIVE and value == 0):
            raise UserError(f"{path}: {name} must be finite and positive, got {value!r}")
        values[name] = value
    if "gamma" in values and not 0.0 < values["gamma"] < 1.0:
        raise UserError(f"{path}: gamma must lie in (0, 1), got {values['gamma']}")
    if "tau" in values and not 0.0 < values["tau"] <= 1.0:
        raise UserError(f"{path}: tau must lie in (0, 1], got {values['tau']}")
    return SACConfig(**values)
