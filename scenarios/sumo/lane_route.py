"""Lane-level routes through a SUMO network: which edges, which lane on each, where to change.

A route is a sequence of normal edges (no junction-internal ``:`` edges). On real networks
(multi-lane roads, OSM imports with ramps, bus and bicycle lanes, circuits open to one
vehicle class) a car usually cannot keep one lane index through a route: a left turn leaves
from the left lane, a ramp from the right one, a bus lane must be left alone. So the lanes
are planned on the *lane graph* of one SUMO vehicle class:

* a lane is usable when it allows the class (``allow``/``disallow`` of the ``.net.xml``);
* along an edge the car may change between adjacent usable lanes;
* from an edge to the next it follows a SUMO connection (lane to lane, through the
  junction-internal lanes of its ``via``) that the class may use.

``plan_lanes`` picks, for every edge, the lane the car enters on and the lane it leaves on
(a dynamic programme: fewest lane changes, changes on edges long enough for them, then the
lanes closest to a preferred index), for a closed route such that the last edge leads back
to the first lane. ``route_polyline`` turns the plan into one centre line: lane shapes,
internal lanes, and a cosine blend between the two lanes where the car changes
(``LANE_CHANGE_LENGTH`` per lane changed, centred on the edge); ``corner_rounding`` then
rounds junction turns tighter than the car can steer.

``longest_route`` chooses a route when the user gives none: the longest simple loop of
edges usable by the class, else the longest simple path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from hfbench.scenarios.common.errors import InvalidNetwork, UserError

if TYPE_CHECKING:
    from sumolib.net import Net
    from sumolib.net.connection import Connection
    from sumolib.net.edge import Edge
    from sumolib.net.lane import Lane

DEFAULT_VCLASS = "passenger"
LANE_CHANGE_LENGTH = 30.0  # [m] per lane changed: a 3.2 m shift bends at a radius ≈ 57 m
_CHANGE_MARGIN = 0.15  # fraction of an edge kept free of lane changes at both ends
_SAMPLE_STEP = 0.5  # [m] spacing of the centre line where it changes lanes
_SEARCH_BUDGET = 50_000  # route-search expansions on large networks
_SHORT_CHANGE_COST = 1000.0  # plan cost of a change squeezed into too short an edge
_PREFERENCE_COST = 0.01  # plan cost per lane of distance to the preferred index, per edge


def check_vclass(vclass: str) -> str:
    """Return ``vclass`` if SUMO knows it as a vehicle class.

    Raises:
        UserError: Not a SUMO vehicle class (the message lists a few that are).
    """
    from sumolib.net.lane import SUMO_VEHICLE_CLASSES

    if vclass not in SUMO_VEHICLE_CLASSES:
        some = ", ".join(sorted(SUMO_VEHICLE_CLASSES)[:8])
        raise UserError(f"unknown SUMO vehicle class {vclass!r} (e.g. {some}, ...)")
    return vclass


def usable_lanes(edge: Edge, vclass: str) -> list[Lane]:
    """Lanes of ``edge`` that ``vclass`` may drive, rightmost first."""
    return [ln for ln in edge.getLanes() if ln.allows(vclass)]


def drivable_edge(edge: Edge, vclass: str) -> bool:
    """A normal edge (not internal, crossing or walking area) with a lane for ``vclass``."""
    return edge.getFunction() == "" and edge.getLength() > 0.0 and bool(usable_lanes(edge, vclass))


def _links(lane: Lane, to_edge: Edge, vclass: str) -> list[Connection]:
    """Connections from ``lane`` onto a usable lane of ``to_edge``."""
    return [
        c
        for c in lane.getOutgoing()
        if c.getTo() is to_edge and c.getToLane().allows(vclass) and c.allows(vclass)
    ]


def _reachable(lane: Lane, vclass: str) -> list[Lane]:
    """Lanes of the same edge reachable by lane changes: the run of usable neighbours."""
    lanes = lane.getEdge().getLanes()
    k = lane.getIndex()
    lo = hi = k
    while lo > 0 and lanes[lo - 1].allows(vclass):
        lo -= 1
    while hi + 1 < len(lanes) and lanes[hi + 1].allows(vclass):
        hi += 1
    return lanes[lo : hi + 1]


def edge_successors(edge: Edge, vclass: str) -> list[Edge]:
    """Edges ``vclass`` can drive onto from ``edge`` (U-turns back to its start excluded)."""
    out = []
    for nxt in edge.getOutgoing():
        if not drivable_edge(nxt, vclass) or nxt.getToNode() is edge.getFromNode():
            continue
        if any(_links(ln, nxt, vclass) for ln in usable_lanes(edge, vclass)):
            out.append(nxt)
    return out


def no_route_reason(net: Net, vclass: str) -> str:
    """Which check fails on a network without any drivable route for ``vclass`` (one line)."""
    edges = [e for e in net.getEdges(withInternal=False) if e.getFunction() == ""]
    if not any(usable_lanes(e, vclass) for e in edges):
        allowed = sorted({c for e in edges for ln in e.getLanes() for c in ln.getPermissions()})
        hint = f"its lanes allow: {', '.join(allowed[:6])}" if allowed else "no lane allows any"
        return f"no lane allows vehicle class {vclass!r} ({hint}; choose one with --vclass)"
    return f"no two edges usable by {vclass!r} are connected (no connection allows it)"


def longest_route(net: Net, vclass: str = DEFAULT_VCLASS) -> list[str]:
    """Longest simple loop, else longest simple path, of edges ``vclass`` can drive [by m].

    Depth-first search without revisiting nodes, bounded by ``_SEARCH_BUDGET`` expansions
    in all; U-turns onto the reverse edge are skipped. Returns ``[]`` when no edge pair is
    drivable. Edge-level only: ``plan_lanes`` checks the lanes of the result.
    """
    edges = [e for e in net.getEdges(withInternal=False) if drivable_edge(e, vclass)]
    succ = {e: sorted(edge_successors(e, vclass), key=lambda n: -n.getLength()) for e in edges}
    best_loop: tuple[float, list[Edge]] = (0.0, [])
    best_path: tuple[float, list[Edge]] = (0.0, [])
    budget = _SEARCH_BUDGET
    for start in sorted(edges, key=lambda e: (-e.getLength(), e.getID())):
        if budget <= 0:
            break
        origin = start.getFromNode()
        stack = [(start, [start], {origin, start.getToNode()}, start.getLength())]
        while stack and budget > 0:
            edge, path, seen, length = stack.pop()
            budget -= 1
            if length > best_path[0]:
                best_path = (length, path)
            for nxt in succ[edge]:
                to = nxt.getToNode()
                if to is origin and len(path) >= 2:
                    if length + nxt.getLength() > best_loop[0]:
                        best_loop = (length + nxt.getLength(), [*path, nxt])
                elif to not in seen:
                    stack.append((nxt, [*path, nxt], seen | {to}, length + nxt.getLength()))
    if best_loop[1]:
        return [e.getID() for e in best_loop[1]]
    return [e.getID() for e in best_path[1]]


@dataclass(frozen=True)
class LanePlan:
    """The lanes of a route: per edge the lane entered and the lane left (sumolib lanes).

    Attributes:
        entries: Lane the car enters each edge on, in route order.
        exits: Lane it leaves each edge on (equal to the entry where it keeps its lane).
        closed: The last exit connects back to the first entry: the route is a loop.
    """

    entries: tuple[Lane, ...]
    exits: tuple[Lane, ...]
    closed: bool

    @property
    def lane_changes(self) -> int:
        """Lanes changed over one pass of the route."""
        return sum(
            abs(a.getIndex() - b.getIndex()) for a, b in zip(self.entries, self.exits, strict=True)
        )


def _change_cost(a: Lane, b: Lane) -> float:
    n = abs(a.getIndex() - b.getIndex())
    if n == 0:
        return 0.0
    room = (1.0 - 2.0 * _CHANGE_MARGIN) * a.getLength()
    return n + (_SHORT_CHANGE_COST if LANE_CHANGE_LENGTH * n > room else 0.0)


class _Plan(NamedTuple):
    """A plan of the lanes of a route, with its cost."""

    cost: float  # lane changes, plus the penalties of ``_change_cost`` and ``_PREFERENCE_COST``
    entries: list[Lane]  # lane entered on each edge, in route order
    exits: list[Lane]  # lane left on each edge


def _plan(
    edges: list[Edge],
    vclass: str,
    preferred: int,
    start: Lane | None = None,
    close_to: Lane | None = None,
) -> _Plan | int:
    """The cheapest plan, or the index k of the last edge reached when edge k+1 is unreachable."""

    def pref(lane: Lane) -> float:
        return _PREFERENCE_COST * abs(lane.getIndex() - preferred)

    first = [start] if start is not None else usable_lanes(edges[0], vclass)
    layer = {ln: pref(ln) for ln in first}
    parents: list[dict[Lane, tuple[float, Lane, Lane]]] = []
    for k in range(len(edges) - 1):
        nxt: dict[Lane, tuple[float, Lane, Lane]] = {}
        for a, cost in layer.items():
            for b in _reachable(a, vclass):
                cb = cost + _change_cost(a, b)
                for conn in _links(b, edges[k + 1], vclass):
                    a2 = conn.getToLane()
                    c2 = cb + pref(a2)
                    if a2 not in nxt or c2 < nxt[a2][0]:
                        nxt[a2] = (c2, a, b)
        if not nxt:
            return k
        parents.append(nxt)
        layer = {a2: v[0] for a2, v in nxt.items()}
    best: tuple[float, Lane, Lane] | None = None
    for a, cost in layer.items():
        for b in _reachable(a, vclass):
            if close_to is not None and not any(
                c.getToLane() is close_to for c in _links(b, edges[0], vclass)
            ):
                continue
            total = cost + _change_cost(a, b)
            if best is None or total < best[0]:
                best = (total, a, b)
    if best is None:
        return len(edges) - 1
    total, entry, exit_ = best
    entries, exits = [entry], [exit_]
    for k in range(len(edges) - 2, -1, -1):
        _, a, b = parents[k][entries[0]]
        entries.insert(0, a)
        exits.insert(0, b)
    return _Plan(total, entries, exits)


def plan_lanes(
    net_file: object, edges: Sequence[Edge], vclass: str = DEFAULT_VCLASS, preferred: int = 0
) -> LanePlan:
    """Choose the lanes of a route of sumolib edges.

    A route whose last edge ends where the first starts is planned as a loop if some
    lane sequence closes it, else as an open road.

    Args:
        net_file: The network's path, for messages.
        edges: Normal edges in driving order.
        vclass: SUMO vehicle class whose lane permissions apply.
        preferred: Lane index kept where the route leaves a choice, 0 = rightmost.

    Raises:
        InvalidNetwork: An edge has no lane for ``vclass``, or two consecutive edges are
            not connected for it (the message names both).
    """
    edges = list(edges)
    for e in edges:
        if e.getFunction() != "":
            raise InvalidNetwork(
                f"{net_file}: route edge {e.getID()} is junction-internal; give normal edges"
            )
        if not usable_lanes(e, vclass):
            raise InvalidNetwork(
                f"{net_file}: route edge {e.getID()} has no lane that allows {vclass!r}"
            )
    first, last = edges[0], edges[-1]
    if last.getToNode() is first.getFromNode():
        best: _Plan | None = None
        for start in usable_lanes(first, vclass):
            loop = _plan(edges, vclass, preferred, start=start, close_to=start)
            if isinstance(loop, _Plan) and (best is None or loop.cost < best.cost):
                best = loop
        if best is not None:
            return LanePlan(tuple(best.entries), tuple(best.exits), True)
    plan = _plan(edges, vclass, preferred)
    if not isinstance(plan, _Plan):
        a, b = edges[plan], edges[plan + 1]
        raise InvalidNetwork(
            f"{net_file}: route edges {a.getID()} and {b.getID()} are not connected "
            f"for vehicle class {vclass!r}"
        )
    return LanePlan(tuple(plan.entries), tuple(plan.exits), False)


def _shape(lane: Lane) -> np.ndarray:
    return np.array([p[:2] for p in lane.getShape()], dtype=float)


def _resample(shape: np.ndarray, fractions: np.ndarray) -> np.ndarray:
    """Points at the given fractions (m,) of a polyline's length; shape (m, 2) [m]."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(shape, axis=0).T))])
    at = fractions * s[-1]
    return np.stack([np.interp(at, s, shape[:, 0]), np.interp(at, s, shape[:, 1])], axis=-1)


