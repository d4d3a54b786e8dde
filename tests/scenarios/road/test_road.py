"""Road geometry on networks built with the wheel's netconvert (no mocks)."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from hfbench.scenarios.common.errors import InvalidNetwork
from hfbench.scenarios.envs.driving_spec import catalogue_names, load_spec
from hfbench.scenarios.road import shapes
from hfbench.scenarios.road.centre_line import Road
from hfbench.scenarios.sumo.network import CATALOGUE_DIR, build_network

RADIUS = 40.0  # [m]


@pytest.fixture(scope="module")
def circle(tmp_path_factory) -> Road:
    """A closed one-lane circle of radius RADIUS built by netconvert (two edges)."""
    tmp = tmp_path_factory.mktemp("circle")
    track = shapes.Track().turn(RADIUS, 180, transition=0).turn(RADIUS, 180, transition=0)
    points = track.sample()
    points[-1] = points[0]
    nodes, edges = shapes.split_edges(points, ["a", "b"], closed=True)
    shapes.write_plain_xml(tmp, "circle", nodes, edges, {"type": "priority"})
    mp = pytest.MonkeyPatch()
    mp.setenv("HFBENCH_CACHE", str(tmp / "cache"))
    try:
        net = build_network(tmp / "circle.nod.xml", tmp / "circle.edg.xml")
    finally:
        mp.undo()
    return Road.from_net(net, ["a", "b"])


def test_circle_length_and_curvature(circle: Road) -> None:
    assert circle.closed
    assert circle.length == pytest.approx(2 * math.pi * RADIUS, rel=0.01)
    # Away from the two junctions (at s = 0 and half a lap) the curvature is 1/R.
    s = np.linspace(0, circle.length, 400, endpoint=False)
    half = circle.length / 2
    far = (np.abs(s - half) > 5) & (s > 5) & (s < circle.length - 5)
    k = circle.curvature_at(s[far])
    np.testing.assert_allclose(k, 1 / RADIUS, rtol=0.02)


def test_project_known_offsets(circle: Road) -> None:
    s0 = np.array([10.0, 60.0, 130.0, 200.0, 240.0])
    offsets = np.array([-1.2, 0.5, 1.5, 0.0, -0.3])
    p = circle.point_at(s0)
    h = circle.heading_at(s0)
    normal = np.stack([-np.sin(h), np.cos(h)], axis=1)
    q = p + offsets[:, None] * normal
    s, lat, he, k = circle.project(q[:, 0], q[:, 1], h + 0.1)
    np.testing.assert_allclose(lat, offsets, atol=0.01)
    np.testing.assert_allclose(s, s0, atol=0.05 * RADIUS / (RADIUS - 1.5))
    np.testing.assert_allclose(he, 0.1, atol=0.01)
    np.testing.assert_allclose(k, 1 / RADIUS, rtol=0.02)
    # The scalar (cached local search) path agrees with the vectorised one.
    for i in range(len(s0)):
        ss, ll, hh, _ = circle.project(float(q[i, 0]), float(q[i, 1]), float(h[i] + 0.1))
        assert ss == pytest.approx(s[i], abs=1e-6)
        assert ll == pytest.approx(lat[i], abs=1e-6)
        assert hh == pytest.approx(he[i], abs=1e-6)


def test_left_is_positive_and_on_road(circle: Road) -> None:
    # Counter-clockwise circle: the centre lies to the left of the road.
    x, y = circle.point_at(5.0)
    cx, cy = circle.points.mean(axis=0)
    _, lat, _, _ = circle.project(0.9 * x + 0.1 * cx, 0.9 * y + 0.1 * cy)
    assert lat > 0
    assert circle.on_road(circle.half_width - 0.01)
    assert not circle.on_road(-circle.half_width - 0.01)


def test_closed_road_wraps(circle: Road) -> None:
    np.testing.assert_allclose(circle.point_at(12.0 + circle.length), circle.point_at(12.0))
    assert circle.heading_at(3.0 + 2 * circle.length) == pytest.approx(circle.heading_at(3.0))


def test_local_search_tracks_a_moving_point(circle: Road) -> None:
    hint = -1
    for s0 in np.arange(0.0, 2 * circle.length, 0.7):
        x, y = circle.point_at(s0)
        s, lat, hint, _ = circle.locate(float(x), float(y), hint)
        assert s == pytest.approx(s0 % circle.length, abs=0.05) or abs(s - s0 % circle.length) > (
            circle.length - 0.05
        )
        assert abs(lat) < 0.01


def test_net_offset_maps_sources_to_sumo_frame() -> None:
    spec = load_spec("curvy_loop")
    road = spec.road()
    src = ET.parse(CATALOGUE_DIR / "curvy_loop" / "curvy_loop.nod.xml").getroot()
    for node in src:
        x = float(node.get("x")) + road.net_offset[0]
        y = float(node.get("y")) + road.net_offset[1]
        _, lat, _, _ = road.project(np.array([x]), np.array([y]))
        assert abs(lat[0]) < 0.05


@pytest.mark.parametrize("name", catalogue_names())
def test_catalogue_roads(name: str) -> None:
    spec = load_spec(name)
    road = spec.road()
    assert road.closed == (name in {"curvy_loop", "highway_traffic", "urban_grid"})
    spacing = np.hypot(*np.diff(road.points, axis=0).T)
    assert spacing.min() > 0
    # No kinks: the heading never jumps by more than 0.1 rad between neighbour points.
    theta = road.heading_at(np.arange(0, road.length, 0.5))
    assert np.abs(np.diff(np.unwrap(theta))).max() < 0.1


def test_catalogue_geometry() -> None:
    def radii(name: str) -> np.ndarray:
        road = load_spec(name).road()
        k = road.curvature_at(np.arange(0, road.length, 0.5))
        return k

    k = radii("curvy_loop")
    assert 1 / k.max() == pytest.approx(25, rel=0.05) and k.min() < -0.01  # both directions
    assert 1000 <= load_spec("curvy_loop").road().length <= 1500
    assert 1 / radii("hairpin").max() == pytest.approx(15, rel=0.05)


def test_spec_routes_match_generated_sources(tmp_path) -> None:
    routes = shapes.generate_catalogue(tmp_path)
    for name, route in routes.items():
        assert list(load_spec(name).route) == route
        for src in (CATALOGUE_DIR / name).glob("*.xml"):
            assert (tmp_path / name / src.name).read_text() == src.read_text(), src.name


def test_netconvert_failure_is_invalid_network(tmp_path, monkeypatch) -> None:
    monkeypatch.setenv("HFBENCH_CACHE", str(tmp_path / "cache"))
    (tmp_path / "bad.nod.xml").write_text('<nodes><node id="a" x="0" y="0"/></nodes>')
    (tmp_path / "bad.edg.xml").write_text('<edges><edge id="e" from="a" to="zz"/></edges>')
    with pytest.raises(InvalidNetwork, match=r"bad\.edg\.xml.*Error"):
        build_network(tmp_path / "bad.nod.xml", tmp_path / "bad.edg.xml")
