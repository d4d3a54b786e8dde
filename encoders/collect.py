"""Camera frames for training the autoencoder: pure pursuit driving, perturbed.

A plain expert stays on the centre line, so its frames show one view of the road; the
policy will see the car off-centre, askew and recovering. The collector therefore
drives ``PurePursuit`` (throttle from ``SpeedKeeper``) with three perturbations:

* **lateral offsets**: every few seconds a new target offset across the drivable width
  (pure pursuit is handed the pose shifted by that offset, so it tracks a parallel line);
* **weaving**: a sinusoidal steer added, random amplitude and period per episode;
* **recoveries**: random steer pushes of a second or so, after which pure pursuit
  brings the car back (and, when it cannot, the episode ends off the road and restarts).

Each frame comes with the privileged lateral offset and heading error, for the linear
probe of ``hfbench.encoders.evaluate``.

The frames are what the ``latent`` mode encodes (``hfbench.encoders.latent.frame_source``):
the front camera's on the SUMO roads; on highway-env's scenarios (``"highway:..."``)
highway-env's own top-down view, each episode spawned at a random point of the route
(highway-env's reset puts the car on its first straight) among highway-env's traffic.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hfbench.encoders.latent import frame_source
from hfbench.oracles.controllers.pure_pursuit import PurePursuit
from hfbench.oracles.controllers.speed_keeper import SpeedKeeper
from hfbench.scenarios.common.scalar import clamp
from hfbench.scenarios.envs.driving_env import (
    OPEN_SPAWN_RESERVE,
    DrivingConfig,
    DrivingEnv,
    DrivingState,
)
from hfbench.scenarios.envs.driving_spec import load_spec
from hfbench.scenarios.envs.highway_tracks import is_highway
from hfbench.scenarios.render.camera import CameraConfig


@dataclass(frozen=True)
class CollectConfig:
    """How frames are collected.

    Attributes:
        every: Record one frame every ``every`` steps [steps], ≥ 1 (consecutive frames
            at 1 m per step are near duplicates).
        episode_steps: Steps before a fresh spawn [steps] (more spawns, more of the road).
        offset_margin: Target offsets keep this far inside the drivable edges [m].
        offset_hold: Range of steps a target offset is held [steps].
        weave_amplitude: Largest weaving steer amplitude [-] (steer command units).
        weave_period: Range of the weaving period [s].
        push_rate: Chance per step that a steer push starts [-].
        push_steer: Largest push steer command [-].
        push_steps: Range of a push's length [steps].
        spawn_lateral: Largest lateral offset at reset [m].
        spawn_heading: Largest heading offset at reset [rad].
    """

    every: int = 3
    episode_steps: int = 400
    offset_margin: float = 0.6
    offset_hold: tuple[int, int] = (30, 90)
    weave_amplitude: float = 0.25
    weave_period: tuple[float, float] = (2.0, 6.0)
    push_rate: float = 0.02
    push_steer: float = 0.6
    push_steps: tuple[int, int] = (4, 12)
    spawn_lateral: float = 1.0
    spawn_heading: float = 0.25


class FrameSet(NamedTuple):
    """Frames and their privileged labels.

    Attributes:
        frames: uint8 (N, H, W, 3).
        lateral: Lateral offset (N,) [m], positive left.
        heading_error: Heading minus road heading (N,) [rad].
        speed: (N,) [m/s].
        scenario: Index into ``names`` of each frame (N,).
        names: Scenario names.
    """

    frames: np.ndarray
    lateral: np.ndarray
    heading_error: np.ndarray
    speed: np.ndarray
    scenario: np.ndarray
    names: tuple[str, ...]

    def sha256(self) -> str:
        """Hash of frames and labels (the training-data hash in weights metadata)."""
        h = hashlib.sha256()
        for a in (self.frames, self.lateral, self.heading_error, self.speed, self.scenario):
            h.update(np.ascontiguousarray(a).tobytes())
        h.update(",".join(self.names).encode())
        return h.hexdigest()

    def subset(self, mask: np.ndarray) -> FrameSet:
        """The frames where ``mask`` (N,) is true."""
        return FrameSet(
            self.frames[mask],
            self.lateral[mask],
            self.heading_error[mask],
            self.speed[mask],
            self.scenario[mask],
            self.names,
        )


def _shifted(state: DrivingState, offset: float) -> DrivingState:
    """The state with the car moved ``offset`` [m] to the right of the road normal.

    Pure pursuit on the shifted state steers the real car onto the line ``offset`` to
    the left of the centre line.
    """
    if offset == 0.0:
        return state
    h = state.road.heading_at(state.s)
    return dataclasses.replace(
        state,
        x=state.x + offset * math.sin(h),
        y=state.y - offset * math.cos(h),
    )


def collect_scenario(
    name: str,
    frames: int,
    rng: np.random.Generator,
    camera: CameraConfig | None = None,
    config: CollectConfig | None = None,
) -> FrameSet:
    """Drive one scenario with perturbed pure pursuit and record ``frames`` frames.

    Args:
        name: Catalogue scenario, or a highway-env one (``"highway:racetrack"``).
        frames: Frames to record.
        rng: Source of all randomness (spawns, SUMO seeds, perturbations).
        camera: The camera; defaults to ``CameraConfig()``.
        config: Perturbations; defaults to ``CollectConfig()``.
    """
    cfg = config if config is not None else CollectConfig()
    camera = camera if camera is not None else CameraConfig()
    env = _driving_env(name, cfg, camera)
    source = frame_source(env)
    steer_oracle, speed_oracle = PurePursuit(), SpeedKeeper()
    road = env.road
    lo = -road.right_width + cfg.offset_margin
    hi = road.left_width - cfg.offset_margin
    dt = env.car.dt
    out = np.empty((frames, camera.height, camera.width, 3), dtype=np.uint8)
    labels = np.empty((frames, 3))
    n = 0
    try:
        while n < frames:
            seed = int(rng.integers(2**31 - 1))
            env.reset(seed=seed, options=_spawn_along_the_route(env, rng))
            amp = rng.uniform(0.0, cfg.weave_amplitude)
            omega = 2.0 * math.pi / rng.uniform(*cfg.weave_period)
            phase = rng.uniform(0.0, 2.0 * math.pi)
            offset, offset_left, push, push_left = 0.0, 0, 0.0, 0
            for t in range(cfg.episode_steps):
                state = env.privileged_state()
                if offset_left <= 0:
                    offset = rng.uniform(lo, hi) if hi > lo else 0.0
                    offset_left = int(rng.integers(*cfg.offset_hold))
                offset_left -= 1
                if push_left <= 0 and rng.random() < cfg.push_rate:
                    push = rng.uniform(-cfg.push_steer, cfg.push_steer)
                    push_left = int(rng.integers(*cfg.push_steps))
                steer = steer_oracle.steer(_shifted(state, offset))
                steer += amp * math.sin(omega * t * dt + phase)
                if push_left > 0:
                    steer += push
                    push_left -= 1
                action = np.array(
                    [clamp(steer, -1.0, 1.0), speed_oracle.throttle(state)], dtype=np.float32
                )
                _, _, terminated, truncated, _ = env.step(action)
                if t % cfg.every == 0:
                    st = env.privileged_state()
                    out[n] = source.frame(env)
                    labels[n] = (st.lateral, st.heading_error, st.speed)
                    n += 1
                    if n >= frames:
                        break
                if terminated or truncated:
                    break
    finally:
        source.close()
        env.close()
    return FrameSet(
        out,
        labels[:, 0].astype(np.float32),
        labels[:, 1].astype(np.float32),
        labels[:, 2].astype(np.float32),
        np.zeros(frames, dtype=np.int64),
        (name,),
    )


def _driving_env(name: str, config: CollectConfig, camera: CameraConfig) -> DrivingEnv:
    """The env the frames of ``name`` are collected on (spawn offsets of ``config``)."""
    env_cfg = DrivingConfig(
        spawn_lateral=config.spawn_lateral, spawn_heading=config.spawn_heading, camera=camera
    )
    if is_highway(name):
        from hfbench.scenarios.highway.adapter import HighwayDrivingEnv

        return HighwayDrivingEnv(name, dataclasses.replace(env_cfg, obs="kinematics"))
    return DrivingEnv(load_spec(name), env_cfg)


def _spawn_along_the_route(env: DrivingEnv, rng: np.random.Generator) -> dict[str, float] | None:
    """highway-env's scenarios: a random arc length [m] to spawn at, so that the frames
    cover the whole route; ``None`` on the SUMO roads, whose reset spawns anywhere."""
    if not is_highway(env.scenario.name):
        return None
    road = env.road
    end = road.length if road.closed else max(road.length - OPEN_SPAWN_RESERVE, 0.0)
    return {"s": float(rng.uniform(0.0, end))}


def collect(
    names: Sequence[str],
    frames_per_scenario: int,
    seed: int = 0,
    camera: CameraConfig | None = None,
    config: CollectConfig | None = None,
) -> FrameSet:
    """Frames of several scenarios, ``frames_per_scenario`` each, concatenated in order.

    Args:
        names: Catalogue scenarios, or highway-env ones (not both kinds: their frames differ).
        frames_per_scenario: Frames per scenario.
        seed: Seeds one ``np.random.Generator`` per scenario (scenario order does not
            change a scenario's frames).
        camera: The camera; defaults to ``CameraConfig()``.
        config: Perturbations.
    """
    parts = []
    for name in names:
        rng = np.random.default_rng([seed, *name.encode()])
        parts.append(collect_scenario(name, frames_per_scenario, rng, camera, config))
    return FrameSet(
        np.concatenate([p.frames for p in parts]),
        np.concatenate([p.lateral for p in parts]),
        np.concatenate([p.heading_error for p in parts]),
        np.concatenate([p.speed for p in parts]),
        np.concatenate([np.full(len(p.frames), k, dtype=np.int64) for k, p in enumerate(parts)]),
        tuple(names),
    )
