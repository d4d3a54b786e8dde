"""highway-env's ``Kinematics`` observation, computed without pandas, flattened.

highway-env's ``KinematicObservation.observe`` builds pandas tables at every call, most of
a racetrack step's time under cProfile (``docs/scenarios.md``). This model asks
highway-env for the same things, its road's nearest vehicles
(``Road.close_objects_to``) and each vehicle's features (``Vehicle.to_dict``), and
does the table work in numpy; ``tests/scenarios/highway`` checks it equals highway-env's
own observation with the same arguments (``highway_tracks.KINEMATICS``).

The rows are the ego car and its ``vehicles_count - 1`` nearest vehicles (behind too,
zeros where fewer are near); the columns are ``features``:

* ``presence`` (1, or 0 for an empty row);
* ``x``, ``y`` [m]: the ego car's position, the others' relative to it, and ``vx``,
  ``vy`` [m/s] the same way, each mapped linearly from the track's ``features_range``
  to [-1, 1] and clipped there;
* ``cos_h``, ``sin_h``: the heading's cosine and sine;
* ``lat_off`` [m] and ``ang_off`` [rad]: the offset and heading relative to the lane
  highway-env puts the vehicle on (its nearest lane), unscaled; the space bounds them by
  ±``MAX_LANE_OFFSET`` and ±π.

What the suite's ``truth`` mode gives beyond it is the road's curvature ahead; a policy
on this observation reads where the curves are from the ego car's position on a fixed
track.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

if TYPE_CHECKING:
    from hfbench.scenarios.highway.adapter import HighwayDrivingEnv

MAX_LANE_OFFSET = 10.0  # [m] bound of lat_off (a racetrack-v1 road is 10 m wide)
_BOUNDS = {  # feature -> (low, high) of the space; the rest lie in [-1, 1]
    "presence": (0.0, 1.0),
    "lat_off": (-MAX_LANE_OFFSET, MAX_LANE_OFFSET),
    "ang_off": (-math.pi, math.pi),
}


def kinematics_rows(highway: Any, config: dict[str, Any]) -> np.ndarray:
    """highway-env's ``Kinematics`` observation of ``highway``'s ego car, (rows, features).

    Args:
        highway: A highway-env env (its ``road`` and ``vehicle``).
        config: ``KinematicObservation``'s arguments: ``vehicles_count``, ``features``,
            ``features_range``, ``absolute``, ``normalize``, ``clip``, ``see_behind``,
            ``observe_intentions`` (``highway_tracks.HighwayTrack.kinematics_config``).
    """
    features: list[str] = config["features"]
    count = int(config["vehicles_count"])
    ego = highway.vehicle
    near = highway.road.close_objects_to(
        ego,
        highway.PERCEPTION_DISTANCE,
        count=count - 1,
        see_behind=config["see_behind"],
        sort=True,
        vehicles_only=False,
    )
    origin = None if config["absolute"] else ego
    records = [ego.to_dict()]
    records += [v.to_dict(origin, observe_intentions=config["observe_intentions"]) for v in near]
    table = np.array([[float(r[f]) for f in features] for r in records], dtype=np.float64)
    if config["normalize"]:
        for column, name in enumerate(features):
            if name in config["features_range"]:
                low, high = config["features_range"][name]
                table[:, column] = -1.0 + 2.0 * (table[:, column] - low) / (high - low)
                if config["clip"]:
                    table[:, column] = np.clip(table[:, column], -1.0, 1.0)
    rows = np.zeros((count, len(features)), dtype=np.float32)
    rows[: len(table)] = table[:count]
    return rows


class KinematicsObservation:
    """The ``"kinematics"`` mode of a highway-env scenario, shape (rows × features,)."""

    def __init__(self, env: HighwayDrivingEnv) -> None:
        self.config = env.track.kinematics_config()
        features: list[str] = self.config["features"]
        rows = int(self.config["vehicles_count"])
        low = [_BOUNDS.get(f, (-1.0, 1.0))[0] for f in features] * rows
        high = [_BOUNDS.get(f, (-1.0, 1.0))[1] for f in features] * rows
        self.space = gym.spaces.Box(
            np.array(low, dtype=np.float32), np.array(high, dtype=np.float32), dtype=np.float32
        )

    def observe(self, env: HighwayDrivingEnv) -> np.ndarray:
        """The observation of the current state, flattened and clipped to the space."""
        flat = kinematics_rows(env.highway, self.config).reshape(-1)
        return np.clip(flat, self.space.low, self.space.high)
