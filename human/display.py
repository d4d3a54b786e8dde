"""The session window: a heading-up view from above and behind the car, the car's camera
frame, and a HUD. Drawn with pygame onto a surface; ``frame()`` gives the pixels (replay
videos use it, and so it works under ``SDL_VIDEODRIVER=dummy``)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from hfbench.scenarios.road.centre_line import Road

if TYPE_CHECKING:
    import pygame

WIDTH, HEIGHT = 640, 400  # window [px]
VIEW = 400  # the view from above is VIEW x VIEW [px]
PIXELS_PER_METRE = 8.0
CAR_ROW = 0.72  # the car sits this far down the view, so the road ahead fills it
CAMERA_PX = 192  # the camera frame is drawn this large [px]
ROAD_GREY, EDGE_WHITE, GRASS = (90, 90, 90), (235, 235, 235), (56, 110, 56)
CAR_RED, OTHER_BLUE, HUD_BG = (220, 40, 40), (70, 120, 230), (20, 20, 28)


class SessionDisplay:
    """Draws one frame per step.

    Args:
        road: The route (its centre line and widths).
        camera: Also draw the car's front camera (pybullet TinyRenderer, as the
            ``camera`` observation sees it).
        window: Open a window (``pygame.display``); False draws off screen only.

    Raises:
        RuntimeError: pygame cannot open a display (the caller turns it into a user error).
    """

    def __init__(self, road: Road, camera: bool = True, window: bool = True) -> None:
        import pygame

        self.pg = pygame
        """The pygame module (callers poll its events)."""
        pygame.font.init()
        if window:
            pygame.display.init()
            try:
                self.surface = pygame.display.set_mode((WIDTH, HEIGHT))
            except pygame.error as error:
                raise RuntimeError(str(error)) from None
            pygame.display.set_caption("hfbench human session")
        else:
            self.surface = pygame.Surface((WIDTH, HEIGHT))
        self.window = window
        self.font = pygame.font.Font(None, 22)
        self.road = road
        pts = np.asarray(road.points, dtype=np.float64)
        tangent = np.gradient(pts, axis=0)
        tangent /= np.maximum(np.linalg.norm(tangent, axis=1, keepdims=True), 1e-9)
        normal = np.stack([-tangent[:, 1], tangent[:, 0]], axis=1)  # left of the direction
        self._centre = pts
        self._left = pts + normal * road.left_width
        self._right = pts - normal * road.right_width
        self._camera = None
        if camera:
            from hfbench.scenarios.render.camera import RoadRenderer

            self._camera = RoadRenderer(road)

    def _to_screen(self, points: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
        # Rotate so the car's heading points up the screen, then scale and place.
        c, s = math.cos(heading), math.sin(heading)
        d = points - (x, y)
        forward = d[:, 0] * c + d[:, 1] * s
        left = -d[:, 0] * s + d[:, 1] * c
        u = VIEW / 2 - left * PIXELS_PER_METRE
        v = VIEW * CAR_ROW - forward * PIXELS_PER_METRE
        return np.stack([u, v], axis=1)

    def draw(
        self,
        x: float,
        y: float,
        heading: float,
        vehicles: np.ndarray,
        lines: Sequence[str],
    ) -> None:
        """Draw the car at a pose [m, m, rad], the other vehicles ((n, >=3): x, y, heading)
        and the HUD's lines, then show the frame."""
        pg = self.pg
        surf = self.surface
        surf.fill(HUD_BG)
        view = surf.subsurface((0, 0, VIEW, VIEW))
        view.fill(GRASS)
        near = np.hypot(self._centre[:, 0] - x, self._centre[:, 1] - y) < VIEW / PIXELS_PER_METRE
        if near.any():
            left = self._to_screen(self._left, x, y, heading)
            right = self._to_screen(self._right, x, y, heading)
            # One polygon per stretch of road near the car (a loop may bring two).
            edges = np.flatnonzero(np.diff(np.concatenate([[0], near.astype(np.int8), [0]])))
            for a, b in zip(edges[::2], edges[1::2], strict=True):
                if b - a < 2:
                    continue
                pg.draw.polygon(view, ROAD_GREY, np.vstack([left[a:b], right[a:b][::-1]]))
                pg.draw.lines(view, EDGE_WHITE, False, left[a:b], 2)
                pg.draw.lines(view, EDGE_WHITE, False, right[a:b], 2)
        for vx, vy, vh in np.asarray(vehicles, dtype=np.float64).reshape(-1, 4)[:, :3]:
            self._draw_car(view, vx, vy, vh, x, y, heading, OTHER_BLUE)
        self._draw_car(view, x, y, heading, x, y, heading, CAR_RED)
        column = VIEW + 24
        row = 16
        if self._camera is not None:
            image = self._camera.render(x, y, heading, vehicles)
            frame = pg.surfarray.make_surface(np.ascontiguousarray(image.transpose(1, 0, 2)))
            surf.blit(pg.transform.scale(frame, (CAMERA_PX, CAMERA_PX)), (column, row))
            row += CAMERA_PX + 12
        for line in lines:
            surf.blit(self.font.render(line, True, EDGE_WHITE), (column, row))
            row += 20
        if self.window:
            pg.display.flip()

    def _draw_car(
        self,
        view: pygame.Surface,
        cx: float,
        cy: float,
        ch: float,
        x: float,
        y: float,
        heading: float,
        colour: tuple[int, int, int],
    ) -> None:
        """A car at ``(cx, cy)`` [m] heading ``ch`` [rad], seen from the car at ``(x, y)``."""
        length, width = 4.5, 1.8
        c, s = math.cos(ch), math.sin(ch)
        corners = np.array(
            [
                [cx + c * length / 2 - s * width / 2, cy + s * length / 2 + c * width / 2],
                [cx + c * length / 2 + s * width / 2, cy + s * length / 2 - c * width / 2],
                [cx - c * length / 2 + s * width / 2, cy - s * length / 2 - c * width / 2],
                [cx - c * length / 2 - s * width / 2, cy - s * length / 2 + c * width / 2],
            ]
        )
        self.pg.draw.polygon(view, colour, self._to_screen(corners, x, y, heading).tolist())

    def frame(self) -> np.ndarray:
        """The last drawn frame, RGB (HEIGHT, WIDTH, 3) uint8."""
        return np.ascontiguousarray(self.pg.surfarray.array3d(self.surface).transpose(1, 0, 2))

    def close(self) -> None:
        """Release the camera renderer and the window."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None
        if self.window:
            self.pg.display.quit()
