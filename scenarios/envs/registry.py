"""The scenario catalogue: every track the suite knows, by its CLI name."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from hfbench.scenarios.common.errors import ScenarioNotFound
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_TRACKS
from hfbench.scenarios.envs.pendulum import PENDULUM_ENV_ID

ScenarioKind = Literal["pendulum", "driving"]


@dataclass(frozen=True)
class Scenario:
    """One entry of the catalogue.

    Attributes:
        name: CLI name and JSON key, e.g. ``"curvy_loop"``.
        kind: The track: ``"pendulum"`` (MuJoCo) or ``"driving"`` (a SUMO road network, or
            highway-env's roads: ``highway_tracks``); the
            conditions that apply are the track's (``hfbench.protocol.conditions.conditions_of``).
        env_id: Gymnasium id, e.g. ``"hfbench/CurvyLoop-v2"``.
        description: One line for ``hfbench list``.
        observations: Observation modes the scenario offers, the default first.
    """

    name: str
    kind: ScenarioKind
    env_id: str
    description: str
    observations: tuple[str, ...]


PENDULUM = Scenario(
    name="pendulum",
    kind="pendulum",
    env_id=PENDULUM_ENV_ID,
    description="MuJoCo inverted pendulum (InvertedPendulum-v5), LQR as the ideal expert",
    observations=("truth",),
)


def _driving_scenarios() -> list[Scenario]:
    """The SUMO lane-keeping scenarios of the catalogue (empty until they are installed)."""
    try:
        from hfbench.scenarios.envs.driving_spec import catalogue_names, load_spec
    except ImportError:
        return []
    scenarios = []
    for name in catalogue_names():
        spec = load_spec(name)
        if spec.env_id is None:
            raise ScenarioNotFound(f"catalogue scenario {name!r} names no env_id")
        scenarios.append(
            Scenario(
                name=name,
                kind="driving",
                env_id=spec.env_id,
                description=spec.description,
                observations=spec.observations,
            )
        )
    return scenarios


def _highway_scenarios() -> list[Scenario]:
    """highway-env's scenarios (``highway_tracks``): the driving track on its roads."""
    return [
        Scenario(
            name=track.name,
            kind="driving",
            env_id=track.env_id,
            description=track.description,
            observations=track.observations,
        )
        for track in HIGHWAY_TRACKS.values()
    ]


def list_scenarios() -> list[Scenario]:
    """All scenarios: the SUMO driving ones in catalogue order, highway-env's, the pendulum."""
    return [*_driving_scenarios(), *_highway_scenarios(), PENDULUM]


def get_scenario(name: str) -> Scenario:
    """Look a scenario up by name.

    Raises:
        ScenarioNotFound: The name is not in the catalogue; the message lists the known ones.
    """
    scenarios = {s.name: s for s in list_scenarios()}
    if name not in scenarios:
        known = ", ".join(scenarios)
        raise ScenarioNotFound(f"unknown scenario {name!r} (known: {known})")
    return scenarios[name]
