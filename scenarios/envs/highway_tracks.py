"""The highway-env scenarios of the catalogue, as data: names, ids, lanes, limits, config.

highway-env (Farama's ``highway_env``, pinned in ``pyproject.toml``) is a third track beside
the SUMO roads and the pendulum. This module only describes its scenarios, so that the
registry, the CLI and the run config can list and check them without importing
highway-env; ``hfbench.scenarios.highway`` holds the adapter that runs them.

Each track names a highway-env env and the lanes of the route the ego car keeps: the
lane graph's edges in driving order, lane ``k`` of each, the same ``k`` the car spawns
on. ``HIGHWAY_CONFIG`` is what the adapter sets in every highway-env config and why:
one simulation step per env step of 0.1 s (the suite's dt; racetrack-v1's own 15 Hz /
5 Hz takes three steps per action), the car with acceleration and steering, and no
observation of cost inside highway-env's step: racetrack-v1's occupancy grid, and the
pandas tables of its ``Kinematics`` observation, are most of its step time
(``docs/scenarios.md``); the ``"kinematics"`` mode computes the latter without pandas.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from hfbench.scenarios.common.errors import ScenarioNotFound
from hfbench.scenarios.envs.driving_spec import DrivingSpec

HIGHWAY_PREFIX = "highway:"  # scenario names: "highway:racetrack", as "net:<stem>"
HIGHWAY_ENV_VERSION = "1.12"  # the tested highway-env release line (pyproject.toml)
# Observation modes of the highway-env scenarios, the default first: highway-env's own
# Kinematics, the suite's road-relative state computed on highway-env's lanes, and
# highway-env's rendered view through the autoencoder trained on its frames.
HIGHWAY_OBSERVATIONS = ("kinematics", "truth", "truth_scaled", "latent")
# The ``latent`` mode's autoencoder of the highway-env scenarios (``hfbench.encoders``
# weights name): trained on highway-env's view of both tracks, not on the SUMO camera.
HIGHWAY_ENCODER = "highway"
# The ``latent`` mode's view (``hfbench.scenarios.highway.top_down_view``), at the frame
# size of ``DrivingConfig.camera``: 2 px per metre shows 32 m around the ego car in 64 px
# (a 5 m car is 10 px long; a racetrack lane 10 px wide), the car at the centre.
HIGHWAY_LATENT_VIEW: dict[str, Any] = {
    "scaling": 2.0,  # [px/m]
    "centering_position": [0.5, 0.5],  # the ego car's place in the frame, [0, 1] each way
}
# The cars of the highway-env tracks, as ``RunConfig.vehicle`` records them: highway-env's
# own, neither of the suite's (``hfbench.scenarios.vehicle.cars.VEHICLES``).
HIGHWAY_VEHICLES = ("highway-kinematic", "highway-bicycle")
ENTRY_POINT = "hfbench.scenarios.highway.adapter:make_highway_env"

# Set in every highway-env config (over the env's own defaults).
HIGHWAY_CONFIG: dict[str, Any] = {
    "simulation_frequency": 10,  # [Hz] one integration step per action, dt = 0.1 s
    "policy_frequency": 10,  # [Hz]
    "offscreen_rendering": True,  # frames drawn on a surface, never a window
    # [px] render()'s view: a multiple of 16 (H.264 macroblocks), so videos keep the frame
    # size (racetrack-v1's own 600 px made the video writer resize to 608 px, with a warning)
    "screen_width": 608,
    "screen_height": 608,
    "action": {
        "type": "ContinuousAction",
        "longitudinal": True,
        "lateral": True,
        "dynamical": False,  # highway-env's kinematic Vehicle (``HighwayTrack.dynamical``)
        "acceleration_range": [-6.0, 3.0],  # [m/s²] the suite's car (BicycleParams)
        "steering_range": [-0.7853981633974483, 0.7853981633974483],  # [rad] ±π/4, its own
    },
    # What highway-env's own step observes: nothing of cost. The suite computes the
    # Kinematics observation itself, without pandas (``KINEMATICS``, below).
    "observation": {"type": "AttributesObservation", "attributes": ["time"]},
}


# highway-env's ``Kinematics`` observation of the ``"kinematics"`` mode (its constructor's
# arguments; ``features_range`` is the track's), computed by
# ``hfbench.scenarios.highway.kinematics_observation`` equal to highway-env's own.
KINEMATICS: dict[str, Any] = {
    "vehicles_count": 3,  # the ego car and its two nearest vehicles
    "features": ["presence", "x", "y", "vx", "vy", "cos_h", "sin_h", "lat_off", "ang_off"],
    "absolute": False,
    "normalize": True,
    "clip": True,
    "see_behind": True,
    "observe_intentions": False,
}


@dataclass(frozen=True)
class HighwayTrack:
    """One highway-env scenario of the catalogue.

    Attributes:
        name: CLI name and JSON key, ``"highway:<name>"``.
        highway_id: The highway-env Gymnasium id it runs, e.g. ``"racetrack-v1"``.
        env_id: The suite's Gymnasium id, e.g. ``"hfbench/HighwayRacetrack-v0"``.
        description: One line for ``hfbench list``.
        edges: The route's lane-graph edges ``(from, to)`` in driving order.
        closed: The route is a loop (the last edge leads back to the first).
        cruise_speed: Speed of the spawn and of the expert's speed keeper [m/s].
        max_steps: Episode step limit [steps of 0.1 s].
        features_range: Bounds [min, max] that highway-env's Kinematics observation maps
            to [-1, 1]: ``x``, ``y`` [m] (the ego car's absolute position, the others'
            relative to it) and ``vx``, ``vy`` [m/s].
        dynamical: Drive highway-env's ``BicycleVehicle`` (a dynamic single track with
            linear tyres: lane-keeping-v0's own car, which its step needs) instead of its
            kinematic ``Vehicle``.
        config: More highway-env config set for this track (over ``HIGHWAY_CONFIG``).
        observations: Observation modes offered, the default first.
    """

    name: str
    highway_id: str
    env_id: str
    description: str
    edges: tuple[tuple[str, str], ...]
    closed: bool
    cruise_speed: float
    max_steps: int
    features_range: dict[str, list[float]] = field(default_factory=dict)
    dynamical: bool = False
    config: dict[str, Any] = field(default_factory=dict)
    observations: tuple[str, ...] = HIGHWAY_OBSERVATIONS

    @property
    def vehicle(self) -> str:
        """The car as ``RunConfig.vehicle`` records it: ``"highway-bicycle"`` (highway-env's
        ``BicycleVehicle``) or ``"highway-kinematic"`` (its kinematic ``Vehicle``)."""
        return HIGHWAY_VEHICLES[1] if self.dynamical else HIGHWAY_VEHICLES[0]

    def highway_config(self) -> dict[str, Any]:
        """The whole config the adapter gives highway-env (a new dict per call)."""
        return {
            **HIGHWAY_CONFIG,
            "action": {**HIGHWAY_CONFIG["action"], "dynamical": self.dynamical},
            "observation": dict(HIGHWAY_CONFIG["observation"]),
            "duration": self.max_steps,  # [s] never reached: the adapter truncates first
            **self.config,
        }

    def spec(self) -> DrivingSpec:
        """The track as a ``DrivingSpec`` (name, cruise speed, step limit, observations);
        its network and route files are SUMO's and do not exist here."""
        return DrivingSpec(
            name=self.name,
            description=self.description,
            route=tuple(f"{a}-{b}" for a, b in self.edges),
            cruise_speed=self.cruise_speed,
            max_steps=self.max_steps,
            observations=self.observations,
        )

    def kinematics_config(self) -> dict[str, Any]:
        """The ``Kinematics`` observation's arguments on this track (a new dict per call)."""
        return {**KINEMATICS, "features_range": self.features_range}

    def describe(self) -> str:
        """The track's highway-env id, version, config and observation in one line (for the
        run config: runs under another config never share a run id)."""
        config = {**self.highway_config(), "kinematics": self.kinematics_config()}
        keys = sorted(config)
        text = ";".join(f"{k}={config[k]!r}" for k in keys)
        return f"highway-env {HIGHWAY_ENV_VERSION} {self.highway_id};{text}"


