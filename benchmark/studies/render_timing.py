"""Frames/s of the front camera, full scene against culled, side by side in one process.

``python -m hfbench.studies.render_timing [FILE]`` writes the figures behind
docs/design-notes.md, "Rendering only what the camera sees": 64 × 64 TinyRenderer frames of
one lap of ``curvy_loop`` and of ``urban_grid`` (a frame per metre of centre line, the car
on it and heading along it, as ``hfbench perf`` renders), drawn by the full scene
(``RoadRenderer(full_scene=True)``: every body, the ground included), by the culled default,
and by the renderer of ``BASELINE_COMMIT`` (the code before culling, read from git where
this is a checkout), beside pybullet's frame of an empty scene (the floor) and the culled
renderer drawing only the road bodies under the lens (the part of a frame that culling
leaves: ``lens_tiles``, its frames are not the camera's). Each round
renders the lap with every renderer in turn; a renderer's figure is its best of ``REPEATS``
rounds, so a load that comes and goes slows all of them alike. Every culled frame is also
compared with the full scene's and the baseline's.
"""

from __future__ import annotations

import importlib.util
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.records.provenance import provenance
from hfbench.studies.study_output import write_result

SCENARIOS = ("curvy_loop", "urban_grid")
REPEATS = 3  # best of: the machine is shared
# The last commit whose camera drew the whole road (chunk culling by distance only) and
# the ground in every frame.
BASELINE_COMMIT = "bd41f950655c7bac0a4b6854e974c6bdb3e2a32e"


