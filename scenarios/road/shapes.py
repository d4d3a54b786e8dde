"""Parametric road shapes and the SUMO plain-XML sources of the catalogue.

A road is a sequence of pieces of linearly varying curvature (straights, arcs,
clothoids), so heading and curvature are continuous by construction. The centre
line is integrated finely and written with at most ``SAMPLE_SPACING`` between
points: netconvert keeps the given points, and sparse shapes give kinked lanes
(see docs/design-notes.md, "SUMO").

Closed circuits are closed exactly by solving for the lengths of two straights
(straights do not change heading, so the end point is linear in their lengths).

``python -m hfbench.scenarios.road.shapes`` regenerates every source file under
``scenarios/catalogue/`` (the ``spec.toml`` files are hand-written and kept).
"""

from __future__ import annotations

import argparse
import math
from dataclasses import dataclass, field
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

SAMPLE_SPACING = 0.5  # [m] spacing of the points written to the edge shapes
_INTEGRATION_STEP = 0.02  # [m] step of the centre-line integration
LANE_WIDTH = 3.5  # [m] default lane width of the catalogue
CATALOGUE_DIR = Path(__file__).resolve().parents[1] / "catalogue"


@dataclass(frozen=True)
class Piece:
    """A piece of road whose curvature varies linearly with arc length.

    Attributes:
        length: Arc length [m], > 0.
        k0: Curvature at the start [1/m], positive turning left.
        k1: Curvature at the end [1/m].
        adjustable: Straight whose length the loop closure may change.
    """

    length: float
    k0: float = 0.0
    k1: float = 0.0
    adjustable: bool = False


@dataclass
class Track:
    """A builder of piecewise-clothoid centre lines.

    Attributes:
        pieces: The pieces in driving order.
        x0: Start x [m].
        y0: Start y [m].
        heading0: Start heading [rad], counter-clockwise from +x.
    """

    pieces: list[Piece] = field(default_factory=list)
    x0: float = 0.0
    y0: float = 0.0
    heading0: float = 0.0

    def straight(self, length: float, adjustable: bool = False) -> Track:
        """Append a straight of ``length`` [m]; ``adjustable`` lets ``close()`` change it."""
        self.pieces.append(Piece(length, 0.0, 0.0, adjustable))
        return self

    def clothoid(self, length: float, k0: float, k1: float) -> Track:
        """Append a clothoid of ``length`` [m] from curvature ``k0`` to ``k1`` [1/m]."""
        self.pieces.append(Piece(length, k0, k1))
        return self

    def turn(self, radius: float, angle_deg: float, transition: float = 10.0) -> Track:
        """Append clothoid-in, arc, clothoid-out: a curve from and back to curvature 0.

        Args:
            radius: Radius of the arc [m].
            angle_deg: Total heading change [deg], positive to the left.
            transition: Length of each clothoid [m]; shortened if the turn is too small.
        """
        k = math.copysign(1.0 / radius, angle_deg)
        angle = math.radians(abs(angle_deg))
        # Each clothoid turns by transition * |k| / 2; keep the arc non-negative.
        transition = min(transition, angle * radius)
        arc = angle * radius - transition
        if transition > 0:
            self.clothoid(transition, 0.0, k)
        if arc > 1e-9:
            self.pieces.append(Piece(arc, k, k))
        if transition > 0:
            self.clothoid(transition, k, 0.0)
        return self

    def sample(self, spacing: float = SAMPLE_SPACING) -> np.ndarray:
        """Integrate the centre line.

        Returns:
            Points of shape (n, 2) [m], spaced at most ``spacing`` apart, first and last exact.
        """
        xs, ys = [self.x0], [self.y0]
        x, y, h = self.x0, self.y0, self.heading0
        for piece in self.pieces:
            n = max(1, math.ceil(piece.length / _INTEGRATION_STEP))
            ds = piece.length / n
            m = max(1, math.ceil(piece.length / spacing))
            keep = {round(i * n / m) for i in range(1, m + 1)}
            for i in range(1, n + 1):
                # Heading is quadratic in s: integrate position with the midpoint heading.
                h_mid = h + _heading_change(piece, 0.0, (i - 0.5) * ds)
                x += ds * math.cos(h_mid)
                y += ds * math.sin(h_mid)
                if i in keep:
                    xs.append(x)
                    ys.append(y)
            h += _heading_change(piece, 0.0, piece.length)
        return np.column_stack([xs, ys])

    def end_heading(self) -> float:
        """Heading at the end of the track [rad]."""
        return self.heading0 + sum(_heading_change(p, 0.0, p.length) for p in self.pieces)

    def close(self) -> Track:
        """Change the two first adjustable straights so that the track ends where it starts.

        Raises:
            ValueError: The heading does not turn by a multiple of 2π, fewer than two
                adjustable straights are not parallel, or a straight would get negative.
        """
        turn = self.end_heading() - self.heading0
        if abs(turn / (2 * math.pi) - round(turn / (2 * math.pi))) > 1e-9:
            raise ValueError(f"a closed track must turn by 360°·k, this one turns {turn:.4f} rad")
        idx = [i for i, p in enumerate(self.pieces) if p.adjustable][:2]
        if len(idx) < 2:
            raise ValueError("closing a track needs two adjustable straights")
        headings = []
        h = self.heading0
        for i, p in enumerate(self.pieces):
            if i in idx:
                headings.append(h)
            h += _heading_change(p, 0.0, p.length)
        end = self.sample(spacing=1e9)[-1] - (self.x0, self.y0)
        u = np.array([[math.cos(a), math.sin(a)] for a in headings]).T
        delta = np.linalg.solve(u, -end)
        for i, d in zip(idx, delta, strict=True):
            new = self.pieces[i].length + float(d)
            if new <= 1.0:
                raise ValueError(f"closing needs straight {i} of length {new:.1f} m")
            self.pieces[i] = Piece(new, 0.0, 0.0, True)
        return self


