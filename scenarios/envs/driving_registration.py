"""Gymnasium ids of the driving scenarios: ``hfbench/CurvyLoop-v2`` and friends.

Each id's default kwargs hold the scenario name and the plain dict ``{"obs": "latent"}``:
the ids observe what ``hfbench run`` trains on by default, the paper's camera image through
the autoencoder (``DrivingConfig()`` itself, the plain ``DrivingEnv``, defaults to the cheap
``truth`` state, which needs no renderer or encoder). Override as highway-env and RL Zoo's
``--env-kwargs`` do, with a plain dict: ``gymnasium.make(id, config={"obs": "truth"})``;
its keys go over the id's defaults (``make_driving_env``), so a dict without ``obs``
still observes ``latent``. A ``DrivingConfig`` works too and is taken as it is. The kwargs
stay plain JSON, so ``EnvSpec.to_json`` / ``from_json`` (Minari keeps a dataset's env that
way) round-trips every id.

``spec.max_episode_steps`` is the scenario's step limit (its ``spec.toml``), so Gymnasium
adds its ``TimeLimit`` and tools that read the spec see the limit; the env truncates at the
same step itself (``DrivingConfig.max_steps``, default the scenario's), so both agree. A
config with a longer ``max_steps`` needs ``max_episode_steps=`` in ``gymnasium.make`` too,
as for any Gymnasium id. Bump the version (``-v3``) when
dynamics, reward or observation of a scenario change. v2: the default car is the
friction-limited single track (``DrivingConfig.vehicle = "dynamic"``; its throttle action
spans [-1, 1]) and the reward follows the direction the car moves in; v1 drove the
kinematic bicycle (``vehicle="kinematic"`` still does). v1: the reward pays the speed
along the road, wrong-way driving or a stall ends the episode (v0 paid the speed alone),
and the default observation is ``latent`` (v0: ``truth``).
"""

from __future__ import annotations

import tomllib
from typing import Any

import gymnasium as gym

from hfbench.scenarios.sumo.network import CATALOGUE_DIR

DRIVING_ENV_IDS = {
    "curvy_loop": "hfbench/CurvyLoop-v2",
    "s_bends": "hfbench/SBends-v2",
    "hairpin": "hfbench/Hairpin-v2",
    "highway_traffic": "hfbench/HighwayTraffic-v2",
    "urban_grid": "hfbench/UrbanGrid-v2",
}
DEFAULT_OBSERVATION = "latent"  # as `hfbench run` (the catalogue's first observation mode)
DEFAULT_CONFIG: dict[str, Any] = {"obs": DEFAULT_OBSERVATION}  # each id's config kwargs
ENTRY_POINT = "hfbench.scenarios.envs.driving_registration:make_driving_env"


def make_driving_env(
    spec: Any = "curvy_loop", config: Any = None, render_mode: str | None = None
) -> gym.Env:
    """The ids' entry point: a ``DrivingEnv`` whose dict config goes over ``DEFAULT_CONFIG``.

    Args:
        spec: A catalogue scenario name or a ``DrivingSpec``.
        config: A dict of ``DrivingConfig`` fields (merged over the id's defaults), a
            ``DrivingConfig`` (as it is), or None (the id's defaults).
        render_mode: As ``DrivingEnv``'s.

    Raises:
        ValueError: A key that is not a ``DrivingConfig`` field, or a bad value.
    """
    from hfbench.scenarios.envs.driving_env import DrivingEnv

    if config is None or isinstance(config, dict):
        config = {**DEFAULT_CONFIG, **(config or {})}
    return DrivingEnv(spec=spec, config=config, render_mode=render_mode)


def step_limit(name: str) -> int:
    """A catalogue scenario's episode step limit [steps], read from its ``spec.toml``
    alone (registration imports nothing heavier)."""
    return int(tomllib.loads((CATALOGUE_DIR / name / "spec.toml").read_text())["max_steps"])


def register_driving_envs() -> list[str]:
    """Register every driving scenario with Gymnasium (idempotent); returns the ids."""
    for name, env_id in DRIVING_ENV_IDS.items():
        if env_id in gym.registry:
            continue
        gym.register(
            id=env_id,
            entry_point=ENTRY_POINT,
            max_episode_steps=step_limit(name),
            kwargs={"spec": name, "config": dict(DEFAULT_CONFIG)},
        )
    return list(DRIVING_ENV_IDS.values())
