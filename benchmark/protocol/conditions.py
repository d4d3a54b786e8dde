"""The feedback conditions: one frozen table that every module looks conditions up in.

A condition says which expert, if any, acts during the feedback window, through which
channel, and how its action is encoded. Every other module refers to a condition through
this table (``get_condition``, the module constants, ``conditions_of``); condition names
appear as strings only here, in the CLI and in tests (``tests/test_architecture.py``).

To add a condition, add one ``Condition`` to ``CONDITIONS`` (and, for a new kind of expert,
a builder for its ``expert`` name in ``hfbench.protocol.builders.EXPERT_BUILDERS``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from hfbench.scenarios.common.errors import UserError

Track = Literal["pendulum", "driving"]
ExpertKind = Literal["pendulum_lqr", "driving_human"]
Encoding = Literal["continuous", "discrete"]
TRACKS: tuple[Track, ...] = ("pendulum", "driving")
COMBINED_CHANNEL = "head+steer"  # both driving channels at once (oracles.driving_expert)


@dataclass(frozen=True)
class Condition:
    """One feedback condition of the suite.

    Attributes:
        name: CLI value and JSON key, e.g. ``"steer-discrete"``.
        tracks: Tracks the condition applies to (the baseline applies to every track).
        expert: Kind of expert that acts in the window (``run_setup.EXPERT_BUILDERS``), or
            None for plain SAC.
        channel: How the expert's action reaches the car: ``"oracle"`` (the action as the
            controller computes it), ``"steer"`` (a steering wheel), ``"head"`` (head
            direction); None without an expert.
        encoding: ``"continuous"`` or ``"discrete"`` (``--bins`` equal bins); None without an
            expert.
        colour: Matplotlib colour of the condition in every figure.
        paper_improvement_pct: Improvement of the mean training return over SAC [%] in the
            paper's Table 2 for the column this condition reproduces (the CARLA columns for
            every driving scenario), or None where the paper has none.
        help: One line for ``hfbench list``.
        in_default_sweep: Whether ``hfbench run`` without ``--conditions`` trains it (False
            for the study's extra conditions, which only an explicit ``--conditions`` runs).
    """

    name: str
    tracks: tuple[Track, ...]
    expert: ExpertKind | None
    channel: str | None
    encoding: Encoding | None
    colour: str
    paper_improvement_pct: float | None
    help: str
    in_default_sweep: bool = True

    @property
    def is_baseline(self) -> bool:
        """True for plain SAC, the condition every other one is compared with."""
        return self.expert is None


SAC = Condition(
    name="sac",
    tracks=TRACKS,
    expert=None,
    channel=None,
    encoding=None,
    colour="tab:blue",  # sac is blue, as in the paper's figures
    paper_improvement_pct=None,
    help="plain SAC, no expert (the baseline)",
)
ORACLE_CONTINUOUS = Condition(
    name="oracle-continuous",
    tracks=("pendulum",),
    expert="pendulum_lqr",
    channel="oracle",
    encoding="continuous",
    colour="tab:red",
    paper_improvement_pct=43.6,
    help="pendulum LQR, action as is",
)
ORACLE_DISCRETE = Condition(
    name="oracle-discrete",
    tracks=("pendulum",),
    expert="pendulum_lqr",
    channel="oracle",
    encoding="discrete",
    colour="tab:green",
    paper_improvement_pct=74.9,
    help="pendulum LQR, snapped to --bins equal bins",
)
STEER_CONTINUOUS = Condition(
    name="steer-continuous",
    tracks=("driving",),
    expert="driving_human",
    channel="steer",
    encoding="continuous",
    colour="tab:orange",
    paper_improvement_pct=37.9,
    help="steering-wheel channel, value as is",
)
STEER_DISCRETE = Condition(
    name="steer-discrete",
    tracks=("driving",),
    expert="driving_human",
    channel="steer",
    encoding="discrete",
    colour="tab:green",
    paper_improvement_pct=91.1,
    help="steering-wheel channel, snapped to --bins bins",
)
HEAD_CONTINUOUS = Condition(
    name="head-continuous",
    tracks=("driving",),
    expert="driving_human",
    channel="head",
    encoding="continuous",
    colour="tab:purple",
    paper_improvement_pct=10.3,
    help="head-direction channel, bins + one-bin uniform noise",
)
HEAD_DISCRETE = Condition(
    name="head-discrete",
    tracks=("driving",),
    expert="driving_human",
    channel="head",
    encoding="discrete",
    colour="tab:brown",
    paper_improvement_pct=62.9,
    help="head-direction channel, bins",
)
HEAD_STEER_DISCRETE = Condition(
    name="head-steer-discrete",
    tracks=("driving",),
    expert="driving_human",
    channel=COMBINED_CHANNEL,
    encoding="discrete",
    colour="tab:olive",
    paper_improvement_pct=None,
    help="head and steering together (the paper's future work): mean of both, in bins",
    in_default_sweep=False,
)

# The table, in the paper's order: the baseline first, then the pendulum, then driving.
CONDITIONS: tuple[Condition, ...] = (
    SAC,
    ORACLE_CONTINUOUS,
    ORACLE_DISCRETE,
    STEER_CONTINUOUS,
    STEER_DISCRETE,
    HEAD_CONTINUOUS,
    HEAD_DISCRETE,
    HEAD_STEER_DISCRETE,
)
BASELINE = SAC
UNKNOWN_COLOUR = "tab:gray"

_BY_NAME = {c.name: c for c in CONDITIONS}
assert len(_BY_NAME) == len(CONDITIONS), "condition names must be unique"


def get_condition(name: str) -> Condition:
    """The condition of a name.

    Raises:
        UserError: No condition has that name; the message lists the known ones.
    """
    if name not in _BY_NAME:
        raise UserError(f"unknown condition {name!r} (known: {', '.join(_BY_NAME)})")
    return _BY_NAME[name]


def conditions_of(track: Track, every: bool = False) -> tuple[Condition, ...]:
    """The conditions of a track's default sweep (``every``: also those outside it, e.g.
    ``head-steer-discrete``), the baseline first, in table order."""
    return tuple(c for c in CONDITIONS if track in c.tracks and (every or c.in_default_sweep))


def find(track: Track, channel: str, encoding: str) -> Condition | None:
    """The condition of a track with that channel and encoding, or None."""
    for condition in conditions_of(track):
        if condition.channel == channel and condition.encoding == encoding:
            return condition
    return None


def channels_of(track: Track) -> tuple[str, ...]:
    """The feedback channels of a track's conditions, in table order."""
    channels = (c.channel for c in conditions_of(track) if c.channel is not None)
    return tuple(dict.fromkeys(channels))