_SPEED_RANGE = [-20.0, 20.0]  # [m/s] twice the cruise speed, either way

HIGHWAY_TRACKS: dict[str, HighwayTrack] = {
    track.name: track
    for track in (
        HighwayTrack(
            name="highway:racetrack",
            highway_id="racetrack-v1",
            env_id="hfbench/HighwayRacetrack-v0",
            description=(
                "highway-env racetrack-v1: two-lane closed circuit, radii 15-25 m, "
                "highway-env's IDM traffic"
            ),
            edges=(
                ("a", "b"),
                ("b", "c"),
                ("c", "d"),
                ("d", "e"),
                ("e", "f"),
                ("f", "g"),
                ("g", "h"),
                ("h", "i"),
                ("i", "a"),
            ),
            closed=True,
            # Slower than racetrack-v1's IDM car ahead (6-9 m/s, its own spawn), which the
            # suite's oracles, keeping the lane at a set speed, would run into otherwise.
            cruise_speed=5.0,
            max_steps=1000,
            features_range={
                "x": [-150.0, 150.0],
                "y": [-150.0, 150.0],
                "vx": _SPEED_RANGE,
                "vy": _SPEED_RANGE,
            },
        ),
        HighwayTrack(
            name="highway:lane-keeping",
            highway_id="lane-keeping-v0",
            env_id="hfbench/HighwayLaneKeeping-v0",
            description=(
                "highway-env lane-keeping-v0: an oblique straight into a 500 m sine lane "
                "(5 m amplitude, 100 m period), no traffic"
            ),
            edges=(("c", "d"), ("d", "a"), ("a", "b")),
            closed=False,
            cruise_speed=10.0,
            dynamical=True,
            max_steps=800,
            # [px] lane-keeping-v0's own view is 600 x 250: a multiple of 16 for videos
            config={"screen_height": 256},
            features_range={
                "x": [-600.0, 600.0],
                "y": [-600.0, 600.0],
                "vx": _SPEED_RANGE,
                "vy": _SPEED_RANGE,
            },
        ),
    )
}


def is_highway(scenario: str) -> bool:
    """The scenario name is one of highway-env's (``"highway:..."``)."""
    return scenario.startswith(HIGHWAY_PREFIX)


def highway_track(scenario: str) -> HighwayTrack:
    """The track of a highway-env scenario name.

    Raises:
        ScenarioNotFound: Not a highway-env scenario of the catalogue.
    """
    if scenario not in HIGHWAY_TRACKS:
        known = ", ".join(HIGHWAY_TRACKS)
        raise ScenarioNotFound(f"unknown highway-env scenario {scenario!r} (known: {known})")
    return HIGHWAY_TRACKS[scenario]


def register_highway_envs() -> list[str]:
    """Register the highway-env scenarios' suite ids with Gymnasium (idempotent).

    Each id's kwargs are plain JSON: the scenario name and ``{"obs": "kinematics"}``.
    """
    for name, track in HIGHWAY_TRACKS.items():
        if track.env_id in gym.registry:
            continue
        gym.register(
            id=track.env_id,
            entry_point=ENTRY_POINT,
            max_episode_steps=track.max_steps,
            kwargs={"scenario": name, "config": {"obs": track.observations[0]}},
        )
    return [track.env_id for track in HIGHWAY_TRACKS.values()]