def lane_change_shape(entry: Lane, exit_: Lane) -> np.ndarray:
    """Centre line along one edge from lane ``entry`` to lane ``exit_``; shape (m, 2) [m].

    Both lanes are sampled at equal fractions of their length and blended with weight
    ``(1 - cos(π u)) / 2`` over a window of ``LANE_CHANGE_LENGTH`` per lane changed (at
    most the edge less ``_CHANGE_MARGIN`` at each end), centred on the edge: the blend's
    heading and curvature are continuous where it meets the lanes.
    """
    a, b = _shape(entry), _shape(exit_)
    length = float(np.sum(np.hypot(*np.diff(a, axis=0).T)))
    n = max(math.ceil(length / _SAMPLE_STEP), 2) + 1
    u = np.linspace(0.0, 1.0, n)
    change = min(
        LANE_CHANGE_LENGTH * abs(entry.getIndex() - exit_.getIndex()),
        (1.0 - 2.0 * _CHANGE_MARGIN) * length,
    )
    half = 0.5 * change / max(length, 1e-9)
    w = np.clip((u - (0.5 - half)) / max(2.0 * half, 1e-9), 0.0, 1.0)
    w = 0.5 - 0.5 * np.cos(math.pi * w)
    return (1.0 - w)[:, None] * _resample(a, u) + w[:, None] * _resample(b, u)


