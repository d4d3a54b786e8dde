"""The ego car's front camera: a pybullet scene of the route, rendered off-screen.

The scene is built once per road: the road surface as triangle-mesh ribbons (sampled per
``CHUNK_LENGTH`` of road), lane markings as ribbons just above it (solid edges, a
dashed centre line on one-lane roads or dashed lane dividers on wider ones), a ground
box of a contrasting colour, and ``vehicles_max`` boxes for the background traffic,
moved every frame with ``resetBasePositionAndOrientation`` (parked under the ground when
unused). Markings are ``MARKING_WIDTH`` wide: docs/design-notes.md, "Environments and rendering" —
markings narrower than a pixel vanish at 64 px.

A frame draws only what the camera can see (docs/design-notes.md, "Rendering only what the
camera sees"): the road's triangles are split, unchanged, into bodies of about
``TILE_LENGTH`` whose bounding spheres are tested against the view frustum every frame,
and the ground, which looks the same from every pose, is rendered once and laid under
each frame where nothing nearer was drawn. ``RoadRenderer(..., full_scene=True)`` draws
every body every frame: the reference the culled frames equal pixel for pixel.

Each ``RoadRenderer`` holds its own pybullet DIRECT client. On a machine with an NVIDIA
device and pybullet's ``eglRenderer`` plugin, frames come from the EGL (hardware
OpenGL) renderer, else from the CPU TinyRenderer; one log line on the ``hfbench``
logger says which. The two rasterisers differ in the last bits of some pixels, so an
encoder trained on one may see slightly different images from the other; pin
``CameraConfig.renderer = "tiny"`` where results must match across machines.

``CameraObservation`` is the ``camera`` observation mode (``observations.OBSERVATION_TYPES``):
a uint8 image ``(height, width, 3)`` of ``DrivingConfig.camera``.

Replay memory: SB3's ``ReplayBuffer`` stores ``obs`` and ``next_obs`` as arrays of the
observation's dtype, so a 64 × 64 × 3 uint8 frame costs 2 × 12,288 B = 24.6 kB per
transition (``optimize_memory_usage=True`` halves it): SB3's default 1,000,000 transitions
would be 24.6 GB. ``replay_bytes`` computes it; ``CAMERA_BUFFER_CAP`` is the capacity
recommended for the camera mode (1.2 GB). The latent mode (32 float32) needs 256 B per
transition, 256 MB at 1,000,000, and needs no cap.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import shutil
from itertools import pairwise
from typing import TYPE_CHECKING

import cv2
import gymnasium as gym
import numpy as np

from hfbench.scenarios.render.camera_config import CameraConfig
from hfbench.scenarios.render.native_output import native_output_silenced
from hfbench.scenarios.road.centre_line import Road

with native_output_silenced():  # pybullet prints its build banner from C at import
    import pybullet as p

if TYPE_CHECKING:
    from hfbench.scenarios.envs.driving_env import DrivingEnv

__all__ = [
    "CAMERA_BUFFER_CAP",
    "CameraConfig",
    "CameraObservation",
    "RoadRenderer",
    "renderer_backend",
    "replay_bytes",
]

logger = logging.getLogger("hfbench")

ROAD_RGBA = (0.22, 0.22, 0.24, 1.0)  # dark asphalt
GROUND_RGBA = (0.36, 0.62, 0.26, 1.0)  # grass green: contrasts with the road in every channel
MARKING_RGBA = (0.95, 0.95, 0.95, 1.0)
VEHICLE_RGBA = (0.85, 0.15, 0.10, 1.0)
MARKING_WIDTH = 0.4  # [m] ≈ 2 px at 10 m with the default 70° fov over 64 px
DASH_LENGTH = 3.0  # [m] dash of the centre line / lane dividers
DASH_GAP = 3.0  # [m] gap between dashes
SAMPLE_STEP_MIN = 0.5  # [m] ribbon vertex spacing in the tightest curves
SAMPLE_STEP_MAX = 10.0  # [m] ribbon vertex spacing on straights
CHORD_TOLERANCE = 0.02  # [m] largest gap between a ribbon edge and the true curve
CHUNK_LENGTH = 40.0  # [m] road sampled at once (its ends are ribbon vertices)
TILE_LENGTH = 10.0  # [m] about this much road per culled body, split at ribbon vertices
CULL_MARGIN = 0.5  # [m] added to a body's bounding radius in the frustum test
LIGHT_DIRECTION = (0.0, 0.0, 1.0)  # light from straight above: flat road shows its albedo
LIGHT_AMBIENT = 0.6  # TinyRenderer lighting: vertical box faces get 60 % of their albedo
LIGHT_DIFFUSE = 0.4
MARKING_LIFT = 0.02  # [m] markings above the road surface (no z-fighting)
GROUND_DROP = 0.02  # [m] ground top below the road surface
GROUND_MARGIN = 300.0  # [m] ground extends this far beyond the road's bounding box
VEHICLE_SIZE = (4.5, 1.8, 1.5)  # [m] length, width, height of a background vehicle box
PARKED_Z = -50.0  # [m] unused vehicle boxes wait under the ground
NEAR = 0.1  # [m] near clipping distance

CAMERA_BUFFER_CAP = 50_000  # [transitions] ≈ 1.2 GB of 64 × 64 × 3 frames (obs + next_obs)

_LOGGED: set[str] = set()


def replay_bytes(
    observation_space: gym.spaces.Box,
    action_space: gym.spaces.Box,
    transitions: int,
    optimize_memory_usage: bool = False,
) -> int:
    """Bytes of an SB3 ``ReplayBuffer`` (one env) holding ``transitions`` [B].

    Observations are stored in their own dtype (twice unless ``optimize_memory_usage``),
    actions in theirs, rewards and dones as float32 and timeouts as float32 too.

    Args:
        observation_space: The env's observation space.
        action_space: The env's action space.
        transitions: Buffer capacity [transitions].
        optimize_memory_usage: SB3's option that keeps ``obs`` only.
    """
    obs = int(np.prod(observation_space.shape)) * observation_space.dtype.itemsize
    act = int(np.prod(action_space.shape)) * action_space.dtype.itemsize
    per = obs * (1 if optimize_memory_usage else 2) + act + 3 * 4
    return per * transitions


def _nvidia_present() -> bool:
    return os.path.exists("/dev/nvidia0") or shutil.which("nvidia-smi") is not None


def _try_egl(client: int) -> bool:
    """Load the EGL renderer plugin into ``client`` if an NVIDIA device exists."""
    if not _nvidia_present():
        return False
    spec = importlib.util.find_spec("eglRenderer")  # same as pkgutil.get_loader, not deprecated
    if spec is None or spec.origin is None:
        return False
    return p.loadPlugin(spec.origin, "_eglRendererPlugin", physicsClientId=client) >= 0


def renderer_backend(client: int, choice: str) -> tuple[int, str]:
    """Pick pybullet's renderer for a client: ``(renderer flag, name)``.

    Args:
        client: pybullet client id.
        choice: ``"auto"`` (EGL where possible, else TinyRenderer), ``"tiny"`` or ``"egl"``.

    Raises:
        ValueError: Unknown ``choice``, or ``"egl"`` where the plugin cannot load.
    """
    if choice not in ("auto", "tiny", "egl"):
        raise ValueError(f"camera renderer must be auto, tiny or egl, got {choice!r}")
    if choice != "tiny" and _try_egl(client):
        flag, name = p.ER_BULLET_HARDWARE_OPENGL, "EGL hardware OpenGL"
    elif choice == "egl":
        raise ValueError("camera renderer 'egl' requested but the EGL plugin did not load")
    else:
        flag, name = p.ER_TINY_RENDERER, "TinyRenderer (CPU)"
    if name not in _LOGGED:
        _LOGGED.add(name)
        logger.info("camera: pybullet %s renderer", name)
    return flag, name


def _ribbon(
    road: Road, s: np.ndarray, lat_lo: float, lat_hi: float, z: float
) -> tuple[np.ndarray, list[int]]:
    """A quad strip between lateral offsets along arc lengths ``s`` (m,).

    Returns:
        Vertices (2m, 3) [m] (hi side, lo side, alternating) and triangle indices (upward
        facing, 6 (m - 1)).
    """
    pts = road.point_at(s)
    h = np.asarray(road.heading_at(s))
    normal = np.stack([-np.sin(h), np.cos(h)], axis=-1)
    verts = np.empty((2 * len(s), 3))
    verts[0::2, :2] = pts + lat_hi * normal
    verts[1::2, :2] = pts + lat_lo * normal
    verts[:, 2] = z
    return verts, _strip(len(s))


def _strip(pairs: int) -> list[int]:
    """Triangle indices of a quad strip of ``pairs`` vertex pairs (as ``_ribbon`` orders them)."""
    idx: list[int] = []
    for k in range(pairs - 1):
        i = 2 * k
        idx += [i, i + 1, i + 2, i + 1, i + 3, i + 2]
    return idx


def _slice(ribbon: tuple[np.ndarray, list[int]], i0: int, i1: int) -> tuple[np.ndarray, list[int]]:
    """The part of a ribbon between its vertex pairs ``i0`` and ``i1``: the same vertices
    and the same triangles, each with its vertices in the same order."""
    verts, _ = ribbon
    return verts[2 * i0 : 2 * i1 + 2], _strip(i1 - i0 + 1)


def _merge(parts: list[tuple[np.ndarray, list[int]]]) -> tuple[np.ndarray, list[int]]:
    """Meshes joined into one: vertices stacked, indices shifted."""
    verts, idx, base = [], [], 0
    for v, i in parts:
        verts.append(v)
        idx += [base + k for k in i]
        base += len(v)
    return np.concatenate(verts), idx


def _chunk_ribbons(
    road: Road, c: int
) -> tuple[
    np.ndarray,
    tuple[np.ndarray, list[int]],
    list[tuple[np.ndarray, list[int]]],
    list[tuple[float, tuple[np.ndarray, list[int]]]],
]:
    """Chunk ``c`` of the road (``CHUNK_LENGTH`` from ``c * CHUNK_LENGTH``).

    Returns:
        Its arc lengths [m] (the ribbons' vertex pairs), the surface, the two edge lines
        (sampled at the same arc lengths) and the dashes that begin in it (start [m], ribbon).
    """
    a, b = c * CHUNK_LENGTH, min((c + 1) * CHUNK_LENGTH, road.length)
    left, right, w = road.left_width, road.right_width, MARKING_WIDTH
    s = _samples(road, a, b)
    surface = _ribbon(road, s, -right, left, 0.0)
    edges = [
        _ribbon(road, s, -right, -right + w, MARKING_LIFT),
        _ribbon(road, s, left - w, left, MARKING_LIFT),
    ]
    period = DASH_LENGTH + DASH_GAP
    dashes = []
    for d0 in np.arange(math.ceil(a / period) * period, b, period):
        ds = _samples(road, d0, min(d0 + DASH_LENGTH, road.length))
        dashes += [
            (float(d0), _ribbon(road, ds, lat - 0.5 * w, lat + 0.5 * w, MARKING_LIFT))
            for lat in _dividers(road)
        ]
    return s, surface, edges, dashes


def _tile_cuts(s: np.ndarray) -> list[int]:
    """Indices into the arc lengths ``s`` that cut a chunk into tiles of about ``TILE_LENGTH``."""
    n = max(1, round((s[-1] - s[0]) / TILE_LENGTH))
    inner = np.searchsorted(s, s[0] + (s[-1] - s[0]) * np.arange(1, n) / n)
    return sorted({0, len(s) - 1, *inner.tolist()})


def _samples(road: Road, a: float, b: float) -> np.ndarray:
    """Arc lengths from ``a`` to ``b`` [m], both included, denser where the road bends.

    The spacing keeps the chord error of a curve of radius r below ``CHORD_TOLERANCE``
    (step = sqrt(8 r tol)); on a 2,000-triangle-per-km road TinyRenderer spends most of a
    64 px frame transforming triangles, so straights get few.
    """
    fine = np.linspace(a, b, max(2, math.ceil((b - a) / SAMPLE_STEP_MIN) + 1))
    k = np.abs(np.asarray(road.curvature_at(fine)))
    step = np.sqrt(8.0 * CHORD_TOLERANCE / np.maximum(k, 1e-9))
    step = np.clip(step, SAMPLE_STEP_MIN, SAMPLE_STEP_MAX)
    out, nxt = [a], a
    for s, h in zip(fine.tolist(), step.tolist(), strict=True):
        if s >= nxt + h:
            out.append(s)
            nxt = s
    if out[-1] < b:
        out.append(b)
    return np.asarray(out)


def _dividers(road: Road) -> list[float]:
    """Lateral offsets [m] of the dashed lines: lane dividers, or the centre of one lane."""
    total = road.left_width + road.right_width
    lanes = max(1, round(total / road.lane_width))
    if lanes == 1:
        return [0.5 * (road.left_width - road.right_width)]
    step = total / lanes
    return [-road.right_width + k * step for k in range(1, lanes)]


class RoadRenderer:
    """Renders the front camera's view of one road (and its background traffic).

    Args:
        road: The route's geometry; the scene is built from it once.
        config: The camera.
        vehicles_max: Boxes kept for background vehicles; more vehicles than this in a
            frame show the nearest ``vehicles_max``.
        full_scene: Draw every body in every frame (the ground included): the reference
            path, as slow as the scene is large. The default culls and lays the ground
            under the frame; its frames are the same pixels.
    """

    def __init__(
        self,
        road: Road,
        config: CameraConfig | None = None,
        vehicles_max: int = 0,
        full_scene: bool = False,
    ):
        self.config = config if config is not None else CameraConfig()
        self.road = road
        self.full_scene = full_scene
        with native_output_silenced():  # connect and the EGL plugin print from C too
            self.client = p.connect(p.DIRECT)
            self._renderer, self.backend = renderer_backend(self.client, self.config.renderer)
        cfg = self.config
        self._projection = p.computeProjectionMatrixFOV(
            cfg.fov, cfg.width / cfg.height, NEAR, cfg.far, physicsClientId=self.client
        )
        pitch = math.radians(cfg.pitch)
        self._cos_pitch, self._sin_pitch = math.cos(pitch), math.sin(pitch)
        half_v = math.radians(0.5 * cfg.fov)
        half_h = math.atan(math.tan(half_v) * cfg.width / cfg.height)
        # (cos, sin) of the half angles of the frustum's side planes, and the longest ray
        # [m] that ends within the far plane (depth ≤ far at the image's corner).
        self._frustum = (math.cos(half_h), math.sin(half_h), math.cos(half_v), math.sin(half_v))
        self._reach = cfg.far * math.sqrt(1.0 + math.tan(half_h) ** 2 + math.tan(half_v) ** 2)
        self._build_scene(road)
        self._vehicle_ids = [self._box(VEHICLE_SIZE, VEHICLE_RGBA) for _ in range(vehicles_max)]
        self._parked = [False] * vehicles_max
        self._park(0)

    # ------------------------------------------------------------------ scene

    def _mesh(self, verts: np.ndarray, idx: list[int], rgba: tuple) -> int:
        shape = p.createVisualShape(
            p.GEOM_MESH,
            vertices=verts.tolist(),
            indices=idx,
            normals=[[0.0, 0.0, 1.0]] * len(verts),  # flat ground; without them only ambient
            rgbaColor=list(rgba),
            physicsClientId=self.client,
        )
        return p.createMultiBody(
            baseMass=0, baseVisualShapeIndex=shape, physicsClientId=self.client
        )

    def _box(
        self,
        size: tuple[float, float, float],
        rgba: tuple[float, float, float, float],
        position: tuple[float, float, float] = (0.0, 0.0, PARKED_Z),
    ) -> int:
        shape = p.createVisualShape(
            p.GEOM_BOX,
            halfExtents=[0.5 * v for v in size],
            rgbaColor=list(rgba),
            physicsClientId=self.client,
        )
        return p.createMultiBody(
            baseMass=0,
            baseVisualShapeIndex=shape,
            basePosition=list(position),
            physicsClientId=self.client,
        )

    def _show(self, body: int, rgba: tuple, shown: bool) -> None:
        """Draw a body or skip it: TinyRenderer skips a model whose colour has alpha 0."""
        color = list(rgba) if shown else [*rgba[:3], 0.0]
        p.changeVisualShape(body, -1, rgbaColor=color, physicsClientId=self.client)

    def _build_scene(self, road: Road) -> None:
        lo, hi = road.points.min(axis=0), road.points.max(axis=0)
        extent_x, extent_y = (float(x) for x in hi - lo + 2 * GROUND_MARGIN)
        size = (extent_x, extent_y, 1.0)
        middle = 0.5 * (lo + hi)
        centre = (float(middle[0]), float(middle[1]), -GROUND_DROP - 0.5)
        self._ground = self._box(size, GROUND_RGBA, centre)
        # The ground fills every ray that ends within the far plane while the lens stays
        # this far inside its top face; there it looks the same from every pose.
        half = 0.5 * np.asarray(size[:2]) - self._reach - CULL_MARGIN
        self._ground_box = (middle - half, middle + half)
        self._ground_layer: tuple[np.ndarray, np.ndarray] | None = None
        self._ground_shown = True
        if not self.full_scene and self._renderer == p.ER_TINY_RENDERER and (half > 0).all():
            image, depth = self._shoot(float(middle[0]), float(middle[1]), 1.0, 0.0)
            self._ground_layer = (image.reshape(-1, 4).view(np.uint32).ravel(), depth.ravel())
            self._show(self._ground, GROUND_RGBA, False)
            self._ground_shown = False

        self._bodies: list[tuple[int, tuple]] = []  # (body, rgba) of each road body
        centres, radii = [], []
        for c in range(max(1, math.ceil(road.length / CHUNK_LENGTH))):
            s, surface, edges, dashes = _chunk_ribbons(road, c)
            if self.full_scene:  # one surface and one marking body per chunk, as built first
                marks = _merge([*edges, *(m for _, m in dashes)])
                pieces = [(surface, ROAD_RGBA), (marks, MARKING_RGBA)]
            else:  # tiles of the same triangles, markings first (they hide the surface)
                pieces = []
                cuts = _tile_cuts(s)
                for t, (i0, i1) in enumerate(pairwise(cuts)):
                    last = t == len(cuts) - 2
                    own = [m for d0, m in dashes if s[i0] <= d0 and (d0 < s[i1] or last)]
                    marks = _merge([*(_slice(e, i0, i1) for e in edges), *own])
                    pieces += [(marks, MARKING_RGBA), (_slice(surface, i0, i1), ROAD_RGBA)]
            for (v, i), rgba in pieces:
                self._bodies.append((self._mesh(v, i, rgba), rgba))
                pts = v[:, :2]
                centre = 0.5 * (pts.min(axis=0) + pts.max(axis=0))
                centres.append(centre)
                radii.append(float(np.max(np.hypot(*(pts - centre).T))))
        self._centre = np.asarray(centres)
        # Bounding spheres about the road plane: markings lie MARKING_LIFT above it.
        self._radius = np.asarray(radii) + MARKING_LIFT + CULL_MARGIN
        self._shown = np.ones(len(self._bodies), dtype=bool)

    def _cull(self, ex: float, ey: float, ch: float, sh: float) -> None:
        """Skip the road bodies whose bounding sphere lies outside the view frustum.

        Outside one of its planes (behind the lens, beyond the far plane, beside or
        above or below the view) a body's triangles cover no pixel, so skipping them
        changes nothing; in view, the triangles are the same ones, so the pixels are too.
        """
        rx, ry = self._centre[:, 0] - ex, self._centre[:, 1] - ey
        ahead = rx * ch + ry * sh  # [m] horizontal, along the heading
        right = rx * sh - ry * ch
        cp, sp, dz = self._cos_pitch, self._sin_pitch, -self.config.elevation
        depth = ahead * cp + dz * sp  # along the optical axis
        up = dz * cp - ahead * sp  # along the image's up
        cos_h, sin_h, cos_v, sin_v = self._frustum
        r = self._radius
        show = (
            (depth > -r)
            & (depth < self.config.far + r)
            & (np.abs(right) * cos_h - depth * sin_h < r)
            & (np.abs(up) * cos_v - depth * sin_v < r)
        )
        for k in np.flatnonzero(show != self._shown).tolist():
            self._show(*self._bodies[k], bool(show[k]))
        self._shown = show

    @property
    def drawn(self) -> tuple[int, int]:
        """Road bodies the last frame drew, and all of them (the ground not counted)."""
        return int(self._shown.sum()), len(self._bodies)

    def _park(self, first: int) -> None:
        """Move vehicle boxes ``first..`` under the ground (once, not every frame)."""
        for k in range(first, len(self._vehicle_ids)):
            if not self._parked[k]:
                p.resetBasePositionAndOrientation(
                    self._vehicle_ids[k],
                    [0, 0, PARKED_Z],
                    [0, 0, 0, 1],
                    physicsClientId=self.client,
                )
                self._parked[k] = True

    def _place_vehicles(self, x: float, y: float, vehicles: np.ndarray) -> None:
        n_max = len(self._vehicle_ids)
        if len(vehicles) > n_max:
            d2 = (vehicles[:, 0] - x) ** 2 + (vehicles[:, 1] - y) ** 2
            vehicles = vehicles[np.argsort(d2, kind="stable")[:n_max]]
        z = 0.5 * VEHICLE_SIZE[2]
        for k, (vx, vy, vh) in enumerate(vehicles[:, :3].tolist()):
            p.resetBasePositionAndOrientation(
                self._vehicle_ids[k],
                [vx, vy, z],
                [0.0, 0.0, math.sin(0.5 * vh), math.cos(0.5 * vh)],
                physicsClientId=self.client,
            )
            self._parked[k] = False
        self._park(len(vehicles))

    # ------------------------------------------------------------------ frames

    def render(
        self, x: float, y: float, heading: float, vehicles: np.ndarray | None = None
    ) -> np.ndarray:
        """The camera image of the car at a pose.

        Args:
            x: Car centre x [m] (network frame).
            y: Car centre y [m].
            heading: Car heading [rad], counter-clockwise from +x.
            vehicles: Background vehicles (n, ≥3): centre x [m], y [m], heading [rad].

        Returns:
            RGB image (height, width, 3) uint8.
        """
        if self._vehicle_ids:
            self._place_vehicles(x, y, np.zeros((0, 4)) if vehicles is None else vehicles)
        cfg = self.config
        ch, sh = math.cos(heading), math.sin(heading)
        ex, ey = x + cfg.forward_offset * ch, y + cfg.forward_offset * sh
        if self.full_scene:
            rgba, _ = self._shoot(ex, ey, ch, sh)
            return cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB)  # drops alpha: 1 µs, numpy 24 µs
        self._cull(ex, ey, ch, sh)
        lo, hi = self._ground_box
        inside = lo[0] < ex < hi[0] and lo[1] < ey < hi[1]
        layer = self._ground_layer if inside else None
        if (layer is None) != self._ground_shown:  # off the layer's box the ground is drawn
            self._show(self._ground, GROUND_RGBA, layer is None)
            self._ground_shown = layer is None
        rgba, depth = self._shoot(ex, ey, ch, sh)
        if layer is not None:
            # Drawn first, the ground would hide what lies farther than it (the parked
            # vehicle boxes) and be hidden by all else: the layer's pixel where it is nearer.
            ground, ground_depth = layer
            pixels = np.where(
                depth.ravel() > ground_depth, ground, rgba.reshape(-1, 4).view(np.uint32).ravel()
            )
            rgba = pixels.view(np.uint8).reshape(cfg.height, cfg.width, 4)
        return cv2.cvtColor(rgba, cv2.COLOR_RGBA2RGB)

    def _shoot(self, ex: float, ey: float, ch: float, sh: float) -> tuple[np.ndarray, np.ndarray]:
        """pybullet's image from the lens at ``(ex, ey)`` looking along ``(ch, sh)``.

        Returns:
            RGBA (height, width, 4) uint8 and depth (height, width) float32 in [0, 1]
            (1 where nothing was drawn; smaller is nearer).
        """
        cfg = self.config
        cp, sp = self._cos_pitch, self._sin_pitch
        view = p.computeViewMatrix(
            [ex, ey, cfg.elevation],
            [ex + cp * ch, ey + cp * sh, cfg.elevation + sp],
            [-sp * ch, -sp * sh, cp],
            physicsClientId=self.client,
        )
        _, _, rgba, depth, _ = p.getCameraImage(
            cfg.width,
            cfg.height,
            view,
            self._projection,
            lightDirection=list(LIGHT_DIRECTION),
            lightAmbientCoeff=LIGHT_AMBIENT,
            lightDiffuseCoeff=LIGHT_DIFFUSE,
            lightSpecularCoeff=0.0,
            shadow=0,
            renderer=self._renderer,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )
        rgba = np.ascontiguousarray(rgba, dtype=np.uint8).reshape(cfg.height, cfg.width, 4)
        depth = np.asarray(depth, dtype=np.float32).reshape(cfg.height, cfg.width)
        return rgba, depth

    def close(self) -> None:
        """Disconnect the pybullet client (idempotent)."""
        if self.client >= 0:
            with contextlib.suppress(p.error):  # already gone (pybullet shut down first)
                p.disconnect(physicsClientId=self.client)
            self.client = -1

    def __del__(self) -> None:
        self.close()


class CameraObservation:
    """The ``camera`` observation mode: the front camera's RGB frame, uint8 (H, W, 3)."""

    def __init__(self, env: DrivingEnv) -> None:
        cfg = env.config.camera
        self.renderer = RoadRenderer(env.road, cfg, vehicles_max=env.scenario.vehicles)
        self.space = gym.spaces.Box(0, 255, (cfg.height, cfg.width, 3), dtype=np.uint8)

    def observe(self, env: DrivingEnv) -> np.ndarray:
        """Render the env's current pose and traffic."""
        state = env.privileged_state()
        return self.renderer.render(state.x, state.y, state.heading, state.vehicles)

    def close(self) -> None:
        """Free the pybullet client."""
        self.renderer.close()