def baseline_renderer() -> type | None:
    """``RoadRenderer`` of ``BASELINE_COMMIT``'s camera module, or None where git or the
    commit is missing (an installed copy, a shallow clone)."""
    root = Path(__file__).resolve().parents[2]
    try:
        out = subprocess.run(
            ["git", "-C", str(root), "show", f"{BASELINE_COMMIT}:scenarios/render/camera.py"],
            capture_output=True,
            text=True,
            timeout=10,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if out.returncode != 0:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "camera_baseline.py"
        path.write_text(out.stdout)
        spec = importlib.util.spec_from_file_location("hfbench_camera_baseline", path)
        if spec is None or spec.loader is None:
            return None
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    return module.RoadRenderer


class EmptyScene:
    """pybullet's cost of a frame with nothing to draw (clearing, flipping and copying the
    image): the floor under any scene's frame at this camera."""

    def __init__(self, config: Any) -> None:
        import pybullet as p

        from hfbench.scenarios.render.camera import NEAR

        self._p, self.config = p, config
        self.client = p.connect(p.DIRECT)
        self._projection = p.computeProjectionMatrixFOV(
            config.fov, config.width / config.height, NEAR, config.far, physicsClientId=self.client
        )

    def render(self, x: float, y: float, heading: float) -> None:
        p, cfg = self._p, self.config
        view = p.computeViewMatrix(
            [x, y, cfg.elevation],
            [x + np.cos(heading), y + np.sin(heading), cfg.elevation - 0.3],
            [0.0, 0.0, 1.0],
            physicsClientId=self.client,
        )
        p.getCameraImage(
            cfg.width,
            cfg.height,
            view,
            self._projection,
            shadow=0,
            renderer=p.ER_TINY_RENDERER,
            flags=p.ER_NO_SEGMENTATION_MASK,
            physicsClientId=self.client,
        )

    def close(self) -> None:
        self._p.disconnect(physicsClientId=self.client)


def lens_tiles_renderer(road: Any, config: Any) -> Any:
    """The culled renderer drawing only the road bodies whose bounding circle holds the
    lens: the tile under the car, whose triangles cross the lens's plane (TinyRenderer
    clips them, and their screen boxes span most of the image) and cover the bottom of
    every frame. Its frames miss the road farther ahead; its rate bounds the culled
    renderer's from above while those triangles are drawn unchanged."""
    from hfbench.scenarios.render.camera import RoadRenderer

    class _LensTiles(RoadRenderer):
        def _cull(self, ex: float, ey: float, ch: float, sh: float) -> None:
            holds = np.hypot(self._centre[:, 0] - ex, self._centre[:, 1] - ey) < self._radius
            for k in np.flatnonzero(holds != self._shown).tolist():
                self._show(*self._bodies[k], bool(holds[k]))
            self._shown = holds

    return _LensTiles(road, config)


def _lap(road: Any) -> list[tuple[float, float, float]]:
    """Poses a metre apart along the centre line: x [m], y [m], heading [rad]."""
    s = np.arange(0.0, road.length, 1.0)
    xy = np.asarray(road.point_at(s))
    heading = np.asarray(road.heading_at(s))
    return [(float(x), float(y), float(h)) for (x, y), h in zip(xy, heading, strict=True)]


def _seconds(renderer: Any, poses: list[tuple[float, float, float]]) -> float:
    """Wall time [s] of rendering every pose once."""
    start = time.perf_counter()
    for pose in poses:
        renderer.render(*pose)
    return time.perf_counter() - start


def measure_scenario(scenario: str, baseline: type | None) -> dict[str, Any]:
    """Frames/s of each renderer on one lap of ``scenario``, their ratios and the equality."""
    from hfbench.scenarios.envs.driving_spec import load_spec
    from hfbench.scenarios.render.camera import CameraConfig, RoadRenderer

    road = load_spec(scenario).road()
    config = CameraConfig(renderer="tiny")
    renderers: dict[str, Any] = {
        "full_scene": RoadRenderer(road, config, full_scene=True),
        "culled": RoadRenderer(road, config),
    }
    if baseline is not None:
        renderers["baseline"] = baseline(road, config)
    poses = _lap(road)
    unequal = {name: 0 for name in renderers if name != "culled"}
    renderers["empty_scene"] = EmptyScene(config)
    renderers["lens_tiles"] = lens_tiles_renderer(road, config)
    drawn = []
    for pose in poses:
        frame = renderers["culled"].render(*pose)
        drawn.append(renderers["culled"].drawn[0])
        for name in unequal:
            unequal[name] += int(not np.array_equal(frame, renderers[name].render(*pose)))
    best = dict.fromkeys(renderers, float("inf"))
    for _ in range(REPEATS):
        for name, renderer in renderers.items():
            best[name] = min(best[name], _seconds(renderer, poses))
    figures = {f"{name}_frames_per_s": len(poses) / best[name] for name in renderers}
    ratios = {
        "culled_vs_full_scene": best["full_scene"] / best["culled"],
        "lens_tiles_share_of_culled": best["lens_tiles"] / best["culled"],
    }
    if "baseline" in best:
        ratios["culled_vs_baseline"] = best["baseline"] / best["culled"]
        ratios["full_scene_vs_baseline"] = best["baseline"] / best["full_scene"]
        ratios["lens_tiles_vs_baseline"] = best["baseline"] / best["lens_tiles"]
    bodies = renderers["culled"].drawn[1]
    for renderer in renderers.values():
        renderer.close()
    return {
        "frames": len(poses),
        "figures": figures,
        "ratios": ratios,
        "culled_frames_unequal": unequal,
        "road_bodies": bodies,
        "road_bodies_drawn_mean": float(np.mean(drawn)),
    }


def measure() -> dict[str, Any]:
    """Every scenario's figures, with the machine they were measured on."""
    baseline = baseline_renderer()
    return {
        "what": "Front camera frames/s, 64 x 64 TinyRenderer, one lap a frame per metre of "
        f"centre line; best of {REPEATS} rounds, the renderers interleaved in each round, one "
        "process; full_scene draws every body and the ground, culled is the default, baseline "
        f"is the camera of commit {BASELINE_COMMIT[:12]} (before culling), empty_scene is a "
        "pybullet frame of nothing at the same camera (clear, flip and copy: the floor), "
        "lens_tiles is the culled renderer drawing only the road bodies whose bounding circle "
        "holds the lens (the triangles TinyRenderer clips at the lens's plane; not the "
        "camera's frames): lens_tiles_vs_baseline is the most the culled frame could gain "
        "over the baseline while those triangles are drawn unchanged",
        "baseline_commit": BASELINE_COMMIT if baseline is not None else None,
        "scenarios": {name: measure_scenario(name, baseline) for name in SCENARIOS},
        **provenance(),
    }


def main(argv: list[str]) -> int:
    """Measure and write FILE (default: print)."""
    return write_result(measure(), argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
