"""Gymnasium entry point of the driving envs: makes every observation mode available first.

The ``camera`` mode lives in ``hfbench.scenarios.camera`` and ``latent`` in
``hfbench.encoders.latent``; each registers itself with the driving env when imported. The
scenarios package may not import encoders, so the registered entry point is this module.
"""

from __future__ import annotations

import importlib
from typing import Any

OBSERVATION_PLUGINS = ("hfbench.scenarios.camera", "hfbench.encoders.latent")


def load_observation_plugins() -> None:
    """Import the modules that register the ``camera`` and ``latent`` observation modes."""
    for name in OBSERVATION_PLUGINS:
        try:
            importlib.import_module(name)
        except ModuleNotFoundError as error:
            if error.name != name:
                raise


def make_env(**kwargs: Any) -> Any:
    """``DrivingEnv(**kwargs)`` with all observation modes registered."""
    from hfbench.scenarios.driving_env import DrivingEnv

    load_observation_plugins()
    return DrivingEnv(**kwargs)
