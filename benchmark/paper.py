"""The paper's published numbers that the report and figures set beside ours.

Table 2 of the paper: improvement of the mean training return over SAC [%], by the condition of
this suite that reproduces the column; the CARLA columns map to every driving scenario. This is
data only; the condition table (one row per condition) may absorb it.
"""

from __future__ import annotations

PENDULUM_TRACK = "pendulum"
DRIVING_TRACK = "driving"

TABLE_2_IMPROVEMENT_PCT: dict[str, dict[str, float]] = {
    PENDULUM_TRACK: {"oracle-continuous": 43.6, "oracle-discrete": 74.9},
    DRIVING_TRACK: {
        "steer-continuous": 37.9,
        "steer-discrete": 91.1,
        "head-continuous": 10.3,
        "head-discrete": 62.9,
    },
}
"""Per track, per condition: the paper's Table 2 value [%]."""

TABLE_2_SOURCE = {PENDULUM_TRACK: "pendulum", DRIVING_TRACK: "CARLA"}
"""Per track, the paper's setting its Table 2 column comes from."""


def track(scenario: str) -> str:
    """The paper's track of a scenario: the pendulum, or driving for every other scenario."""
    return PENDULUM_TRACK if scenario == PENDULUM_TRACK else DRIVING_TRACK


def paper_improvement(scenario: str, condition: str) -> float | None:
    """The paper's Table 2 value [%] for a condition on a scenario, or None where it has none."""
    return TABLE_2_IMPROVEMENT_PCT[track(scenario)].get(condition)