def condition_order(name: str) -> tuple[int, str]:
    """Sort key of a condition name: table order (the paper's), unknown names last by name."""
    names = list(_BY_NAME)
    return (names.index(name) if name in names else len(names), name)


def colour(name: str) -> str:
    """The condition's colour in every figure (grey for a name not in the table)."""
    condition = _BY_NAME.get(name)
    return condition.colour if condition is not None else UNKNOWN_COLOUR


def paper_improvement(name: str) -> float | None:
    """The paper's Table 2 value [%] of a condition, or None where the paper has none."""
    condition = _BY_NAME.get(name)
    return condition.paper_improvement_pct if condition is not None else None


def paper_encoding_gap(track: Track, channel: str) -> float | None:
    """The paper's discrete − continuous on a channel in this report's unit, ``100 ·
    (discrete − continuous) / continuous`` of the mean return, from its Table 2 improvements
    over SAC: ``100 · ((1 + d/100) / (1 + c/100) − 1)`` [%]; None where it has no pair."""
    discrete, continuous = find(track, channel, "discrete"), find(track, channel, "continuous")
    if discrete is None or continuous is None:
        return None
    d, c = discrete.paper_improvement_pct, continuous.paper_improvement_pct
    if d is None or c is None:
        return None
    return 100.0 * ((1.0 + d / 100.0) / (1.0 + c / 100.0) - 1.0)
