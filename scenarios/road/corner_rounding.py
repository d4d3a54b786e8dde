"""Round the corners of a route's centre line that are tighter than the car can steer.

SUMO's junction-internal lanes of networks built without a fine
``--junctions.internal-link-detail`` (netgenerate's, most OSM imports) turn at radii of
2-3 m in a few kinked segments, tighter than the car can follow
(``wheelbase / tan(max_steer)`` ≈ 3.9 m). ``limit_curvature`` rounds such corners to
``MIN_TURN_RADIUS``; lines that need nothing (the catalogue's roads) are returned as they
are.
"""

from __future__ import annotations

import math

import numpy as np

MIN_TURN_RADIUS = 5.5  # [m] tighter corners are rounded; the car turns at ≥ 3.9 m
_CURVATURE_WINDOW = 2.0  # [m] as road.CURVATURE_WINDOW
_SMOOTH_STEP = 0.5  # [m] sample spacing of a line being rounded
_SMOOTH_REACH = 4.0  # [m] points this close to a too-tight one are smoothed with it
_SMOOTH_ITERATIONS = 3000  # cap of Laplacian passes
_SMOOTH_CHECK_EVERY = 10  # passes between two curvature checks


def limit_curvature(
    points: np.ndarray, closed: bool, min_radius: float = MIN_TURN_RADIUS
) -> np.ndarray:
    """Round the corners of a centre line that bend tighter than ``min_radius``.

    SUMO's junction-internal lanes of networks built without a fine
    ``--junctions.internal-link-detail`` (netgenerate's, most OSM imports) turn at radii
    of 2-3 m in a few kinked segments, tighter than the car can steer
    (``wheelbase / tan(max_steer)`` ≈ 3.9 m). Where the curvature over a 2 m window
    exceeds ``1 / min_radius``, the line is resampled every ``_SMOOTH_STEP`` and smoothed
    by Laplacian steps applied only near the offending points, until no point exceeds it
    (or ``_SMOOTH_ITERATIONS`` pass). Straight parts stay where they are; a corner is cut
    by at most a few metres, inside the junction. A line that needs no change is returned
    as it is (the catalogue's roads are never touched).

    Args:
        points: Centre line (n, 2) [m]; a closed line does not repeat its first point.
        closed: The line is a loop.
        min_radius: Smallest radius left [m], > 0.

    Returns:
        The centre line (m, 2) [m].
    """
    kmax = 1.0 / min_radius
    distinct = _drop_repeats(points, closed)
    if np.max(np.abs(_window_curvature(distinct, closed)), initial=0.0) <= kmax:
        return points
    pts = _uniform(distinct, closed, _SMOOTH_STEP)
    reach = max(1, round(_SMOOTH_REACH / _SMOOTH_STEP))
    for _ in range(_SMOOTH_ITERATIONS // _SMOOTH_CHECK_EVERY):
        bad = np.abs(_window_curvature(pts, closed)) > kmax
        if not bad.any():
            break
        near = np.convolve(bad.astype(float), np.ones(2 * reach + 1), mode="same") > 0
        if not closed:
            near[0] = near[-1] = False
        idx = np.flatnonzero(near)
        before, after = (idx - 1) % len(pts), (idx + 1) % len(pts)
        for _ in range(_SMOOTH_CHECK_EVERY):
            pts[idx] += 0.4 * (pts[before] + pts[after] - 2.0 * pts[idx])
    return pts


def _window_curvature(points: np.ndarray, closed: bool) -> np.ndarray:
    """Heading change over ±1 m of arc length, divided by 2 m, at each point [1/m].

    ``points`` (n, 2) [m] must not hold repeated consecutive points.
    """
    pts = np.vstack([points, points[:1]]) if closed else points
    d = np.diff(pts, axis=0)
    seg = np.hypot(d[:, 0], d[:, 1])
    if len(seg) < 2:
        return np.zeros(len(points))
    phi = np.unwrap(np.arctan2(d[:, 1], d[:, 0]))
    vertex = np.concatenate([[0.0], np.cumsum(seg)])[: len(points)]
    mid = np.concatenate([[0.0], np.cumsum(seg)])[:-1] + 0.5 * seg
    h = 0.5 * _CURVATURE_WINDOW
    if closed:
        # Across the seam the heading goes on by the lap's total turn.
        length, turn = float(np.sum(seg)), _lap_turn(phi)
        ext_s = np.concatenate([mid - length, mid, mid + length])
        ext_phi = np.concatenate([phi - turn, phi, phi + turn])
        return (np.interp(vertex + h, ext_s, ext_phi) - np.interp(vertex - h, ext_s, ext_phi)) / (
            2.0 * h
        )
    hi, lo = np.minimum(vertex + h, mid[-1]), np.maximum(vertex - h, mid[0])
    return (np.interp(hi, mid, phi) - np.interp(lo, mid, phi)) / np.maximum(hi - lo, 1e-9)


def _lap_turn(phi: np.ndarray) -> float:
    """Total heading turn of a closed line [rad], a multiple of 2π."""
    return float(phi[-1] - phi[0] + math.remainder(phi[0] - phi[-1], 2.0 * math.pi))


def _drop_repeats(points: np.ndarray, closed: bool) -> np.ndarray:
    """``points`` without points closer than 1 mm to their predecessor (or, closed, the first)."""
    keep = np.concatenate([[True], np.hypot(*np.diff(points, axis=0).T) > 1e-3])
    out = points[keep]
    if closed and len(out) > 2 and np.hypot(*(out[-1] - out[0])) <= 1e-3:
        out = out[:-1]
    return out


def _uniform(points: np.ndarray, closed: bool, step: float) -> np.ndarray:
    """The line resampled every ``step`` [m] of arc length (a loop without its seam point)."""
    pts = np.vstack([points, points[:1]]) if closed else points
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(pts, axis=0).T))])
    n = max(math.ceil(s[-1] / step), 2)
    at = np.linspace(0.0, s[-1], n + 1)
    out = np.stack([np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])], axis=-1)
    return out[:-1] if closed else out