def internal_chain(net: Net, lane: Lane, nxt: Lane) -> list[Lane]:
    """Junction-internal lanes between ``lane`` and the next route lane ``nxt``."""
    for c in lane.getOutgoing():
        if c.getToLane() is not nxt:
            continue
        chain, via = [], c.getViaLaneID()
        while via:
            try:
                vlane = net.getLane(via)
            except KeyError:
                break
            chain.append(vlane)
            out = [
                o for o in vlane.getOutgoing() if o.getTo() is nxt.getEdge()
            ] or vlane.getOutgoing()
            via = out[0].getViaLaneID() if out else ""
        return chain
    return []


def route_polyline(net: Net, plan: LanePlan) -> tuple[np.ndarray, list[str]]:
    """The plan's centre line (n, 2) [m] and the ids of the lanes it follows, in order."""
    shapes: list[np.ndarray] = []
    ids: list[str] = []
    n = len(plan.entries)
    for k, (entry, exit_) in enumerate(zip(plan.entries, plan.exits, strict=True)):
        if entry is exit_:
            shapes.append(_shape(entry))
            ids.append(entry.getID())
        else:
            shapes.append(lane_change_shape(entry, exit_))
            ids.extend((entry.getID(), exit_.getID()))
        nxt = plan.entries[k + 1] if k + 1 < n else (plan.entries[0] if plan.closed else None)
        if nxt is not None:
            for via in internal_chain(net, exit_, nxt):
                shapes.append(_shape(via))
                ids.append(via.getID())
    return np.concatenate(shapes), ids


def road_bounds(plan: LanePlan, vclass: str) -> tuple[float, float]:
    """Drivable widths left and right of the planned lanes' centre [m] (minimum over edges).

    Only the run of lanes ``vclass`` may use counts: a sidewalk or a bicycle lane beside
    the car's lanes is not road for it.
    """
    left, right = [], []
    for lane in {*plan.entries, *plan.exits}:
        run = _reachable(lane, vclass)
        k = lane.getIndex()
        half = 0.5 * lane.getWidth()
        right.append(half + sum(ln.getWidth() for ln in run if ln.getIndex() < k))
        left.append(half + sum(ln.getWidth() for ln in run if ln.getIndex() > k))
    return min(left), min(right)