def _heading_change(piece: Piece, s0: float, s1: float) -> float:
    """Heading change [rad] of ``piece`` between arc lengths ``s0`` and ``s1`` [m]."""
    slope = (piece.k1 - piece.k0) / piece.length
    return piece.k0 * (s1 - s0) + 0.5 * slope * (s1 * s1 - s0 * s0)


# --------------------------------------------------------------------------- XML


@dataclass(frozen=True)
class Edge:
    """One edge of a plain-XML network.

    Attributes:
        id: Edge id.
        src: Id of the from-node.
        dst: Id of the to-node.
        shape: Centre-line points (n, 2) [m] including both node positions.
        lanes: Number of lanes.
        speed: Speed limit [m/s].
        spread: SUMO ``spreadType``: ``"center"`` puts the lanes around the shape.
    """

    id: str
    src: str
    dst: str
    shape: np.ndarray
    lanes: int = 1
    speed: float = 30.0
    spread: str = "center"


def split_edges(
    points: np.ndarray,
    names: list[str],
    closed: bool,
    lanes: int = 1,
    speed: float = 30.0,
) -> tuple[dict[str, tuple[float, float]], list[Edge]]:
    """Cut a centre line into ``len(names)`` edges of about equal length.

    Args:
        points: Centre line (n, 2) [m]; for ``closed``, the last point equals the first.
        names: Edge ids in driving order; nodes are named ``n0``, ``n1``, ...
        closed: The last edge ends at the first node.
        lanes: Lanes per edge.
        speed: Speed limit [m/s].

    Returns:
        Node positions by id and the edges.
    """
    seg = np.hypot(*np.diff(points, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    cuts = [int(np.searchsorted(s, s[-1] * k / len(names))) for k in range(len(names) + 1)]
    cuts[-1] = len(points) - 1
    n_nodes = len(names) if closed else len(names) + 1
    nodes = {
        f"n{k}": (float(points[cuts[k]][0]), float(points[cuts[k]][1])) for k in range(n_nodes)
    }
    edges = []
    for k, name in enumerate(names):
        dst = f"n{(k + 1) % n_nodes}"
        shape = points[cuts[k] : cuts[k + 1] + 1]
        edges.append(Edge(name, f"n{k}", dst, shape, lanes, speed))
    return nodes, edges


def write_plain_xml(
    directory: Path,
    name: str,
    nodes: dict[str, tuple[float, float]],
    edges: list[Edge],
    node_attrs: dict[str, str] | None = None,
) -> None:
    """Write ``<name>.nod.xml`` and ``<name>.edg.xml`` into ``directory``.

    Args:
        directory: Target folder (created).
        name: File stem.
        nodes: Node positions [m] by id.
        edges: The edges.
        node_attrs: Extra attributes for every node, e.g. ``{"type": "priority"}``.
    """
    directory.mkdir(parents=True, exist_ok=True)
    extra = "".join(f" {k}={quoteattr(v)}" for k, v in (node_attrs or {}).items())
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<nodes>"]
    for nid, (x, y) in nodes.items():
        lines.append(f'    <node id="{nid}" x="{x:.4f}" y="{y:.4f}"{extra}/>')
    lines.append("</nodes>")
    (directory / f"{name}.nod.xml").write_text("\n".join(lines) + "\n")
    lines = ['<?xml version="1.0" encoding="UTF-8"?>', "<edges>"]
    for e in edges:
        shape = " ".join(f"{x:.4f},{y:.4f}" for x, y in e.shape)
        lines.append(
            f'    <edge id="{e.id}" from="{e.src}" to="{e.dst}" numLanes="{e.lanes}" '
            f'speed="{e.speed:.2f}" width="{LANE_WIDTH:.2f}" spreadType="{e.spread}" '
            f'shape="{shape}"/>'
        )
    lines.append("</edges>")
    (directory / f"{name}.edg.xml").write_text("\n".join(lines) + "\n")


def write_routes(
    directory: Path,
    name: str,
    route: list[str],
    vehicles: int,
    max_speed: float,
    repeat: int = 10,
) -> None:
    """Write ``<name>.rou.xml``: background vehicles circling a closed route.

    Vehicles depart at random positions and lanes; SUMO's ``--seed`` (derived from
    the env's ``np_random``) makes the draw reproducible.

    Args:
        directory: Target folder.
        name: File stem.
        route: Edge ids of one lap.
        vehicles: Number of background vehicles.
        max_speed: Their desired top speed [m/s].
        repeat: Laps of the route before a vehicle leaves the network (a long route
            makes SUMO's start slow: 1000 laps cost 0.1 s per reset, 10 laps 0.01 s).
    """
    lines = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        "<routes>",
        f'    <vType id="background" length="4.50" width="1.80" maxSpeed="{max_speed:.2f}" '
        'accel="2.6" decel="4.5" sigma="0.5" speedFactor="normc(1.0,0.1,0.8,1.2)"/>',
    ]
    # One rotation of the lap per start edge: vehicles depart spread around the loop.
    starts = sorted({i * len(route) // vehicles for i in range(vehicles)})
    for k in starts:
        edges = " ".join(route[k:] + route[:k])
        lines.append(f'    <route id="loop{k}" edges="{edges}" repeat="{repeat}"/>')
    for i in range(vehicles):
        k = i * len(route) // vehicles
        lines.append(
            f'    <vehicle id="bg{i}" type="background" route="loop{k}" depart="0" '
            'departPos="random_free" departLane="random" departSpeed="desired"/>'
        )
    lines.append("</routes>")
    (directory / f"{name}.rou.xml").write_text("\n".join(lines) + "\n")


# ---------------------------------------------------------------------- catalogue


def curvy_loop() -> Track:
    """A closed one-lane circuit of ~1.2 km: radii 25-150 m, both turn directions."""
    t = Track()
    t.straight(150, adjustable=True).turn(60, 90).straight(60)
    t.turn(25, 120).straight(40).turn(40, -60).straight(70, adjustable=True)
    t.turn(150, 60).straight(30).turn(30, 90).turn(50, -45).straight(40).turn(35, 105)
    return t.close()


def s_bends() -> Track:
    """An open road of alternating curves (radii 30-70 m), no straight longer than 50 m."""
    t = Track().straight(30)
    radii = [40, 30, 55, 35, 70, 30, 45, 60, 35, 50]
    for i, r in enumerate(radii):
        t.turn(r, 70 if i % 2 == 0 else -70, transition=8).straight(12)
    return t.straight(30)


def hairpin() -> Track:
    """An open mountain road of switchbacks with radii down to 15 m."""
    t = Track().straight(40)
    for i, r in enumerate([30, 20, 15, 18, 15]):
        t.turn(r, 180 if i % 2 == 0 else -180, transition=6).straight(45)
    return t.straight(20)


def highway_loop() -> Track:
    """A closed three-lane circuit of ~1.6 km with radii 100-200 m."""
    t = Track()
    t.straight(300, adjustable=True).turn(120, 90, transition=30).straight(100, adjustable=True)
    t.turn(200, 90, transition=30).straight(300)
    t.turn(100, 90, transition=30).straight(80).turn(150, 90, transition=30)
    return t.close()


URBAN_BLOCK = 100.0  # [m] distance between junctions of the urban grid
URBAN_SETBACK = 10.0  # [m] streets end this far from a junction's centre: larger turn radii


def urban_grid(directory: Path, name: str) -> list[str]:
    """A 4×4 grid of two-way streets; returns a closed route with left and right turns.

    Returns:
        The route's edge ids (edge ``a_b`` leads from node ``a`` to node ``b``).
    """
    n = 4
    nodes = {f"j{i}{j}": (i * URBAN_BLOCK, j * URBAN_BLOCK) for i in range(n) for j in range(n)}
    edges = []
    for i in range(n):
        for j in range(n):
            for di, dj in ((1, 0), (0, 1)):
                a, b = f"j{i}{j}", f"j{i + di}{j + dj}"
                if b not in nodes:
                    continue
                pa, pb = np.array(nodes[a]), np.array(nodes[b])
                u = (pb - pa) / URBAN_BLOCK
                pa, pb = pa + URBAN_SETBACK * u, pb - URBAN_SETBACK * u
                n_pts = int((URBAN_BLOCK - 2 * URBAN_SETBACK) / SAMPLE_SPACING) + 1
                line = np.linspace(pa, pb, n_pts)
                edges.append(Edge(f"{a}_{b}", a, b, line, 1, 13.9, "right"))
                edges.append(Edge(f"{b}_{a}", b, a, line[::-1], 1, 13.9, "right"))
    write_plain_xml(directory, name, nodes, edges, {"type": "priority"})
    # Around the blocks: right turn at j21, all other turns left (counter-clockwise lap).
    path = ["j00", "j10", "j20", "j30", "j31", "j21", "j22", "j23", "j13", "j03", "j02", "j01"]
    return [f"{a}_{b}" for a, b in zip(path, path[1:] + path[:1], strict=True)]


def write_track(
    directory: Path,
    name: str,
    track: Track,
    closed: bool,
    n_edges: int,
    lanes: int = 1,
) -> list[str]:
    """Sample ``track``, split it into edges and write its plain XML; returns the route."""
    points = track.sample()
    if closed:
        points[-1] = points[0]
    names = [f"e{k}" for k in range(n_edges)]
    nodes, edges = split_edges(points, names, closed, lanes)
    write_plain_xml(directory, name, nodes, edges, {"type": "priority"})
    return names


def generate_catalogue(root: Path = CATALOGUE_DIR) -> dict[str, list[str]]:
    """Write every catalogue source file under ``root``.

    Returns:
        The route (edge ids) of each scenario, by scenario name; they match the spec files.
    """
    routes = {
        "curvy_loop": write_track(root / "curvy_loop", "curvy_loop", curvy_loop(), True, 3),
        "s_bends": write_track(root / "s_bends", "s_bends", s_bends(), False, 3),
        "hairpin": write_track(root / "hairpin", "hairpin", hairpin(), False, 3),
        "highway_traffic": write_track(
            root / "highway_traffic", "highway_traffic", highway_loop(), True, 36, lanes=3
        ),
        "urban_grid": urban_grid(root / "urban_grid", "urban_grid"),
    }
    write_routes(root / "highway_traffic", "highway_traffic", routes["highway_traffic"], 16, 13.9)
    return routes


def main(argv: list[str] | None = None) -> None:
    """Regenerate the catalogue's XML sources (``python -m hfbench.scenarios.road.shapes``)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=CATALOGUE_DIR, help="catalogue folder")
    args = parser.parse_args(argv)
    for name, route in generate_catalogue(args.out).items():
        print(f"{name}: route {' '.join(route)}")


if __name__ == "__main__":
    main()
