"""The render timing study: today's culled frames equal the camera before culling, and the
study's record holds the figures it names."""

from __future__ import annotations

import numpy as np
import pytest

from hfbench.scenarios.envs.driving_spec import load_spec
from hfbench.scenarios.render.camera import CameraConfig, RoadRenderer
from hfbench.studies import render_timing


@pytest.fixture(scope="module")
def baseline() -> type:
    cls = render_timing.baseline_renderer()
    if cls is None:
        pytest.skip("not a git checkout holding BASELINE_COMMIT")
    return cls


def test_culled_frames_equal_the_camera_before_culling(baseline: type) -> None:
    road = load_spec("curvy_loop").road()
    config = CameraConfig(renderer="tiny")
    old, new = baseline(road, config), RoadRenderer(road, config)
    try:
        for pose in render_timing._lap(road)[::60]:
            np.testing.assert_array_equal(new.render(*pose), old.render(*pose))
    finally:
        old.close()
        new.close()


def test_a_short_measurement_records_rates_ratios_and_equality(
    baseline: type, monkeypatch: pytest.MonkeyPatch
) -> None:
    lap = render_timing._lap
    monkeypatch.setattr(render_timing, "_lap", lambda road: lap(road)[:20])
    monkeypatch.setattr(render_timing, "REPEATS", 1)
    result = render_timing.measure_scenario("urban_grid", baseline)
    assert result["frames"] == 20
    assert set(result["figures"]) == {
        "full_scene_frames_per_s",
        "culled_frames_per_s",
        "baseline_frames_per_s",
        "empty_scene_frames_per_s",
        "lens_tiles_frames_per_s",
    }
    assert all(v > 0 for v in result["figures"].values())
    assert set(result["ratios"]) == {
        "culled_vs_full_scene",
        "culled_vs_baseline",
        "full_scene_vs_baseline",
        "lens_tiles_share_of_culled",
        "lens_tiles_vs_baseline",
    }
    assert 0 < result["ratios"]["lens_tiles_share_of_culled"] < 1.5
    assert result["culled_frames_unequal"] == {"full_scene": 0, "baseline": 0}
    assert 0 < result["road_bodies_drawn_mean"] < result["road_bodies"]
