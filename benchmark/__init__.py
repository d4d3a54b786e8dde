"""hfbench: a benchmark of RL from expert feedback (discrete vs continuous, steer vs head).

Importing the package registers the Gymnasium ids ``hfbench/CurvyLoop-v2`` and friends, and
highway-env's scenarios' ``hfbench/HighwayRacetrack-v0`` and ``hfbench/HighwayLaneKeeping-v0``.
"""

from hfbench.scenarios.envs.driving_registration import register_driving_envs
from hfbench.scenarios.envs.highway_tracks import register_highway_envs

register_driving_envs()
register_highway_envs()
