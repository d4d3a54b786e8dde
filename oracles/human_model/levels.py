"""Named quality levels of the simulated human, shipped as channel profiles.

Each level is a TOML file in this package's ``profiles/`` folder: a one-line
``description`` and the tables ``[steer]``, ``[head]`` and ``[pendulum]`` of the
``SteerChannelConfig``, ``HeadChannelConfig`` and ``PendulumHandConfig`` constants it sets
(the wheel, the head and the hand on the pendulum's actuator); the rest keep their
defaults. ``expert`` sets
none (the simulated human of the published runs), ``typical`` and ``novice`` switch on
the imperfections of the human-operator model (``docs/design-notes.md``, "Simulated
humans as imperfect as people"). ``hfbench run --channel-profile typical`` gives the
conditions of each channel (the pendulum's oracle conditions: ``"pendulum"``) their level's
constants; a run records them in
``RunConfig.channel_params`` (``HumanLevel.params``: those that differ from the defaults,
so the ``expert`` runs keep the ids of runs without a profile).
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from importlib import resources
from typing import Any

from hfbench.oracles.human_model.channels import HeadChannelConfig, SteerChannelConfig
from hfbench.oracles.human_model.pendulum_hand import PendulumHandConfig

LEVELS = ("expert", "typical", "novice")  # best first
PROFILE_FOLDER = "profiles"
LEVEL_CHANNELS = ("steer", "head", "pendulum")  # the tables of a level file
ChannelConfig = SteerChannelConfig | HeadChannelConfig | PendulumHandConfig


@dataclass(frozen=True)
class HumanLevel:
    """A shipped quality level of the simulated human.

    Attributes:
        name: The level's name, e.g. ``"typical"``.
        description: One line on what the level is.
        steer: The wheel's constants.
        head: The head channel's constants.
        pendulum: The hand's constants on the pendulum's actuator (ideal by default).
    """

    name: str
    description: str
    steer: SteerChannelConfig
    head: HeadChannelConfig
    pendulum: PendulumHandConfig = field(default_factory=PendulumHandConfig)

    def config(self, channel: str) -> ChannelConfig:
        """The constants of ``channel`` (``"steer"``, ``"head"`` or ``"pendulum"``).

        Raises:
            ValueError: Unknown channel.
        """
        if channel == "steer":
            return self.steer
        if channel == "head":
            return self.head
        if channel == "pendulum":
            return self.pendulum
        raise ValueError(f"unknown channel {channel!r} (choose from: {', '.join(LEVEL_CHANNELS)})")

    def params(self, channel: str) -> tuple[tuple[str, float], ...]:
        """The (name, value) constants of ``channel`` that differ from the defaults, sorted
        by name: what a run of this level records in ``RunConfig.channel_params``.

        Raises:
            ValueError: Unknown channel.
        """
        config = self.config(channel)
        default = asdict(type(config)())
        return tuple(
            (name, float(value))
            for name, value in sorted(asdict(config).items())
            if value != default[name]
        )


def level_names() -> tuple[str, ...]:
    """The shipped levels, best first."""
    return LEVELS


def level_of(channel: str, params: tuple[tuple[str, float], ...]) -> str | None:
    """The shipped level whose ``channel`` constants are ``params`` (what a run records in
    ``RunConfig.channel_params``), or None where none is (a calibrated twin's or a hand-made
    profile). No constants is ``"expert"``.

    Raises:
        ValueError: Unknown channel.
    """
    recorded = tuple(sorted((name, float(value)) for name, value in params))
    for name in LEVELS:
        if load_level(name).params(channel) == recorded:
            return name
    return None


@functools.cache  # shipped files, read once: the leaderboard names every entry's level
def load_level(name: str) -> HumanLevel:
    """The shipped level ``name``.

    Raises:
        ValueError: Unknown name, or a shipped file that is not a valid profile.
    """
    if name not in LEVELS:
        raise ValueError(f"unknown human level {name!r} (choose from: {', '.join(LEVELS)})")
    text = (resources.files(__package__) / PROFILE_FOLDER / f"{name}.toml").read_text()
    data = tomllib.loads(text)
    unknown = sorted(set(data) - {"description", *LEVEL_CHANNELS})
    if unknown:
        raise ValueError(f"human level {name}: unknown keys {', '.join(unknown)}")
    description = data.get("description")
    if not isinstance(description, str) or not description or "\n" in description:
        raise ValueError(f"human level {name}: needs a one-line description")
    steer = _channel_config(name, SteerChannelConfig, data.get("steer", {}))
    head = _channel_config(name, HeadChannelConfig, data.get("head", {}))
    pendulum = _channel_config(name, PendulumHandConfig, data.get("pendulum", {}))
    assert isinstance(steer, SteerChannelConfig) and isinstance(head, HeadChannelConfig)
    assert isinstance(pendulum, PendulumHandConfig)
    return HumanLevel(name, description, steer, head, pendulum)


def _channel_config(
    name: str,
    kind: type[SteerChannelConfig] | type[HeadChannelConfig] | type[PendulumHandConfig],
    table: Any,
) -> ChannelConfig:
    """One channel's table of a level file, checked and built."""
    if not isinstance(table, dict):
        raise ValueError(f"human level {name}: {kind.__name__} needs a table")
    known = {f.name for f in fields(kind)}
    unknown = sorted(set(table) - known)
    if unknown:
        raise ValueError(f"human level {name}: unknown constants {', '.join(unknown)}")
    for key, value in table.items():
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ValueError(f"human level {name}: {key} must be a number")
        if not math.isfinite(value):
            raise ValueError(f"human level {name}: {key} must be finite")
    return kind(**{k: float(v) for k, v in table.items()})
