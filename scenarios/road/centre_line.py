"""Road geometry of a route through a SUMO network: one continuous centre line.

The lanes of the route, junction-internal (``:``) lanes included, are joined into one
polyline with arc length ``s``. Coordinates are the network's (``.net.xml``) frame, i.e.
the plain-XML source shifted by the ``netOffset`` of ``<location>``; that is the frame
libsumo's ``moveToXY`` and ``getPosition`` use (docs/design-notes.md, "SUMO").

Curvature is the derivative of the heading over a short window (``CURVATURE_WINDOW``),
which keeps it smooth on densely sampled lanes and bounded on kinked user networks.

Two ways to project a point:

* ``project(x, y, heading)`` — numpy arrays (global search) or scalars (local search from
  the last result, cached on the road);
* ``locate(x, y, hint)`` — scalar, pure Python, the caller keeps the segment hint; the
  environment uses it every step (a few µs: a hill climb over one or two segments).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from hfbench.scenarios.common.errors import InvalidNetwork
from hfbench.scenarios.common.scalar import clamp, wrap_angle
from hfbench.scenarios.road.corner_rounding import limit_curvature
from hfbench.scenarios.sumo import lane_route
from hfbench.scenarios.sumo.lane_route import DEFAULT_VCLASS

if TYPE_CHECKING:
    from sumolib.net import Net

CURVATURE_WINDOW = 2.0  # [m] heading is differentiated over s ± CURVATURE_WINDOW / 2
_GRID_STEP = 0.25  # [m] spacing of the curvature look-up table
_MERGE_DISTANCE = 1e-3  # [m] consecutive points closer than this are merged


class Projection(NamedTuple):
    """Points projected on a road's centre line (``Road.project``): floats or arrays alike.

    Attributes:
        s: Arc length [m].
        lateral: Signed offset from the centre line [m], positive left.
        heading_error: Heading minus road heading [rad] in [-π, π); NaN without a heading.
        curvature: Road curvature at ``s`` [1/m].
    """

    s: float | np.ndarray
    lateral: float | np.ndarray
    heading_error: float | np.ndarray
    curvature: float | np.ndarray


class Road:
    """A route's centre line with arc length, heading, curvature and road bounds.

    Args:
        points: Centre-line points (n, 2) [m] in driving order; for a closed road the
            last point must not repeat the first (the closing segment is implicit).
        lane_width: Width of the driven lane [m].
        closed: The road is a loop: ``s`` wraps modulo ``length``.
        left_width: Drivable width left of the centre line [m]; default half a lane.
        right_width: Drivable width right of the centre line [m]; default half a lane.
        lane_ids: SUMO lane ids the centre line follows, in order (informative).
        net_offset: The network's ``netOffset`` [m]: net = plain-XML source + offset.
    """

    def __init__(
        self,
        points: np.ndarray,
        lane_width: float,
        closed: bool,
        left_width: float | None = None,
        right_width: float | None = None,
        lane_ids: Sequence[str] = (),
        net_offset: tuple[float, float] = (0.0, 0.0),
    ) -> None:
        pts = _merge_close(np.asarray(points, dtype=float))
        if closed and np.hypot(*(pts[-1] - pts[0])) < _MERGE_DISTANCE:
            pts = pts[:-1]
        if closed:
            pts = np.vstack([pts, pts[:1]])
        if len(pts) < 2:
            raise ValueError("a road needs at least two distinct points")
        self.points = pts
        """Centre line (n, 2) [m]; for closed roads the last point equals the first."""
        self.closed = closed
        self.lane_width = float(lane_width)
        self.half_width = 0.5 * self.lane_width
        """Half the driven lane's width [m]."""
        self.left_width = float(left_width if left_width is not None else self.half_width)
        self.right_width = float(right_width if right_width is not None else self.half_width)
        self.lane_ids = tuple(lane_ids)
        self.net_offset = (float(net_offset[0]), float(net_offset[1]))

        d = np.diff(pts, axis=0)
        seg_len = np.hypot(d[:, 0], d[:, 1])
        self._s = np.concatenate([[0.0], np.cumsum(seg_len)])
        self.length = float(self._s[-1])
        """Arc length of the centre line [m] (one lap for closed roads)."""
        phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
        # Vertex headings: mean of the adjacent segments', unwrapped (continuous in s).
        theta = np.empty(len(pts))
        theta[1:-1] = 0.5 * (phi[:-1] + phi[1:])
        if closed:
            # Across the closing vertex the heading turns by wrap(phi[0] - phi[-1]).
            delta = float(wrap_angle(phi[0] - phi[-1]))
            turn = phi[-1] + delta - phi[0]  # total turn of a lap, a multiple of 2π
            theta[-1] = phi[-1] + 0.5 * delta
            theta[0] = theta[-1] - turn
        else:
            theta[0], theta[-1] = phi[0], phi[-1]
        self._theta = theta
        self._curv_grid_s, self._curv_grid = self._curvature_table()
        self._kappa = np.interp(self._s, self._curv_grid_s, self._curv_grid)

        # Plain Python copies for the scalar per-step path (numpy scalars are slow).
        self._px = pts[:, 0].tolist()
        self._py = pts[:, 1].tolist()
        self._dx = d[:, 0].tolist()
        self._dy = d[:, 1].tolist()
        self._len = seg_len.tolist()
        self._inv_len2 = (1.0 / np.maximum(seg_len, 1e-12) ** 2).tolist()
        self._s_list = self._s.tolist()
        self._theta_list = theta.tolist()
        self._kappa_list = self._kappa.tolist()
        self._grid_list = self._curv_grid.tolist()
        self._n_seg = len(seg_len)
        self._local_limit2 = (self.left_width + self.right_width + 5.0) ** 2
        self._hint = -1

    # ------------------------------------------------------------------ building

    @classmethod
    def from_net(
        cls,
        net_file: str | Path,
        route: Sequence[str],
        lane_index: int = 0,
        vclass: str = DEFAULT_VCLASS,
    ) -> Road:
        """Build the road of ``route`` through a ``.net.xml``, planned lane by lane.

        ``lane_route.plan_lanes`` chooses the lanes (connections and lane permissions of
        ``vclass``, lane changes where the route needs them); the route is closed when
        its last edge connects back to the first edge's lane.

        Args:
            net_file: Path of the network.
            route: Edge ids in driving order (no internal edges).
            lane_index: Preferred lane, 0 = rightmost.
            vclass: SUMO vehicle class whose lanes the car may use.

        Raises:
            InvalidNetwork: Unreadable file, unknown or internal edge, an edge without a
                lane for ``vclass``, or consecutive edges not connected.
        """
        net = read_net(net_file)
        try:
            edges = [net.getEdge(e) for e in route]
        except KeyError as exc:
            raise InvalidNetwork(f"{net_file}: route edge {exc} is not in the network") from None
        if not edges:
            raise InvalidNetwork(f"{net_file}: empty route")
        plan = lane_route.plan_lanes(net_file, edges, vclass, lane_index)
        points, ids = lane_route.route_polyline(net, plan)
        points = limit_curvature(points, plan.closed)
        left, right = lane_route.road_bounds(plan, vclass)
        width = float(np.median([ln.getWidth() for ln in plan.entries]))
        offset = net.getLocationOffset()
        return cls(points, width, plan.closed, left, right, ids, (offset[0], offset[1]))

    def _curvature_table(self) -> tuple[np.ndarray, np.ndarray]:
        """Curvature [1/m] on a uniform grid of s, from the windowed heading derivative."""
        n = max(2, math.ceil(self.length / _GRID_STEP) + 1)
        grid = np.linspace(0.0, self.length, n)
        h = 0.5 * CURVATURE_WINDOW
        hi, lo = grid + h, grid - h
        if self.closed:
            turn = self._theta[-1] - self._theta[0]
            th_hi = np.interp(hi % self.length, self._s, self._theta) + turn * (hi // self.length)
            th_lo = np.interp(lo % self.length, self._s, self._theta) + turn * (lo // self.length)
            span = np.full(n, 2 * h)
        else:
            hi, lo = np.minimum(hi, self.length), np.maximum(lo, 0.0)
            th_hi = np.interp(hi, self._s, self._theta)
            th_lo = np.interp(lo, self._s, self._theta)
            span = np.maximum(hi - lo, 1e-9)
        return grid, (th_hi - th_lo) / span

    # ------------------------------------------------------------------ queries along s

    def wrap_s(self, s: float | np.ndarray) -> float | np.ndarray:
        """Arc length [m] wrapped into [0, length) for closed roads, clipped for open ones."""
        if self.closed:
            return s % self.length
        return (
            np.clip(s, 0.0, self.length)
            if isinstance(s, np.ndarray)
            else min(max(s, 0.0), self.length)
        )

    def point_at(self, s: float | np.ndarray) -> np.ndarray:
        """Centre-line point(s) at arc length ``s`` [m]; shape (2,) or (m, 2) [m]."""
        s = self.wrap_s(np.asarray(s, dtype=float))
        return np.stack(
            [np.interp(s, self._s, self.points[:, 0]), np.interp(s, self._s, self.points[:, 1])],
            axis=-1,
        )

    def heading_at(self, s: float | np.ndarray) -> float | np.ndarray:
        """Centre-line heading [rad] in [-π, π) at arc length ``s`` [m]."""
        out = wrap_angle(np.interp(self.wrap_s(np.asarray(s, dtype=float)), self._s, self._theta))
        return float(out) if np.ndim(out) == 0 else out

    def curvature_at(self, s: float | np.ndarray) -> float | np.ndarray:
        """Curvature [1/m] at arc length ``s`` [m], positive for left curves."""
        out = np.interp(self.wrap_s(np.asarray(s, dtype=float)), self._curv_grid_s, self._curv_grid)
        return float(out) if np.ndim(out) == 0 else out

    def curvature_fast(self, s: float) -> float:
        """Scalar ``curvature_at`` by table look-up (nearest 0.25 m), pure Python [1/m]."""
        if self.closed:
            s %= self.length
        elif s < 0.0:
            s = 0.0
        i = int(s * (len(self._grid_list) - 1) / self.length + 0.5)
        return self._grid_list[min(i, len(self._grid_list) - 1)]

    def on_road(self, lateral: float | np.ndarray) -> bool | np.ndarray:
        """Whether a lateral offset [m] (positive left) lies within the road bounds."""
        ok = (lateral <= self.left_width) & (lateral >= -self.right_width)
        return bool(ok) if np.ndim(ok) == 0 else ok

    # ------------------------------------------------------------------ projection

    def locate(self, x: float, y: float, hint: int = -1) -> tuple[float, float, int, float]:
        """Project one point on the centre line, searching locally from segment ``hint``.

        Args:
            x: Point x [m].
            y: Point y [m].
            hint: Segment index of a previous result; negative for a global search.

        Returns:
            ``(s, lateral, segment, t)``: arc length [m], signed offset [m] (positive
            left), segment index and position in it (0..1).

        Raises:
            ValueError: ``x`` or ``y`` is not finite.
        """
        if not (math.isfinite(x) and math.isfinite(y)):
            # A NaN would never stop the hill climb below (every comparison is False).
            raise ValueError(f"cannot locate a non-finite point ({x}, {y})")
        if hint < 0 or hint >= self._n_seg:
            return self._locate_global(x, y)
        i = hint
        d, t = self._seg_dist2(i, x, y)
        moved = False
        for step in (1, -1):
            while True:
                j = i + step
                if self.closed:
                    j %= self._n_seg
                elif j < 0 or j >= self._n_seg:
                    break
                dj, tj = self._seg_dist2(j, x, y)
                if dj >= d:
                    break
                i, d, t, moved = j, dj, tj, True
            if moved:
                break
        if d > self._local_limit2:
            return self._locate_global(x, y)
        return self._result(i, t, x, y, d)

    def _seg_dist2(self, i: int, x: float, y: float) -> tuple[float, float]:
        """Squared distance [m²] of (x, y) to segment i, and its parameter t in [0, 1]."""
        rx, ry = x - self._px[i], y - self._py[i]
        dx, dy = self._dx[i], self._dy[i]
        t = (rx * dx + ry * dy) * self._inv_len2[i]
        t = clamp(t, 0.0, 1.0)
        ex, ey = rx - t * dx, ry - t * dy
        return ex * ex + ey * ey, t

    def _result(self, i: int, t: float, x: float, y: float, d2: float) -> tuple:
        cross = self._dx[i] * (y - self._py[i]) - self._dy[i] * (x - self._px[i])
        lateral = math.sqrt(d2) if cross >= 0.0 else -math.sqrt(d2)
        s = self._s_list[i] + t * self._len[i]
        if self.closed and s >= self.length:
            s -= self.length
        return s, lateral, i, t

    def _locate_global(self, x: float, y: float) -> tuple[float, float, int, float]:
        i, t, d2 = self._nearest(np.array([x]), np.array([y]))
        return self._result(int(i[0]), float(t[0]), x, y, float(d2[0]))

    def _nearest(self, x: np.ndarray, y: np.ndarray, chunk: int = 256) -> tuple:
        """Nearest segment of each point: index (m,), parameter t (m,), squared distance (m,)."""
        p0, d = self.points[:-1], np.diff(self.points, axis=0)
        inv = 1.0 / np.maximum(np.einsum("ij,ij->i", d, d), 1e-24)
        idx, ts, ds = [], [], []
        for a in range(0, len(x), chunk):
            rx = x[a : a + chunk, None] - p0[None, :, 0]
            ry = y[a : a + chunk, None] - p0[None, :, 1]
            t = np.clip((rx * d[:, 0] + ry * d[:, 1]) * inv, 0.0, 1.0)
            d2 = (rx - t * d[:, 0]) ** 2 + (ry - t * d[:, 1]) ** 2
            k = np.argmin(d2, axis=1)
            rows = np.arange(len(k))
            idx.append(k)
            ts.append(t[rows, k])
            ds.append(d2[rows, k])
        return np.concatenate(idx), np.concatenate(ts), np.concatenate(ds)

    def project(
        self,
        x: float | np.ndarray,
        y: float | np.ndarray,
        heading: float | np.ndarray | None = None,
    ) -> Projection:
        """Project points on the centre line.

        Scalars use a local search from the previous scalar call (cached on the road);
        arrays use a vectorised global search.

        Args:
            x: x [m], scalar or shape (m,).
            y: y [m], same shape.
            heading: Vehicle heading [rad], same shape; ``None`` gives NaN heading errors.

        Returns:
            Arc length, signed offset, heading error and curvature (``Projection``),
            scalars or arrays like the input.
        """
        if np.ndim(x) == 0 and np.ndim(y) == 0:
            s, lat, i, t = self.locate(float(x), float(y), self._hint)
            self._hint = i
            th = self._theta_list[i] + t * (self._theta_list[i + 1] - self._theta_list[i])
            he = math.nan if heading is None else float(wrap_angle(float(heading) - th))
            return Projection(s, lat, he, self.curvature_fast(s))
        xa, ya = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        shape = xa.shape
        xa, ya = xa.ravel(), ya.ravel()
        i, t, d2 = self._nearest(xa, ya)
        d = np.diff(self.points, axis=0)
        cross = d[i, 0] * (ya - self.points[i, 1]) - d[i, 1] * (xa - self.points[i, 0])
        lat = np.where(cross >= 0.0, 1.0, -1.0) * np.sqrt(d2)
        s = self._s[i] + t * (self._s[i + 1] - self._s[i])
        if self.closed:
            s = s % self.length
        th = self._theta[i] + t * (self._theta[i + 1] - self._theta[i])
        if heading is None:
            errors = np.full_like(s, np.nan)
        else:
            errors = wrap_angle(
                np.broadcast_to(np.asarray(heading, dtype=float), shape).ravel() - th
            )
        k = np.interp(s, self._curv_grid_s, self._curv_grid)
        return Projection(
            s.reshape(shape), lat.reshape(shape), errors.reshape(shape), k.reshape(shape)
        )

    def heading_fast(self, segment: int, t: float) -> float:
        """Unwrapped road heading [rad] inside ``segment`` at parameter ``t`` (from ``locate``)."""
        th = self._theta_list
        return th[segment] + t * (th[segment + 1] - th[segment])


def read_net(net_file: str | Path) -> Net:
    """Read a ``.net.xml`` with internal lanes via sumolib.

    Raises:
        InvalidNetwork: Missing or malformed file (one line naming it and the cause).
    """
    import xml.sax

    import sumolib

    path = Path(net_file)
    if not path.is_file():
        raise InvalidNetwork(f"network file not found: {path}")
    try:
        net = sumolib.net.readNet(str(path), withInternal=True)
    except xml.sax.SAXParseException as exc:
        raise InvalidNetwork(
            f"{path}: malformed XML ({exc.getMessage()}, line {exc.getLineNumber()})"
        ) from None
    except Exception as exc:  # sumolib raises bare KeyError/ValueError on bad content
        raise InvalidNetwork(
            f"{path}: not a readable SUMO network ({type(exc).__name__}: {exc})"
        ) from None
    if not net.getEdges(withInternal=False):
        raise InvalidNetwork(f"{path}: the network has no edges")
    return net


def _merge_close(pts: np.ndarray) -> np.ndarray:
    """Drop points closer than ``_MERGE_DISTANCE`` to their predecessor."""
    keep = [0]
    for i in range(1, len(pts)):
        if np.hypot(*(pts[i] - pts[keep[-1]])) >= _MERGE_DISTANCE:
            keep.append(i)
    return pts[keep]
