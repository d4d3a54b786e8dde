"""What a person watches: a car-centred top-down chase view of a driving env.

``DrivingEnv.render()`` draws its frames here. The view follows the ego car, turned so
that the car always drives up the frame: the SUMO network's lanes in grey, the route's
road (asphalt, edge lines, dashed lane dividers), the route ahead as a yellow line, the
background traffic as red boxes and the ego car as a blue one, a line of text (time,
speed, lateral offset, laps) and, in the ``camera`` and ``latent`` modes, an inset of
the front camera frame the policy sees.

Why a 2-D drawing with OpenCV rather than a second pybullet camera behind the car: the
pybullet TinyRenderer's cost grows with the pixel count (a large frame costs many times
this drawing: docs/design-notes.md, "Environments and rendering"); the drawing is a few
filled polygons and polylines, needs no display or GPU, and shows
what a reader of a lane-keeping video wants to see (where the car is in its lane, the
road and traffic ahead) without perspective hiding it. The inset comes from a
``RoadRenderer`` of the env's own ``CameraConfig`` (its own pybullet client, built on the
first frame), so it is pixel for pixel the frame the policy's camera renders at that pose.

``ChaseWindow`` shows frames in a pygame window (``render_mode="human"``); with
``SDL_VIDEODRIVER=dummy`` it runs without a display.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import cv2
import numpy as np

if TYPE_CHECKING:
    import pygame

    from hfbench.scenarios.envs.driving_env import DrivingEnv, DrivingState
    from hfbench.scenarios.render.camera import RoadRenderer

VIEW_WIDTH = 480  # [px] 3:2 and a multiple of 16 (H.264 macroblocks)
VIEW_HEIGHT = 320  # [px]
PIXELS_PER_METRE = 6.0  # [px/m] 40 m of road (4 s at 10 m/s) ahead of the car in view
CAR_ANCHOR = (0.5, 0.75)  # where the ego car sits: fractions of width and height
SAMPLE_STEP = 1.0  # [m] spacing of the drawn road's vertices
ROUTE_AHEAD = 40.0  # [m] length of the highlighted route ahead of the car
DASH_LENGTH = 3.0  # [m] as the camera's markings
DASH_GAP = 3.0  # [m]
INSET_SCALE = 2  # the camera frame's pixels are drawn 2 × 2 (64 px → 128 px)
INSET_MARGIN = 6  # [px]
VEHICLE_SIZE = (4.5, 1.8)  # [m] length, width of a background vehicle (as the camera's)

# RGB colours.
GRASS = (92, 158, 66)  # the camera's ground colour
NETWORK = (120, 120, 124)  # lanes of the network off the route
ASPHALT = (56, 56, 61)  # the camera's road colour
MARKING = (242, 242, 242)
ROUTE = (255, 205, 40)
EGO = (40, 110, 230)
EGO_FRONT = (200, 225, 255)
TRAFFIC = (217, 38, 26)  # the camera's vehicle colour
TEXT = (255, 255, 255)

_SHIFT = 2  # sub-pixel bits of OpenCV's drawing (coordinates × 4)


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[start, stop)`` index ranges where ``mask`` (n,) is true."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[0::2].tolist(), edges[1::2].tolist(), strict=True))


class ChaseView:
    """Draws chase-view frames of one env (its road, network, traffic and camera).

    Args:
        env: The env to draw; read through ``privileged_state()`` and its config.
        size: Frame ``(width, height)`` [px], each ≥ 64.
        pixels_per_metre: Scale of the drawing [px/m], > 0.
    """

    def __init__(
        self,
        env: DrivingEnv,
        size: tuple[int, int] = (VIEW_WIDTH, VIEW_HEIGHT),
        pixels_per_metre: float = PIXELS_PER_METRE,
    ) -> None:
        if min(size) < 64 or pixels_per_metre <= 0.0:
            raise ValueError(f"chase view needs >= 64 px and a positive scale, got {size}")
        self.env = env
        self.width, self.height = int(size[0]), int(size[1])
        self.scale = float(pixels_per_metre)
        self._anchor = (CAR_ANCHOR[0] * self.width, CAR_ANCHOR[1] * self.height)
        # Distance from the car beyond which nothing can be in the frame [m].
        self._reach = math.hypot(self.width, self.height) / self.scale
        self._build_road()
        self._build_network()
        self._camera: RoadRenderer | None = None

    # ------------------------------------------------------------------ geometry

    def _build_road(self) -> None:
        from hfbench.scenarios.render.camera import _dividers

        road = self.env.road
        n = max(2, math.ceil(road.length / SAMPLE_STEP) + 1)
        s = np.linspace(0.0, road.length, n)
        pts = np.asarray(road.point_at(s))
        h = np.asarray(road.heading_at(s))
        normal = np.stack([-np.sin(h), np.cos(h)], axis=-1)
        self._n = n
        self._centre = pts
        lines = [pts + road.left_width * normal, pts - road.right_width * normal]
        lines += [pts + lat * normal for lat in _dividers(road)]
        # One array of every road vertex, transformed once per frame: left edge, right
        # edge, then each divider, n rows each.
        self._road_points = np.concatenate(lines)
        self._dash_on = (s % (DASH_LENGTH + DASH_GAP)) < DASH_LENGTH

    def _build_network(self) -> None:
        """Every lane of the SUMO network as a polygon (the route's road is drawn over)."""
        from hfbench.scenarios.road.centre_line import read_net

        polygons, centres, radii = [], [], []
        net = read_net(self.env.scenario.net_file())
        for edge in net.getEdges(withInternal=True):
            for lane in edge.getLanes():
                shape = np.asarray(lane.getShape(), dtype=float)[:, :2]
                if len(shape) < 2:
                    continue
                d = np.diff(shape, axis=0)
                seg = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
                tangent = np.vstack([seg[:1], seg[:-1] + seg[1:], seg[-1:]])
                tangent /= np.maximum(np.hypot(tangent[:, 0], tangent[:, 1]), 1e-9)[:, None]
                offset = 0.5 * lane.getWidth() * np.stack([-tangent[:, 1], tangent[:, 0]], -1)
                polygons.append(np.vstack([shape + offset, (shape - offset)[::-1]]))
                centre = 0.5 * (shape.min(axis=0) + shape.max(axis=0))
                centres.append(centre)
                radii.append(float(np.max(np.hypot(*(shape - centre).T))))
        sizes = [len(q) for q in polygons]
        self._lane_bounds = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
        self._lane_points = np.concatenate(polygons) if polygons else np.zeros((0, 2))
        self._lane_centre = np.asarray(centres).reshape(-1, 2)
        self._lane_radius = np.asarray(radii)

    def _to_pixels(self, pts: np.ndarray, x: float, y: float, heading: float) -> np.ndarray:
        """World points (n, 2) [m] → pixel coordinates (n, 2), scaled by ``2**_SHIFT``."""
        # Rotate by pi/2 - heading: the car's heading points up the frame (-y in pixels).
        c, s = math.cos(math.pi / 2 - heading), math.sin(math.pi / 2 - heading)
        dx, dy = pts[:, 0] - x, pts[:, 1] - y
        out = np.empty((len(pts), 2), dtype=np.int32)
        k = self.scale * (1 << _SHIFT)
        out[:, 0] = np.round(self._anchor[0] * (1 << _SHIFT) + k * (c * dx - s * dy))
        out[:, 1] = np.round(self._anchor[1] * (1 << _SHIFT) - k * (s * dx + c * dy))
        return out

    # ------------------------------------------------------------------ drawing

    def _box(
        self,
        img: np.ndarray,
        cx: float,
        cy: float,
        h: float,
        size: tuple[float, float],
        pose: tuple[float, float, float],
        colour: tuple[int, int, int],
    ) -> None:
        half_l, half_w = 0.5 * size[0], 0.5 * size[1]
        ch, sh = math.cos(h), math.sin(h)
        corners = np.array(
            [
                [cx + ch * a - sh * b, cy + sh * a + ch * b]
                for a, b in (
                    (half_l, half_w),
                    (half_l, -half_w),
                    (-half_l, -half_w),
                    (-half_l, half_w),
                )
            ]
        )
        cv2.fillPoly(img, [self._to_pixels(corners, *pose)], colour, cv2.LINE_AA, _SHIFT)

    def _draw_road(self, img: np.ndarray, pose: tuple[float, float, float]) -> None:
        x, y, _ = pose
        near = np.hypot(self._centre[:, 0] - x, self._centre[:, 1] - y) < self._reach
        runs = [(a, b) for a, b in _runs(near) if b - a >= 2]
        if not runs:
            return
        n = self._n
        px = self._to_pixels(self._road_points, *pose)
        left, right = px[:n], px[n : 2 * n]
        # The road surface as strips between its edges (simple polygons: no curve of a
        # route is tighter than the road's half width).
        strips = [np.vstack([left[a:b], right[a:b][::-1]]) for a, b in runs]
        cv2.fillPoly(img, strips, ASPHALT, cv2.LINE_AA, _SHIFT)
        edges = [left[a:b] for a, b in runs] + [right[a:b] for a, b in runs]
        dashes = _runs(near & self._dash_on)
        for k in range(2, len(self._road_points) // n):
            divider = px[k * n : (k + 1) * n]
            edges += [divider[a:b] for a, b in dashes if b - a >= 2]
        cv2.polylines(img, edges, False, MARKING, 1, cv2.LINE_AA, _SHIFT)

    def _draw_network(self, img: np.ndarray, pose: tuple[float, float, float]) -> None:
        if not len(self._lane_radius):
            return
        d = np.hypot(*(self._lane_centre - pose[:2]).T)
        visible = np.flatnonzero(d < self._reach + self._lane_radius).tolist()
        if not visible:
            return
        px = self._to_pixels(self._lane_points, *pose)
        bounds = self._lane_bounds
        polygons = [px[bounds[k] : bounds[k + 1]] for k in visible]
        cv2.fillPoly(img, polygons, NETWORK, cv2.LINE_AA, _SHIFT)

    def draw(self, elapsed: float = 0.0, laps: int = 0, camera: bool = True) -> np.ndarray:
        """The chase view of the env's current state.

        Args:
            elapsed: Time since the episode started [s], for the text line.
            laps: Laps completed so far, for the text line (closed routes).
            camera: Add the inset of the policy's camera frame (``camera`` and ``latent``
                observation modes only; ignored in ``truth``).

        Returns:
            RGB image (height, width, 3) uint8.
        """
        env = self.env
        state = env.privileged_state()
        pose = (state.x, state.y, state.heading)
        img = np.empty((self.height, self.width, 3), dtype=np.uint8)
        img[:] = GRASS

        self._draw_network(img, pose)
        self._draw_road(img, pose)

        road = env.road
        ahead = state.s + np.arange(0.0, ROUTE_AHEAD + SAMPLE_STEP, SAMPLE_STEP)
        ahead = np.asarray(road.wrap_s(ahead)) if road.closed else ahead[ahead <= road.length]
        if len(ahead) >= 2:
            route = self._to_pixels(np.asarray(road.point_at(ahead)), *pose)
            cv2.polylines(img, [route], False, ROUTE, 2, cv2.LINE_AA, _SHIFT)

        for vx, vy, vh in state.vehicles[:, :3].tolist():
            if math.hypot(vx - state.x, vy - state.y) < self._reach:
                self._box(img, vx, vy, vh, VEHICLE_SIZE, pose, TRAFFIC)
        car = env.car
        self._box(img, state.x, state.y, state.heading, (car.length, car.width), pose, EGO)
        nose = 0.35 * car.length
        self._box(
            img,
            state.x + nose * math.cos(state.heading),
            state.y + nose * math.sin(state.heading),
            state.heading,
            (0.3 * car.length, 0.8 * car.width),
            pose,
            EGO_FRONT,
        )

        where = f"laps {laps}/{env.config.laps}" if road.closed else f"s {state.s:5.0f} m"
        text = f"t {elapsed:6.1f} s  v {state.speed:4.1f} m/s  lat {state.lateral:+5.2f} m  {where}"
        put_text(img, text, (8, 18))
        if camera and env.config.obs in ("camera", "latent"):
            self._inset(img, state)
        return img

    def _inset(self, img: np.ndarray, state: DrivingState) -> None:
        if self._camera is None:
            from hfbench.scenarios.render.camera import RoadRenderer

            self._camera = RoadRenderer(
                self.env.road, self.env.config.camera, vehicles_max=self.env.scenario.vehicles
            )
        frame = self._camera.render(state.x, state.y, state.heading, state.vehicles)
        big = np.repeat(np.repeat(frame, INSET_SCALE, axis=0), INSET_SCALE, axis=1)
        h, w = big.shape[:2]
        top, left = INSET_MARGIN + 24, self.width - w - INSET_MARGIN
        if left < 0 or top + h > self.height:
            return  # a frame too small for the inset shows none
        img[top - 1 : top + h + 1, left - 1 : left + w + 1] = MARKING
        img[top : top + h, left : left + w] = big
        put_text(img, "policy camera", (left, top - 6), scale=0.4)

    def close(self) -> None:
        """Free the inset's pybullet client (idempotent)."""
        if self._camera is not None:
            self._camera.close()
            self._camera = None


def put_text(img: np.ndarray, text: str, origin: tuple[int, int], scale: float = 0.45) -> None:
    """White text on a dark band, baseline at ``origin`` (x, y) [px], in place."""
    font = cv2.FONT_HERSHEY_SIMPLEX
    (w, h), base = cv2.getTextSize(text, font, scale, 1)
    x, y = origin
    band = img[max(0, y - h - 3) : y + base + 1, max(0, x - 3) : x + w + 3]
    band[:] = (band * 0.4).astype(np.uint8)  # darken what lies behind: legible anywhere
    cv2.putText(img, text, (x, y), font, scale, TEXT, 1, cv2.LINE_AA)


def draw_steering(img: np.ndarray, steers: dict[str, float], colours: dict[str, tuple]) -> None:
    """Steering gauges at the bottom of a frame, in place: one bar per source.

    Args:
        img: RGB frame (height, width, 3) uint8, at least 160 px wide.
        steers: Steering command per label, in [-1, 1] (positive = left).
        colours: RGB colour per label.
    """
    h, w = img.shape[:2]
    half = min(120, w // 2 - 40)
    cx = w // 2
    for row, (label, value) in enumerate(steers.items()):
        y = h - 14 - 16 * (len(steers) - 1 - row)
        cv2.rectangle(img, (cx - half, y - 5), (cx + half, y + 5), (30, 30, 30), -1)
        cv2.line(img, (cx, y - 7), (cx, y + 7), MARKING, 1)
        # Positive steer turns left: the bar grows to the left of the centre.
        end = cx - round(half * max(-1.0, min(1.0, float(value))))
        cv2.rectangle(img, (min(cx, end), y - 4), (max(cx, end), y + 4), colours[label], -1)
        put_text(img, f"{label} {value:+.2f}", (cx + half + 6, y + 4), scale=0.4)


class ChaseWindow:
    """A pygame window showing frames at the env's frame rate (``render_mode="human"``).

    Args:
        title: Window caption.
        fps: Frames per second the window paces itself to [1/s], > 0.
    """

    def __init__(self, title: str, fps: float) -> None:
        import os

        os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
        import pygame

        self._pygame = pygame
        self.fps = float(fps)
        self.title = title
        self._screen: pygame.Surface | None = None
        self._clock = pygame.time.Clock()

    def show(self, frame: np.ndarray) -> None:
        """Display an RGB frame (height, width, 3) uint8 and pace to ``fps``."""
        pygame = self._pygame
        if self._screen is None:
            pygame.display.init()
            pygame.display.set_caption(self.title)
            self._screen = pygame.display.set_mode((frame.shape[1], frame.shape[0]))
        pygame.event.pump()  # keep the window responsive
        surface = pygame.surfarray.make_surface(np.ascontiguousarray(frame.swapaxes(0, 1)))
        self._screen.blit(surface, (0, 0))
        pygame.display.flip()
        self._clock.tick(self.fps)

    def close(self) -> None:
        """Close the window (idempotent)."""
        if self._screen is not None:
            self._pygame.display.quit()
            self._screen = None
