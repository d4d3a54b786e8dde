"""The route the ego car keeps on a highway-env road, read from highway-env's own lanes.

highway-env answers, for each of its ``AbstractLane`` objects, where a point lies along
and across the lane (``local_coordinates(position) -> (longitudinal, lateral)``), the
lane's direction there (``heading_at``) and the point at given lane coordinates
(``position``). ``LaneRoute`` chains lane ``k`` of the track's edges into one route:

* ``LaneRoute.locate`` gives the car's arc length ``s`` along the route and, from
  highway-env's lane object of the edge it is on, its lateral offset and heading error;
* ``LaneRoute.road`` is the route sampled every ``SAMPLE_STEP`` as a suite ``Road``
  (``hfbench.scenarios.road.centre_line``), whose arc length agrees with ``s``: the
  oracles read the road ahead from it (pure pursuit's look-ahead point, the LQR's and
  the speed keeper's curvature).

Consecutive highway-env lanes need not meet exactly (racetrack-v1's lanes leave gaps of
up to 1.2 m; lane-keeping-v0's straight joins its sine lane 135 m along it), so each
edge's part of the route starts where the previous edge's lane ends, projected on it (on
a loop, the first edge's too).
"""

from __future__ import annotations

import bisect
import math
from typing import Any, NamedTuple

import numpy as np

from hfbench.scenarios.common.scalar import wrap_angle
from hfbench.scenarios.road.centre_line import Road

SAMPLE_STEP = 0.5  # [m] spacing of the route's centre-line points


class LanePose(NamedTuple):
    """Where the car is on the route.

    Attributes:
        s: Arc length along the route [m], in [0, length) on closed routes.
        lateral: Offset from the lane's centre [m], positive left.
        heading_error: Car heading minus the lane's heading [rad], in [-π, π).
        edge: Index of the route's edge the car is on.
        segment: The road segment of the projection (the next call's hint).
    """

    s: float
    lateral: float
    heading_error: float
    edge: int
    segment: int


class LaneRoute:
    """Lane ``lane_index`` of each of ``edges`` of a highway-env road network, chained.

    Args:
        network: highway-env's ``RoadNetwork`` (``env.road.network``).
        edges: ``(from, to)`` node pairs in driving order.
        lane_index: The lane of every edge the car keeps.
        closed: The route is a loop.
    """

    def __init__(
        self, network: Any, edges: tuple[tuple[str, str], ...], lane_index: int, closed: bool
    ) -> None:
        self.lanes = [network.get_lane((a, b, lane_index)) for a, b in edges]
        self.closed = closed
        previous = self.lanes[-1:] + self.lanes[:-1] if closed else [None, *self.lanes[:-1]]
        starts = [_entry(prev, lane) for prev, lane in zip(previous, self.lanes, strict=True)]
        self._start_long = starts
        """Longitudinal coordinate [m] on each edge's lane where the route enters it."""
        points: list[np.ndarray] = []
        self._edge_s: list[float] = []
        """Arc length [m] of the route where each edge's part begins."""
        s = 0.0
        for lane, long0 in zip(self.lanes, starts, strict=True):
            n = max(2, math.ceil((lane.length - long0) / SAMPLE_STEP) + 1)
            longs = np.linspace(long0, lane.length, n)
            pts = np.array([lane.position(x, 0.0) for x in longs])
            if points:
                s += float(np.hypot(*(pts[0] - points[-1][-1])))
            self._edge_s.append(s)
            s += float(np.sum(np.hypot(*np.diff(pts, axis=0).T)))
            points.append(pts)
        polyline = np.vstack(points)
        width = float(self.lanes[0].width)
        left, right = _road_bounds(network, edges[0], lane_index)
        self.road = Road(polyline, width, closed, left, right)
        """The route's centre line as a suite ``Road`` (its ``s`` is ``locate``'s)."""

    def locate(self, position: np.ndarray, heading: float, hint: int) -> LanePose:
        """The car's pose on the route.

        The arc length comes from the sampled ``road`` (a local search from ``hint``);
        the edge it falls on names the highway-env lane whose ``local_coordinates`` and
        ``heading_at`` give the lateral offset and the heading error. (A lane's own
        longitudinal coordinate cannot order the route: a ``CircularLane`` wraps it past
        180°, as on racetrack-v1's 181° curve.)

        Args:
            position: Car centre ``(x, y)`` [m] (highway-env's frame).
            heading: Car heading [rad].
            hint: The road segment of the last answer (``LanePose.segment``), -1 for none.
        """
        x, y = float(position[0]), float(position[1])
        s, _, segment, _ = self.road.locate(x, y, hint)
        edge = max(bisect.bisect_right(self._edge_s, s) - 1, 0)
        lane = self.lanes[edge]
        long, lat = lane.local_coordinates(position)
        heading_error = float(wrap_angle(heading - lane.heading_at(long)))
        return LanePose(float(s), float(lat), heading_error, edge, segment)


def _entry(previous: Any, lane: Any) -> float:
    """Longitudinal coordinate [m] on ``lane`` where the route enters it: the end of the
    ``previous`` lane projected on it (0 for the first lane of an open route)."""
    if previous is None:
        return 0.0
    end = previous.position(previous.length, 0.0)
    return min(max(float(lane.local_coordinates(end)[0]), 0.0), float(lane.length))


def _road_bounds(network: Any, edge: tuple[str, str], lane_index: int) -> tuple[float, float]:
    """Drivable width left and right of lane ``lane_index``'s centre [m]: every lane of
    the edge, measured half-way along it."""
    lanes = network.graph[edge[0]][edge[1]]
    own = lanes[lane_index]
    middle = own.position(0.5 * own.length, 0.0)
    left = right = 0.5 * own.width
    for lane in lanes:
        long, _ = lane.local_coordinates(middle)
        _, lat = own.local_coordinates(lane.position(long, 0.0))
        left = max(left, float(lat) + 0.5 * lane.width)
        right = max(right, -float(lat) + 0.5 * lane.width)
    return left, right
