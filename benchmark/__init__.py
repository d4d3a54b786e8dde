"""hfbench: a benchmark of RL from expert feedback (discrete vs continuous, steer vs head).

Importing the package registers the Gymnasium ids ``hfbench/CurvyLoop-v2`` and friends.
"""

from hfbench.scenarios.envs.driving_registration import register_driving_envs

register_driving_envs()
