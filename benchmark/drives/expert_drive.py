"""The simulated human drives a scenario alone (no learning): ``hfbench drive``'s library.

Shows what feedback the agent would get: the expert of one oracle × channel × encoding
drives ``laps`` laps of a catalogue scenario or of any user network and ``DriveResult``
holds laps completed, off-road events, lap times [s], peak lateral acceleration [m/s²],
mean absolute lateral offset [m] and mean speed [m/s], on the car and road friction of
the env config (``DrivingConfig.vehicle``, ``friction``).

Closed routes drive one episode of ``laps`` laps from a random spawn. Open routes
(``s_bends``, ``hairpin``) have no laps (``DrivingEnv`` ends their episode at the road's
end), so a "lap" there is one pass from the start of the road (random lateral and
heading offset) to its end, and ``laps = N`` drives N passes. Leaving the road (or a
collision, or the step limit) ends an episode; the drive then respawns for the laps
still to go, and gives up after ``laps`` such failures.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hfbench.oracles.experts.driving_expert import DrivingExpert, make_driving_expert
from hfbench.oracles.human_model.levels import LEVELS, load_level
from hfbench.protocol.seeds import expert_rng
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.envs.driving_spec import DrivingSpec, load_spec, spec_from_net
from hfbench.scenarios.envs.highway_tracks import highway_track, is_highway
from hfbench.scenarios.sumo.lane_route import DEFAULT_VCLASS
from hfbench.scenarios.vehicle.single_track import GRAVITY

if TYPE_CHECKING:
    from hfbench.encoders.latent import FrameSource

StepHook = Callable[[DrivingEnv], None]
"""Called with the env after the reset and after every step (e.g. a video recorder)."""


@dataclass(frozen=True)
class DriveResult:
    """What one drive measured.

    Attributes:
        scenario: Scenario name.
        vehicle: The car model (``DrivingConfig.vehicle``).
        friction: Road friction μ [-] (the kinematic car ignores it).
        oracle: ``lqr`` or ``pure_pursuit``.
        channel: ``steer`` or ``head``.
        encoding: ``continuous`` or ``discrete``.
        seed: Seed of the spawns and the expert's noise.
        laps_requested: ``--laps``.
        laps_completed: Laps (closed routes) or passes to the end (open routes) driven.
        off_road_events: Episodes ended by leaving the road.
        collisions: Episodes ended by hitting a background vehicle.
        truncations: Episodes ended by the step limit.
        steps: Env steps driven [steps of dt].
        mean_abs_lateral: Mean absolute offset from the lane centre over all steps [m].
        max_abs_lateral: Largest absolute offset [m].
        mean_speed: Mean speed over all steps [m/s].
        lap_times: Time of each completed lap or pass, from its episode's start [s]
            (laps after the first of one episode: from the previous lap's end).
        peak_lateral_accel: Largest |lateral acceleration| over all steps [m/s²].
        grip_limit: μ g [m/s²] of the dynamic car; None for the kinematic car.
        channel_profile: The simulated human's quality level (``--channel-profile``).
    """

    scenario: str
    vehicle: str
    friction: float
    oracle: str
    channel: str
    encoding: str
    seed: int
    laps_requested: int
    laps_completed: int
    off_road_events: int
    collisions: int
    truncations: int
    steps: int
    mean_abs_lateral: float
    max_abs_lateral: float
    mean_speed: float
    lap_times: list[float]
    peak_lateral_accel: float
    grip_limit: float | None
    channel_profile: str = LEVELS[0]


@dataclass
class DriveLog:
    """What ``drive`` counted and recorded.

    Attributes:
        laps_completed: Laps (closed routes) or passes (open routes) driven.
        off_road_events: Episodes ended by leaving the road (or facing the wrong way, or
            stalling).
        collisions: Episodes ended by hitting a background vehicle.
        truncations: Episodes ended by the step limit.
        lateral: |lateral offset| per step [m].
        speed: Speed per step [m/s].
        lateral_accel: |lateral acceleration| per step [m/s²].
        lap_steps: Steps of each completed lap or pass.
    """

    laps_completed: int = 0
    off_road_events: int = 0
    collisions: int = 0
    truncations: int = 0
    lateral: list[float] = field(default_factory=list)
    speed: list[float] = field(default_factory=list)
    lateral_accel: list[float] = field(default_factory=list)
    lap_steps: list[int] = field(default_factory=list)


def drive(
    spec: DrivingSpec,
    expert: DrivingExpert,
    laps: int,
    seed: int,
    on_step: StepHook | None = None,
    config: DrivingConfig | None = None,
) -> DriveLog:
    """Drive ``laps`` laps with ``expert`` (see the module docstring for open routes).

    Args:
        spec: The scenario.
        expert: The driver; reset with its own generator at each episode start.
        laps: Laps (closed routes) or passes (open routes) to drive, ≥ 1.
        seed: Seeds the first spawn and the expert's noise.
        on_step: Optional hook called after the reset and every step.
        config: Env config to start from (``laps`` and ``max_steps`` are set here).

    Returns:
        The counts and per-step records of the drive.
    """
    base = config if config is not None else DrivingConfig()
    probe = driving_env_of(spec, base)
    closed = probe.road.closed
    probe.close()
    per_episode = laps if closed else 1
    cfg = replace(
        base, laps=per_episode, max_steps=(base.max_steps or spec.max_steps) * per_episode
    )
    env = driving_env_of(spec, cfg)
    rng = expert_rng(seed)  # the trainer's expert generator
    log = DriveLog()
    episode_seed: int | None = seed
    try:
        while (
            log.laps_completed < laps
            and log.off_road_events + log.collisions + log.truncations < laps
        ):
            options = None if closed else {"s": 0.0}
            env.reset(seed=episode_seed, options=options)
            episode_seed = None  # later episodes continue the env's generator
            expert.reset(rng)
            if on_step is not None:
                on_step(env)
            before = log.laps_completed
            lap_start = 0
            for step in range(1, env.max_steps + 2):
                _, _, terminated, truncated, info = env.step(expert.act(env))
                state = env.privileged_state()
                log.lateral.append(abs(state.lateral))
                log.speed.append(state.speed)
                log.lateral_accel.append(abs(state.lateral_accel))
                if on_step is not None:
                    on_step(env)
                done = before + (info["laps"] if closed else int(info["lap_completed"]))
                if done > log.laps_completed:
                    log.lap_steps.extend([step - lap_start] * (done - log.laps_completed))
                    lap_start = step
                log.laps_completed = done
                if log.laps_completed >= laps or info["lap_completed"]:
                    break
                if terminated:
                    if info["collision"]:
                        log.collisions += 1
                    else:
                        log.off_road_events += 1
                    break
                if truncated:
                    log.truncations += 1
                    break
    finally:
        env.close()
    return log


def driving_env_of(spec: DrivingSpec, config: DrivingConfig) -> DrivingEnv:
    """The driving env of ``spec``: a SUMO road's ``DrivingEnv``, or a highway-env
    scenario's adapter (``hfbench.scenarios.highway.adapter``)."""
    if is_highway(spec.name):
        from hfbench.scenarios.highway.adapter import HighwayDrivingEnv

        return HighwayDrivingEnv(spec.name, config)
    return DrivingEnv(spec, config)


def drive_spec(
    scenario: str | None = None,
    net: Path | None = None,
    route: Sequence[str] = (),
    vclass: str = DEFAULT_VCLASS,
) -> DrivingSpec:
    """The spec to drive: a catalogue ``scenario`` or a user network ``net`` (exactly one).

    Args:
        scenario: Catalogue scenario name.
        net: A SUMO ``.net.xml``.
        route: Edge ids of the route on ``net``; empty = chosen (the longest loop).
        vclass: SUMO vehicle class whose lanes the car may use on ``net``.

    Raises:
        UserError: Neither or both given, ``route`` or ``vclass`` with a catalogue
            scenario, an unknown scenario, or an unusable network.
    """
    if scenario is not None and net is None:
        if route or vclass != DEFAULT_VCLASS:
            raise UserError("--route and --vclass apply to --net only")
        return highway_track(scenario).spec() if is_highway(scenario) else load_spec(scenario)
    if net is not None and scenario is None:
        return spec_from_net(net, list(route) or None, vclass)
    raise UserError("give exactly one of a catalogue scenario and a network file")


def run_drive(
    spec: DrivingSpec | str,
    oracle: str = "lqr",
    channel: str = "steer",
    encoding: str = "continuous",
    laps: int = 1,
    seed: int = 0,
    on_step: StepHook | None = None,
    config: DrivingConfig | None = None,
    channel_profile: str = LEVELS[0],
) -> DriveResult:
    """Build the expert, drive, and summarise.

    Args:
        spec: The scenario, or a catalogue scenario's name.
        oracle: ``lqr`` or ``pure_pursuit``.
        channel: ``steer`` or ``head``.
        encoding: ``continuous`` or ``discrete``.
        laps: Laps (closed routes) or passes (open routes), ≥ 1.
        seed: Seeds the spawns and the expert's noise.
        on_step: Optional hook called after the reset and every step.
        config: The env config (car, friction); defaults to ``DrivingConfig()``.
        channel_profile: The simulated human's shipped quality level (``expert``,
            ``typical``, ``novice``: ``hfbench.oracles.human_model.levels``).

    Raises:
        ScenarioNotFound: ``spec`` names no driving scenario of the catalogue.
        ValueError: Unknown ``channel_profile``.
    """
    if isinstance(spec, str):
        spec = drive_spec(spec)
    cfg = config if config is not None else DrivingConfig()
    if is_highway(spec.name):  # highway-env's own car (``HighwayTrack.vehicle``)
        cfg = replace(cfg, vehicle=highway_track(spec.name).vehicle, friction=1.0)
    level = load_level(channel_profile)
    expert = make_driving_expert(
        channel, encoding, oracle, steer_config=level.steer, head_config=level.head
    )
    log = drive(spec, expert, laps, seed, on_step, cfg)
    dt = cfg.single_track.dt if cfg.vehicle == "dynamic" else cfg.car.dt
    return DriveResult(
        scenario=spec.name,
        vehicle=cfg.vehicle,
        friction=cfg.friction,
        oracle=oracle,
        channel=channel,
        encoding=encoding,
        seed=seed,
        laps_requested=laps,
        laps_completed=log.laps_completed,
        off_road_events=log.off_road_events,
        collisions=log.collisions,
        truncations=log.truncations,
        steps=len(log.lateral),
        mean_abs_lateral=float(np.mean(log.lateral)) if log.lateral else 0.0,
        max_abs_lateral=float(np.max(log.lateral)) if log.lateral else 0.0,
        mean_speed=float(np.mean(log.speed)) if log.speed else 0.0,
        lap_times=[round(n * dt, 3) for n in log.lap_steps],
        peak_lateral_accel=float(np.max(log.lateral_accel)) if log.lateral_accel else 0.0,
        grip_limit=cfg.friction * GRAVITY if cfg.vehicle == "dynamic" else None,
        channel_profile=channel_profile,
    )


class FrameRecorder:
    """Records the latent mode's frame at every step of a drive (an ``on_step`` hook): the
    front camera on the SUMO roads, highway-env's top-down view on its scenarios
    (``encoders.latent.frame_source``)."""

    def __init__(self) -> None:
        self.frames: list[np.ndarray] = []
        self._source: FrameSource | None = None
        self.weights: str | None = None  # the scenario's default_weights, once it drew

    def __call__(self, env: Any) -> None:
        """Draw the env's current state."""
        from hfbench.encoders.autoencoder import default_weights
        from hfbench.encoders.latent import frame_source

        if self._source is None:
            self._source = frame_source(env)
            self.weights = default_weights(env.scenario.name)
        self.frames.append(self._source.frame(env))

    def write(self, path: Path) -> None:
        """The recorded frames beside the reconstructions of the weights trained on them
        (``encoders.autoencoder.default_weights``), as an mp4."""
        from hfbench.drives.frames import write_video
        from hfbench.encoders.autoencoder import load_encoder

        frames = np.stack(self.frames)
        encoder = load_encoder(self.weights) if self.weights else load_encoder()
        write_video(path, frames, encoder.reconstruct(frames), scale=4)
        if self._source is not None:
            self._source.close()
