"""Presets (``--preset quick|paper``) are data: ``presets.toml`` in the package."""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from functools import cache
from importlib import resources

from hfbench.scenarios.common.errors import UserError

DEFAULT_PRESET = "paper"


@dataclass(frozen=True)
class Preset:
    """Protocol values of a preset for one scenario kind.

    Attributes:
        name: Preset name.
        seeds: Seeds per condition, >= 1.
        steps: Training budget per run [env steps], >= 1 (used where ``episodes`` is None).
        episodes: Training budget per run [episodes], >= 1, or None for a step budget.
        feedback_steps: Feedback window [env steps], >= 0.
        period: The expert acts every ``period``-th step of the window, >= 1.
        bins: Bins of the discrete encoding, >= 1.
        eval_episodes: Deterministic evaluation episodes after training, >= 0.
    """

    name: str
    seeds: int
    steps: int
    feedback_steps: int
    period: int
    bins: int
    eval_episodes: int
    episodes: int | None = None


@cache
def _table() -> dict:
    return tomllib.loads(resources.files("hfbench.protocol").joinpath("presets.toml").read_text())


def preset_names() -> list[str]:
    """Names of all presets."""
    return list(_table())


def describe(name: str) -> str:
    """One-line description of a preset."""
    return _table()[name]["description"]


def load_preset(name: str, kind: str) -> Preset:
    """The preset's values for a scenario kind (``"pendulum"`` or ``"driving"``).

    Raises:
        UserError: Unknown preset.
    """
    table = _table()
    if name not in table:
        raise UserError(f"unknown preset {name!r} (choose from: {', '.join(table)})")
    p = table[name]
    return Preset(
        name=name,
        seeds=p["seeds"][kind],
        steps=p["steps"][kind],
        feedback_steps=p["feedback_steps"],
        period=p["period"],
        bins=p["bins"],
        eval_episodes=p["eval_episodes"],
        episodes=p.get("episodes", {}).get(kind),
    )
