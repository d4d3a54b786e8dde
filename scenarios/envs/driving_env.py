"""Lane keeping on a SUMO road: the Gymnasium environment of the driving scenarios.

One step (dt = 0.1 s): the action ``[steer in -1..1, throttle in 0..1]`` gets the
throttle offset added (paper: "+0.2 added to each generated action ... for the
acceleration"; here it is added to *every* executed action, the expert's too, and
reported in ``info`` and ``DrivingState`` so an expert can compensate), the car moves
(``DrivingConfig.vehicle``: the friction-limited single track by default, or the kinematic
bicycle), the road projects its pose, libsumo moves the background traffic
(traffic scenarios only; a second traffic env of a process runs its SUMO world in a process
of its own, ``hfbench.scenarios.sumo.traffic_process``), and the reward is the speed along the road,
``speed · cos(course error) / (max_accel - min_accel)`` (paper, eq. 11, which pays the
speed itself; the course error is the heading error plus the car's sideslip, which the
kinematic model reports as 0: the two agree while the car follows the road, ≈ 1.1 per
step at 10 m/s; circling, reversing and zig-zagging earn less than driving the route). ``-100`` and
``terminated`` off the road, in a collision, facing against the road (heading error
beyond ``WRONG_WAY_ANGLE``) or after ``STALL_TIME`` without progress along the route. A
completed lap (closed routes) or reaching the end (open routes) terminates the episode as
a success, ``info["lap_completed"] = True``.

Actions and reset options must be finite and real (a ``ValueError`` otherwise, at once);
an action has exactly two values. The throttle command's range is [0, 1] on the kinematic
car and [-1, 1] on the dynamic one: offset + command, clipped to [0, 1], sets the target
speed, so a command below ``-throttle_offset`` slows the dynamic car for a curve.

Observation modes come from one factory, ``observations.observation_factory``: ``"truth"``
is ``[lateral offset [m], heading error [rad], speed [m/s], curvature [1/m] at each
preview distance]``; ``"camera"`` and ``"latent"`` are imported only when an env uses them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from hfbench.scenarios.common.scalar import clamp, wrap_angle
from hfbench.scenarios.envs.driving_spec import DrivingSpec, load_spec
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_VEHICLES
from hfbench.scenarios.envs.observations import OBSERVATION_TYPES, observation_factory
from hfbench.scenarios.render.camera_config import CameraConfig
from hfbench.scenarios.road.centre_line import Road
from hfbench.scenarios.sumo.traffic import TrafficSim, collides
from hfbench.scenarios.sumo.traffic_process import TrafficProcess, open_traffic
from hfbench.scenarios.vehicle.cars import MAX_FRICTION, VEHICLES, Car, make_car
from hfbench.scenarios.vehicle.kinematic_bicycle import BicycleParams
from hfbench.scenarios.vehicle.single_track import SingleTrackParams

OFF_ROAD_PENALTY = -100.0  # reward of the step that leaves the road (paper, Sec. 3)
END_MARGIN = 1.0  # [m] an open route is completed this close to its end
OPEN_SPAWN_RESERVE = 100.0  # [m] open routes spawn at least this far before the end
WRONG_WAY_ANGLE = 0.5 * math.pi  # [rad] facing further from the road's direction ends it
STALL_TIME = 5.0  # [s] an episode without new progress along the route for this long ends
_STALL_PROGRESS = 0.1  # [m] progress beyond the best so far that counts as new


@dataclass(frozen=True)
class DrivingConfig:
    """Configuration of a driving environment (written into every run's result).

    Attributes:
        obs: Observation mode, a key of ``observations.OBSERVATION_TYPES``: ``"truth"``
            (road-relative state), ``"camera"`` or ``"latent"``. The Gymnasium ids and
            ``hfbench run`` default to ``"latent"`` (the paper's); this class to the cheap
            ``"truth"``, which needs no renderer or encoder.
        throttle_offset: Added to every executed throttle, then clipped to [0, 1]
            (paper: +0.2 on the policy's throttle) [-].
        max_steps: Episode step limit [steps]; ``None`` takes the scenario's.
        laps: Laps that complete an episode on closed routes [-], ≥ 1.
        spawn_lateral: Largest random lateral offset at reset [m].
        spawn_heading: Largest random heading offset at reset [rad].
        spawn_speed: Speed at reset [m/s]; ``None`` takes the scenario's cruise speed.
        preview_distances: Distances ahead of the car whose road curvature the truth
            observation reports [m].
        traffic: Simulate background traffic; ``None`` follows the scenario.
        vehicle: The ego car's model: ``"dynamic"`` (single track whose tyres saturate at
            ``friction``·g, ``hfbench.scenarios.vehicle.single_track``) or ``"kinematic"``
            (the kinematic bicycle, no grip limit; the first published results). The
            highway-env adapter sets its track's own car (``"highway-kinematic"``,
            ``"highway-bicycle"``: ``highway_tracks.HIGHWAY_VEHICLES``), which a
            ``DrivingEnv`` refuses.
        friction: Road friction coefficient μ [-] of the dynamic car, in (0, 1.5]: 1.0
            dry asphalt, about 0.6 wet. The kinematic car ignores it.
        car: Constants of the kinematic bicycle (``vehicle="kinematic"``).
        single_track: Constants of the dynamic car (``vehicle="dynamic"``).
        camera: The front camera of the ``"camera"`` and ``"latent"`` modes.
        encoder: Autoencoder weights of the ``"latent"`` mode: a name in
            ``hfbench/encoders/weights/`` (``"plain"``, the paper's reconstruction-only
            autoencoder, and ``"readout"`` ship) or a ``.pt`` path.
        latent_size: Latent values the encoder must produce [-]; checked against the
            weights' metadata.
        latent_include_speed: Append the speed [m/s] to the ``"latent"`` observation.
    """

    obs: str = "truth"
    throttle_offset: float = 0.2
    max_steps: int | None = None
    laps: int = 1
    spawn_lateral: float = 0.5
    spawn_heading: float = 0.1
    spawn_speed: float | None = None
    preview_distances: tuple[float, ...] = (5.0, 10.0, 20.0, 40.0)
    traffic: bool | None = None
    vehicle: str = "dynamic"
    friction: float = 1.0
    car: BicycleParams = field(default_factory=BicycleParams)
    single_track: SingleTrackParams = field(default_factory=SingleTrackParams)
    camera: CameraConfig = field(default_factory=CameraConfig)
    encoder: str = "plain"
    latent_size: int = 32
    latent_include_speed: bool = False

    def __post_init__(self) -> None:
        """Every field checked at construction: a ``ValueError`` names the bad one."""
        _check_real("throttle_offset", self.throttle_offset, -1.0, 1.0)
        if self.max_steps is not None and not (_is_int(self.max_steps) and self.max_steps >= 1):
            raise ValueError(
                f"DrivingConfig.max_steps must be None or an int >= 1, got {self.max_steps!r}"
            )
        if not (_is_int(self.laps) and self.laps >= 1):
            raise ValueError(f"DrivingConfig.laps must be an int >= 1, got {self.laps!r}")
        _check_real("spawn_lateral", self.spawn_lateral, 0.0, 10.0)
        _check_real("spawn_heading", self.spawn_heading, 0.0, math.pi)
        if self.spawn_speed is not None:
            _check_real("spawn_speed", self.spawn_speed, 0.0, 100.0)
        if not self.preview_distances:
            raise ValueError("DrivingConfig.preview_distances must hold at least one distance")
        for distance in self.preview_distances:
            _check_real("preview_distances", distance, 0.0, 1000.0)
        if self.vehicle not in (*VEHICLES, *HIGHWAY_VEHICLES):
            raise ValueError(
                f"DrivingConfig.vehicle must be one of {', '.join(VEHICLES)}, got {self.vehicle!r}"
            )
        _check_real("friction", self.friction, 0.0, MAX_FRICTION)
        if self.friction == 0.0:
            raise ValueError("DrivingConfig.friction must be > 0")
        if not (_is_int(self.latent_size) and self.latent_size >= 1):
            raise ValueError(
                f"DrivingConfig.latent_size must be an int >= 1, got {self.latent_size!r}"
            )


@dataclass(frozen=True)
class DrivingState:
    """The privileged state of the car: everything an oracle may read.

    Attributes:
        x: Car centre x [m] (network frame, as SUMO).
        y: Car centre y [m].
        heading: Heading [rad], counter-clockwise from +x.
        speed: Speed [m/s].
        steer: Road-wheel angle applied in the last step [rad].
        s: Arc length along the route [m], in [0, road.length).
        lateral: Offset from the lane centre [m], positive left.
        heading_error: Heading minus road heading [rad].
        curvature: Road curvature at ``s`` [1/m].
        vehicles: Background vehicles (n, 4): x [m], y [m], heading [rad], speed [m/s].
        road: The route's geometry.
        dt: Step [s].
        wheelbase: [m].
        max_steer: Road-wheel angle at steer command 1 [rad].
        throttle_offset: Added to every executed throttle [-].
        cruise_speed: The scenario's cruise speed [m/s].
        friction: Road friction μ [-] (what a careful driver's speed profile respects).
        lateral_accel: The car's lateral acceleration in the last step [m/s²].
        max_speed: The car's target speed at executed throttle 1 [m/s].
        min_throttle: The lowest throttle command the env accepts [-]: 0 for the kinematic
            car, -1 for the dynamic one (so that offset + command can reach 0, a stop).
    """

    x: float
    y: float
    heading: float
    speed: float
    steer: float
    s: float
    lateral: float
    heading_error: float
    curvature: float
    vehicles: np.ndarray
    road: Road
    dt: float
    wheelbase: float
    max_steer: float
    throttle_offset: float
    cruise_speed: float
    friction: float = 1.0
    lateral_accel: float = 0.0
    max_speed: float = 50.0
    min_throttle: float = 0.0


class DrivingEnv(gym.Env):
    """Lane keeping on a route of a SUMO network.

    Args:
        spec: A ``DrivingSpec`` or a catalogue scenario name.
        config: Environment configuration: a ``DrivingConfig``, or a plain dict of its
            fields (nested dicts for ``car`` and ``camera``, lists for tuples; an unknown
            key is a ``ValueError``); defaults to ``DrivingConfig()``.
        render_mode: ``None``, ``"rgb_array"`` (``render()`` returns the chase view,
            ``hfbench.scenarios.render.chase_view``) or ``"human"`` (a pygame window, drawn at
            every reset and step).
    """

    # One frame per step of dt = 0.1 s: videos play in real time.
    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}  # noqa: RUF012
    # The ego car (``hfbench.scenarios.vehicle.cars``; highway-env's adapter puts its own
    # vehicle behind the same protocol).
    _car: Car
    # Per-episode counters (``_clear_episode``).
    _seg: int
    _steer: float
    _steps: int
    _progress: float
    _laps: int
    _collision: bool
    _wrong_way: bool
    _stalled: bool
    _best_progress: float
    _best_step: int
    _executed: tuple[float, float]

    def __init__(
        self,
        spec: DrivingSpec | str = "curvy_loop",
        config: DrivingConfig | dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        self.scenario = load_spec(spec) if isinstance(spec, str) else spec
        if isinstance(config, dict):  # highway-env's and RL Zoo's way; EnvSpec JSON keeps it
            from hfbench.scenarios.envs.config_dict import from_dict

            config = from_dict(DrivingConfig, config)
        self.config = config if config is not None else DrivingConfig()
        if self.config.obs not in OBSERVATION_TYPES:
            known = ", ".join(OBSERVATION_TYPES)
            raise ValueError(f"observation mode {self.config.obs!r} not available (have: {known})")
        if self.config.laps < 1:
            raise ValueError(f"laps must be >= 1, got {self.config.laps}")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None, rgb_array or human, got {render_mode!r}")
        self.render_mode = render_mode
        self._viewer: Any = None
        self._window: Any = None
        self.road = _cached_road(self.scenario)
        cfg = self.config
        self._car = make_car(cfg.vehicle, cfg.car, cfg.single_track, cfg.friction)
        self.car = self._car.params
        self.max_steps = self.config.max_steps or self.scenario.max_steps
        self.cruise_speed = self.scenario.cruise_speed
        traffic = self.scenario.traffic if self.config.traffic is None else self.config.traffic
        self.traffic_enabled = bool(traffic and self.scenario.route_file() is not None)
        self._sim: TrafficSim | TrafficProcess | None = None
        self._reward_scale = 1.0 / self.car.accel_range
        # The dynamic car's throttle reaches below the offset, so that a driver can slow
        # down for a curve: executed throttle 0 commands a stop (``min_throttle``).
        self.min_throttle = -1.0 if cfg.vehicle == "dynamic" else 0.0
        self.action_space = gym.spaces.Box(
            np.array([-1.0, self.min_throttle], dtype=np.float32),
            np.array([1.0, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        self._obs_model = observation_factory(self, self.config.obs)
        self.observation_space = self._obs_model.space
        self._clear_episode()
        self._set_state(0.0, 0.0, 0.0, 0.0)
        self._vehicles = np.zeros((0, 4))

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """Spawn the car at a random point of the route.

        Args:
            seed: Seeds ``self.np_random`` (and through it SUMO's ``--seed``).
            options: Optional fixed spawn: ``"s"`` [m] (open roads: before the end),
                ``"lateral"`` [m], ``"heading_offset"`` [rad], ``"speed"`` [m/s] ≥ 0.

        Raises:
            ValueError: An option is not a finite number, or out of its range.
        """
        super().reset(seed=seed)
        rng = self.np_random
        options = options or {}
        cfg, road = self.config, self.road
        if road.closed:
            s0 = rng.uniform(0.0, road.length)
        else:
            s0 = rng.uniform(0.0, max(road.length - OPEN_SPAWN_RESERVE, 0.0))
        lat0 = rng.uniform(-cfg.spawn_lateral, cfg.spawn_lateral)
        dh = rng.uniform(-cfg.spawn_heading, cfg.spawn_heading)
        sumo_seed = int(rng.integers(0, 2**31 - 1))
        s0 = finite_option(options, "s", s0)
        lat0 = finite_option(options, "lateral", lat0)
        dh = finite_option(options, "heading_offset", dh)
        speed = self._spawn_speed(options)
        self._check_spawn_s(s0)

        s0 = float(road.wrap_s(s0))
        px, py = road.point_at(s0)
        h = road.heading_at(s0)
        x, y = px - lat0 * math.sin(h), py + lat0 * math.cos(h)
        self._clear_episode()
        self._car.place(float(x), float(y), float(wrap_angle(h + dh)), speed)
        self._set_state(float(x), float(y), float(wrap_angle(h + dh)), speed)
        routes = self.scenario.route_file()
        if self.traffic_enabled and routes is not None:
            if self._sim is None:  # libsumo's one simulation per process: the rest in theirs
                self._sim = open_traffic(
                    self.scenario.net_file(),
                    routes,
                    self.scenario.route,
                    self.car.dt,
                    self.car.length,
                    self.car.width,
                )
            self._vehicles = self._sim.reset(sumo_seed, self._x, self._y, self._heading, speed)
        if self.render_mode == "human":
            self.render()
        return self._obs_model.observe(self), self._info(False)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Apply ``[steer, throttle]``; see the module docstring for reward and ends.

        Raises:
            ValueError: ``action`` is not two finite numbers.
        """
        steer_cmd, throttle = finite_action(action)
        steer_cmd = clamp(steer_cmd, -1.0, 1.0)
        throttle = clamp(throttle, self.min_throttle, 1.0)
        throttle = clamp(throttle + self.config.throttle_offset, 0.0, 1.0)
        self._executed = (steer_cmd, throttle)
        self._move(steer_cmd, throttle)
        lap_completed = self._goal_reached()
        failed = self._failed()
        reward = OFF_ROAD_PENALTY if failed else self._reward()
        terminated = failed or lap_completed
        truncated = not terminated and self._steps >= self.max_steps
        if self.render_mode == "human":
            self.render()
        info = self._info(lap_completed and not failed)
        return self._obs_model.observe(self), reward, terminated, truncated, info

    # ------------------------------------------------------------------ step hooks

    def _move(self, steer_cmd: float, throttle: float) -> None:
        """Physics: the car, its projection on the road, progress, traffic, collision."""
        car = self._car
        car.step(steer_cmd, throttle)
        s_prev = self._s
        self._set_state(car.x, car.y, car.heading, car.speed)
        self._steer = car.steer
        if self._sim is not None:
            self._vehicles = self._sim.step(car.x, car.y, car.heading, car.speed)
            self._collision = collides(
                car.x, car.y, car.heading, self._vehicles, self.car.length, self.car.width
            )
        self._count_progress(s_prev)

    def _count_progress(self, s_prev: float) -> None:
        """After a step from arc length ``s_prev`` [m]: progress along the route (across a
        closed route's seam), the step count, and the wrong-way and stall ends."""
        road = self.road
        ds = self._s - s_prev
        if road.closed:
            half = 0.5 * road.length
            ds = ds - road.length if ds > half else (ds + road.length if ds < -half else ds)
        self._progress += ds
        self._steps += 1
        if self._progress > self._best_progress + _STALL_PROGRESS:
            self._best_progress, self._best_step = self._progress, self._steps
        self._wrong_way = abs(self._heading_error) > WRONG_WAY_ANGLE
        self._stalled = (self._steps - self._best_step) * self.car.dt >= STALL_TIME

    def _goal_reached(self) -> bool:
        """A completed lap (closed routes: ``config.laps`` of them) or the route's end."""
        road = self.road
        if road.closed:
            self._laps = max(self._laps, int(self._progress // road.length))
            return self._laps >= self.config.laps
        return self._s >= road.length - END_MARGIN

    def _failed(self) -> bool:
        """Off the road, in a collision, facing the wrong way or stalled: -100 and the end."""
        return not self._on_road or self._collision or self._wrong_way or self._stalled

    def _reward(self) -> float:
        """The speed along the road: the paper's reward while the car follows it."""
        course_error = self._heading_error + self._car.sideslip
        return self._car.speed * math.cos(course_error) * self._reward_scale

    def render(self) -> np.ndarray | None:
        """The chase view (``rgb_array``: RGB (320, 480, 3) uint8) or a window (``human``)."""
        if self.render_mode is None:
            return None
        if self._viewer is None:
            from hfbench.scenarios.render.chase_view import ChaseView

            self._viewer = ChaseView(self)
        frame = self._viewer.draw(self._steps * self.car.dt, self._laps)
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            from hfbench.scenarios.render.chase_view import ChaseWindow

            self._window = ChaseWindow(f"hfbench {self.scenario.name}", self.metadata["render_fps"])
        self._window.show(frame)
        return None

    def close(self) -> None:
        """Close the SUMO simulation (frees libsumo), the observation model and the viewer."""
        for viewer in (self._viewer, self._window):
            if viewer is not None:
                viewer.close()
        self._viewer = self._window = None
        if self._sim is not None:
            self._sim.close()
            self._sim = None
        closer = getattr(self._obs_model, "close", None)
        if closer is not None:
            closer()

    # ------------------------------------------------------------------ state

    def _spawn_speed(self, options: dict[str, Any]) -> float:
        """The reset option ``"speed"`` [m/s], else ``config.spawn_speed``, else the cruise
        speed.

        Raises:
            ValueError: Not a finite number in [0, the car's top speed].
        """
        speed = options.get("speed", self.config.spawn_speed)
        speed = self.cruise_speed if speed is None else finite_option({"speed": speed}, "speed", 0)
        if not 0.0 <= speed <= self.car.max_speed:
            raise ValueError(
                f"reset option speed must lie in [0, {self.car.max_speed}] m/s, got {speed}"
            )
        return speed

    def _check_spawn_s(self, s0: float) -> None:
        """A spawn at arc length ``s0`` [m] must lie before an open road's end.

        Raises:
            ValueError: ``s0`` outside [0, length - ``END_MARGIN``) on an open road.
        """
        road = self.road
        if not road.closed and not 0.0 <= s0 < road.length - END_MARGIN:
            # Beyond the end, the first step would count as reaching it: a free success.
            raise ValueError(
                f"reset option s must lie in [0, {road.length - END_MARGIN:.1f}) m on this "
                f"open road, got {s0}"
            )

    def _clear_episode(self) -> None:
        """Zero the per-episode counters and the projection hint."""
        self._seg = -1
        self._steer = 0.0
        self._steps = 0
        self._progress = 0.0
        self._laps = 0
        self._collision = False
        self._wrong_way = False
        self._stalled = False
        self._best_progress = 0.0
        self._best_step = 0
        self._executed = (0.0, 0.0)

    def _set_state(self, x: float, y: float, heading: float, speed: float) -> None:
        self._x, self._y, self._heading, self._speed = x, y, heading, speed
        s, lat, seg, t = self.road.locate(x, y, self._seg)
        self._seg = seg
        self._s, self._lateral = s, lat
        self._heading_error = float(wrap_angle(heading - self.road.heading_fast(seg, t)))
        self._on_road = -self.road.right_width <= lat <= self.road.left_width

    def _info(self, lap_completed: bool) -> dict[str, Any]:
        return {
            "s": self._s,
            "progress": self._progress,
            "laps": self._laps,
            "on_road": self._on_road,
            "collision": self._collision,
            "wrong_way": self._wrong_way,
            "stalled": self._stalled,
            "lap_completed": lap_completed,
            "pose": (self._x, self._y),
            "lateral": self._lateral,
            "lateral_accel": self._car.lateral_accel,
            "executed_action": self._executed,
            "throttle_offset": self.config.throttle_offset,
        }

    def privileged_state(self) -> DrivingState:
        """The truth about the car and road, for oracles (never seen by the policy)."""
        return DrivingState(
            x=self._x,
            y=self._y,
            heading=self._heading,
            speed=self._speed,
            steer=self._steer,
            s=self._s,
            lateral=self._lateral,
            heading_error=self._heading_error,
            curvature=self.road.curvature_fast(self._s),
            vehicles=self._vehicles.copy(),
            road=self.road,
            dt=self.car.dt,
            wheelbase=self.car.wheelbase,
            max_steer=self.car.max_steer,
            throttle_offset=self.config.throttle_offset,
            cruise_speed=self.cruise_speed,
            friction=self.config.friction if self.config.vehicle == "dynamic" else math.inf,
            lateral_accel=self._car.lateral_accel,
            max_speed=self.car.max_speed,
            min_throttle=self.min_throttle,
        )

    @property
    def traffic(self) -> TrafficSim | TrafficProcess | None:
        """The SUMO coupling, ``None`` without traffic (or before the first reset): in this
        process, or in one of its own where another env of this process holds libsumo."""
        return self._sim


def _is_int(value: Any) -> bool:
    """An integer that is not a bool."""
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


def _check_real(name: str, value: Any, low: float, high: float) -> None:
    """``value`` is a finite real number in [low, high].

    Raises:
        ValueError: Naming ``DrivingConfig.<name>``.
    """
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise ValueError(f"DrivingConfig.{name} must be a real number, got {value!r}")
    if not (math.isfinite(value) and low <= value <= high):
        raise ValueError(f"DrivingConfig.{name} must be finite and in [{low}, {high}], got {value}")


def finite_action(action: Any) -> tuple[float, float]:
    """``(steer, throttle)`` of an action of shape (2,).

    Raises:
        ValueError: Not exactly two values, or a value that is not finite.
    """
    if np.iscomplexobj(action):
        raise ValueError("action must be real, got complex values")
    try:
        if getattr(action, "ndim", 1) != 1:
            raise ValueError
        steer, throttle = action
        steer, throttle = float(steer), float(throttle)
    except (TypeError, ValueError):
        shape = np.shape(action) if not isinstance(action, str) else "a string"
        raise ValueError(f"action must be [steer, throttle], shape (2,); got {shape}") from None
    if not (math.isfinite(steer) and math.isfinite(throttle)):
        raise ValueError(f"action must be finite, got [{steer}, {throttle}]")
    return steer, throttle


def finite_option(options: dict[str, Any], key: str, default: float) -> float:
    """``options[key]`` (or ``default`` if absent) as a finite float.

    Raises:
        ValueError: The value is not a finite number.
    """
    value = options.get(key, default)
    if np.iscomplexobj(value):
        raise ValueError(f"reset option {key} must be a real number, got {value!r}")
    try:
        value = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"reset option {key} must be a number, got {value!r}") from None
    if not math.isfinite(value):
        raise ValueError(f"reset option {key} must be finite, got {value}")
    return value


_ROADS: dict[tuple, Road] = {}


def _cached_road(spec: DrivingSpec) -> Road:
    """One ``Road`` per (network, route, lane), shared by envs (it is read-only for them)."""
    net = spec.net_file()
    stat = net.stat()  # user networks may change on disk; built ones are content-addressed
    key = (str(net), stat.st_mtime_ns, stat.st_size, spec.route, spec.lane_index, spec.vclass)
    if key not in _ROADS:
        _ROADS[key] = spec.road()
    return _ROADS[key]
