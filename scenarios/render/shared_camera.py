"""One pybullet scene per road and camera, shared by every env of a process that drives it.

A ``RoadRenderer`` holds its own pybullet client with the road's meshes (tens of MiB:
docs/design-notes.md, "Memory of a large batch"), so a batch of 50 latent runs would
build 50 identical scenes. Without background traffic a frame depends only on
the pose it is rendered from: the renderer's one other state, which road tiles are shown,
is recomputed from the pose on every frame (its ground layer is the same from every pose).
So envs of the same road and camera can render from one scene and get the same pixels as
from scenes of their own. With traffic each env
places its own vehicle boxes in its scene, so ``camera_for`` gives it a renderer of its own.

``camera_for`` hands out ``SharedCamera`` leases on a process-wide pool. The scene is
disconnected when its last lease closes.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass

import numpy as np

from hfbench.scenarios.render.camera import RoadRenderer
from hfbench.scenarios.render.camera_config import CameraConfig
from hfbench.scenarios.road.centre_line import Road

__all__ = ["SharedCamera", "camera_for", "shared_scenes"]


@dataclass
class _Scene:
    renderer: RoadRenderer
    leases: int


_SCENES: dict[tuple[str, CameraConfig], _Scene] = {}


def _road_key(road: Road) -> str:
    """A digest of everything the scene is built from: centre line, widths, closure."""
    digest = hashlib.sha256(np.ascontiguousarray(road.points, dtype=np.float64).tobytes())
    widths = (road.lane_width, road.left_width, road.right_width, road.closed)
    digest.update(repr(widths).encode())
    return digest.hexdigest()


class SharedCamera:
    """A lease on the process's scene of one road seen by one camera.

    It renders like ``RoadRenderer.render`` without vehicles; ``close`` gives the lease
    back (idempotent).

    Args:
        road: The route's geometry.
        config: The camera.
    """

    def __init__(self, road: Road, config: CameraConfig) -> None:
        self._key = (_road_key(road), config)
        scene = _SCENES.get(self._key)
        if scene is None:
            scene = _SCENES[self._key] = _Scene(RoadRenderer(road, config), 0)
        scene.leases += 1
        self._scene: _Scene | None = scene

    @property
    def backend(self) -> str:
        """The pybullet renderer in use (``RoadRenderer.backend``)."""
        if self._scene is None:
            raise RuntimeError("this camera lease is closed")
        return self._scene.renderer.backend

    def render(
        self, x: float, y: float, heading: float, vehicles: np.ndarray | None = None
    ) -> np.ndarray:
        """``RoadRenderer.render`` of the shared scene: RGB (height, width, 3) uint8.

        Raises:
            ValueError: ``vehicles`` holds vehicles (a shared scene has no vehicle boxes).
            RuntimeError: The lease is closed.
        """
        if vehicles is not None and len(vehicles):
            raise ValueError("a shared camera scene has no traffic; use RoadRenderer")
        if self._scene is None:
            raise RuntimeError("this camera lease is closed")
        return self._scene.renderer.render(x, y, heading)

    def close(self) -> None:
        """Give the lease back; the last one disconnects the scene."""
        scene, self._scene = self._scene, None
        if scene is None:
            return
        scene.leases -= 1
        if scene.leases == 0:
            scene.renderer.close()
            del _SCENES[self._key]


def camera_for(road: Road, config: CameraConfig, vehicles_max: int) -> RoadRenderer | SharedCamera:
    """The camera of one env: a shared scene without traffic, a scene of its own with it.

    Args:
        road: The route's geometry.
        config: The camera.
        vehicles_max: Background vehicles the env's frames may show (≥ 0).
    """
    if vehicles_max > 0:
        return RoadRenderer(road, config, vehicles_max=vehicles_max)
    return SharedCamera(road, config)


def shared_scenes() -> int:
    """How many shared scenes this process holds now (for tests and memory reports)."""
    return len(_SCENES)
