"""highway-env's own top-down view at the size of the ``latent`` mode's frames (64 × 64).

The ``latent`` observation of a highway-env scenario encodes what highway-env draws, not a
camera of the suite's: a second ``EnvViewer`` of the env, drawn offscreen at the frame size
(``HIGHWAY_LATENT_VIEW``: its scale and where the ego car sits), as highway-env's own
``GrayscaleObservation`` keeps a small viewer beside the one of ``render()``. The view is
north-up and follows the ego car; lanes are white lines on grey, cars coloured boxes.

highway-env switches a viewer off under ``SDL_VIDEODRIVER=dummy`` (it then draws nothing);
drawing on its offscreen surface needs no display, so the view switches it back on. Its
``close`` calls ``pygame.quit()`` for the whole process: the view never calls it, so that
other envs of the process (the batched trainer steps many) keep drawing.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hfbench.scenarios.envs.highway_tracks import HIGHWAY_LATENT_VIEW


def latent_view_config(height: int, width: int) -> dict[str, Any]:
    """The view's settings at a frame size [px] (what the encoder's metadata records)."""
    return {**HIGHWAY_LATENT_VIEW, "screen_width": int(width), "screen_height": int(height)}


class TopDownView:
    """highway-env's top-down view of an env, ``(height, width, 3)`` uint8 RGB per frame.

    Args:
        highway: The highway-env env (``HighwayDrivingEnv.highway``).
        height: Frame height [px].
        width: Frame width [px].
    """

    def __init__(self, highway: Any, height: int = 64, width: int = 64) -> None:
        from highway_env.envs.common.graphics import EnvViewer

        self.config = latent_view_config(height, width)
        viewer_config = {**highway.config, **self.config, "offscreen_rendering": True}
        self._viewer = EnvViewer(highway, config=viewer_config)
        self._viewer.enabled = True  # off under SDL_VIDEODRIVER=dummy: it draws offscreen

    def frame(self) -> np.ndarray:
        """The view of the env's current state, RGB (height, width, 3) uint8."""
        self._viewer.display()
        return np.ascontiguousarray(self._viewer.get_image(), dtype=np.uint8)

    def close(self) -> None:
        """Drop the viewer (without ``pygame.quit()``: other envs of the process draw on)."""
        self._viewer = None
