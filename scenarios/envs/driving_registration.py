"""Gymnasium ids of the driving scenarios: ``hfbench/CurvyLoop-v1`` and friends.

Each id's default kwargs hold the scenario name and ``DrivingConfig(obs="latent")``: the
ids observe what ``hfbench run`` trains on by default, the paper's camera image through the
autoencoder (``DrivingConfig()`` itself, the plain ``DrivingEnv``, defaults to the cheap
``truth`` state, which needs no renderer or encoder). Override with
``gymnasium.make(id, config=DrivingConfig(...))``. Bump the version (``-v2``) when
dynamics, reward or observation of a scenario change. v1: the reward pays the speed along
the road, wrong-way driving or a stall ends the episode (v0 paid the speed alone), and the
default observation is ``latent`` (v0: ``truth``).
"""

from __future__ import annotations

import gymnasium as gym

from hfbench.scenarios.envs.driving_env import DrivingConfig

DRIVING_ENV_IDS = {
    "curvy_loop": "hfbench/CurvyLoop-v1",
    "s_bends": "hfbench/SBends-v1",
    "hairpin": "hfbench/Hairpin-v1",
    "highway_traffic": "hfbench/HighwayTraffic-v1",
    "urban_grid": "hfbench/UrbanGrid-v1",
}
DEFAULT_OBSERVATION = "latent"  # as `hfbench run` (the catalogue's first observation mode)
ENTRY_POINT = "hfbench.scenarios.envs.driving_env:DrivingEnv"


def register_driving_envs() -> list[str]:
    """Register every driving scenario with Gymnasium (idempotent); returns the ids."""
    for name, env_id in DRIVING_ENV_IDS.items():
        if env_id in gym.registry:
            continue
        # Episode ends (step limit included) are the env's own: no TimeLimit wrapper.
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            kwargs={"spec": name, "config": DrivingConfig(obs=DEFAULT_OBSERVATION)},
        )
    return list(DRIVING_ENV_IDS.values())
