"""hfbench: a benchmark of RL from expert feedback (discrete vs continuous, steer vs head).

Importing the package registers the Gymnasium ids ``hfbench/CurvyLoop-v2`` and friends, and
highway-env's scenarios' ``hfbench/HighwayRacetrack-v0`` and ``hfbench/HighwayLaneKeeping-v0``.
"""

import os

# torch's OpenMP threads spin while they wait (libgomp's active policy), which on a loaded
# machine starves the thread they wait for (docs/trainers.md, "Under load"). Set before torch
# loads; a user's own setting wins.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

from hfbench.scenarios.envs.driving_registration import register_driving_envs
from hfbench.scenarios.envs.highway_tracks import register_highway_envs

register_driving_envs()
register_highway_envs()
