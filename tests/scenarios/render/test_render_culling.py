"""The culled camera draws the same pixels as the full scene (every body, the ground drawn).

docs/design-notes.md, "Rendering only what the camera sees": the culled renderer skips the
road bodies outside the view frustum and lays a once-rendered ground under each frame; both
change no pixel where the skipped geometry could not be seen, so the frames are compared
for equality, not closeness.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_spec import load_spec
from hfbench.scenarios.render.camera import CameraConfig, RoadRenderer
from hfbench.scenarios.road.centre_line import Road

TINY = CameraConfig(renderer="tiny")  # the composite is TinyRenderer's; pin it on any machine
POSES = 40


def _poses(road: Road, n: int, seed: int) -> list[tuple[float, float, float]]:
    """Poses on and beside the road: up to 2 m off the centre line, ±0.4 rad off its heading."""
    rng = np.random.default_rng(seed)
    out = []
    for s in rng.uniform(0.0, road.length, n):
        x, y = road.point_at(float(s))
        h = float(road.heading_at(float(s)))
        off = rng.uniform(-2.0, 2.0)
        out.append(
            (float(x - off * math.sin(h)), float(y + off * math.cos(h)), h + rng.uniform(-0.4, 0.4))
        )
    return out


@pytest.fixture(scope="module", params=["curvy_loop", "urban_grid"])
def pair(request: pytest.FixtureRequest) -> tuple[Road, RoadRenderer, RoadRenderer]:
    road = load_spec(request.param).road()
    full = RoadRenderer(road, TINY, vehicles_max=3, full_scene=True)
    culled = RoadRenderer(road, TINY, vehicles_max=3)
    yield road, full, culled
    full.close()
    culled.close()


def test_culled_frames_equal_the_full_scene(pair: tuple[Road, RoadRenderer, RoadRenderer]) -> None:
    road, full, culled = pair
    drawn = []
    for pose in _poses(road, POSES, seed=0):
        np.testing.assert_array_equal(culled.render(*pose), full.render(*pose), err_msg=str(pose))
        drawn.append(culled.drawn[0] / culled.drawn[1])
    # The frustum leaves out most of the road (measured: 9 % drawn on average, 17 % at most).
    assert max(drawn) < 0.25, max(drawn)
    assert full.drawn[0] == full.drawn[1]


def test_driving_along_the_road_equals_the_full_scene(
    pair: tuple[Road, RoadRenderer, RoadRenderer],
) -> None:
    road, full, culled = pair
    for s in np.arange(0.0, 60.0, 1.5):  # consecutive frames: bodies come into view and leave
        x, y = road.point_at(float(s))
        pose = (float(x), float(y), float(road.heading_at(float(s))))
        np.testing.assert_array_equal(culled.render(*pose), full.render(*pose))


def test_traffic_is_drawn(
    pair: tuple[Road, RoadRenderer, RoadRenderer],
) -> None:
    road, full, culled = pair
    for x, y, h in _poses(road, 10, seed=1):
        ahead = np.array(
            [[x + d * math.cos(h), y + d * math.sin(h), h + 0.1, 0.0] for d in (8, 20)]
        )
        a, b = culled.render(x, y, h, ahead), full.render(x, y, h, ahead)
        np.testing.assert_array_equal(a, b)
        assert not np.array_equal(a, culled.render(x, y, h)), "a vehicle 8 m ahead is in view"


STRAIGHT = Road(np.array([[0.0, 0.0], [200.0, 0.0]]), lane_width=3.5, closed=False)


def test_parked_boxes_stay_hidden_under_the_ground() -> None:
    """Unused vehicle boxes wait 50 m under the ground at the origin; 60 m away they are in
    the lower half of the view, behind the ground, which the laid-under layer must keep."""
    full = RoadRenderer(STRAIGHT, TINY, vehicles_max=2, full_scene=True)
    culled = RoadRenderer(STRAIGHT, TINY, vehicles_max=2)
    try:
        for pose in [(-61.0, 0.0, 0.0), (-45.0, 3.0, 0.05)]:
            np.testing.assert_array_equal(culled.render(*pose), full.render(*pose))
    finally:
        full.close()
        culled.close()


def test_the_ground_is_drawn_where_its_layer_does_not_hold() -> None:
    """Far off the road the ground's edge comes within reach: it is drawn, not laid under."""
    full = RoadRenderer(STRAIGHT, TINY, full_scene=True)
    culled = RoadRenderer(STRAIGHT, TINY)
    try:
        for pose in [
            (20.0, 0.0, 0.0),
            (100.0, -280.0, 1.2),
            (100.0, -280.0, -1.5),
            (20.0, 0.5, 0.1),
        ]:
            np.testing.assert_array_equal(culled.render(*pose), full.render(*pose))
        far = culled.render(100.0, -280.0, -1.5)  # the ground's edge 20 m ahead
        assert (far == 255).all(axis=2).mean() > (culled.render(20.0, 0.0, 0.0) == 255).all(
            axis=2
        ).mean()
    finally:
        full.close()
        culled.close()
