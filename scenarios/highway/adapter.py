"""highway-env's scenarios behind the suite's driving-env surface: an adapter, not a fork.

``HighwayDrivingEnv`` holds one unmodified highway-env env (``racetrack-v1``,
``lane-keeping-v0``: ``hfbench.scenarios.envs.highway_tracks``) and answers what the
suite's ``DrivingEnv`` answers, so that the trainers, the experts, the watch view and
the observation models use it unchanged:

* ``privileged_state()`` is a ``DrivingState`` computed on highway-env's own lanes
  (``lane_route.LaneRoute``: ``local_coordinates``, ``heading_at``, ``position``); the
  pure-pursuit and LQR oracles, the speed keeper and the human-like channels read it;
* the action is the suite's ``[steer in -1..1, throttle in 0..1]``, the paper's +0.2 added
  to the throttle. The steer sets highway-env's front-wheel angle, ``steer · π/4`` (its
  own range); the executed throttle commands a target speed ``throttle · max_speed``
  tracked as by the suite's kinematic bicycle (``speed_gain``, acceleration clipped to
  [-6, 3] m/s²), and that acceleration goes to highway-env;
* the car is highway-env's kinematic ``Vehicle``: the same equations as the suite's
  ``--vehicle kinematic`` (slip ``β = atan(tan δ / 2)`` at the centre, yaw rate
  ``v sin β / (L / 2)``, explicit Euler at dt = 0.1 s), with highway-env's 5 m length as
  wheelbase; no grip limit, so the friction-limited default car's speed choice never
  arises here (``DrivingConfig.vehicle`` is recorded as ``"kinematic"``);
* the reward is the suite's: speed along the lane over the acceleration range,
  ``speed · cos(heading error) / 9``, and ``-100`` with the end of the episode when
  highway-env says the car crashed or left the road (``vehicle.crashed``,
  ``vehicle.on_road``), or when it faces the wrong way or stalls (the suite's
  ``WRONG_WAY_ANGLE``, ``STALL_TIME``). A lap (racetrack) or the road's end (lane keeping)
  ends it as a success. highway-env's own reward is in ``info["highway_reward"]``;
* traffic is highway-env's (racetrack-v1's IDM vehicles), spawned by its own reset;
  the ego car starts where highway-env puts it, shifted by the suite's random lateral and
  heading offsets, at the cruise speed;
* ``render()`` draws highway-env's own top-down view, offscreen, also under
  ``SDL_VIDEODRIVER=dummy`` (highway-env's viewer switches itself off there and returns
  black frames; drawing on its offscreen surface needs no display).

Observation modes (``DrivingConfig.obs``): ``"kinematics"`` (highway-env's own,
``kinematics_observation``), or the suite's ``"truth"`` and ``"truth_scaled"``, computed
on highway-env's lanes.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np

from hfbench.scenarios.common.scalar import clamp, wrap_angle
from hfbench.scenarios.envs.driving_env import (
    END_MARGIN,
    OFF_ROAD_PENALTY,
    STALL_TIME,
    WRONG_WAY_ANGLE,
    DrivingConfig,
    DrivingEnv,
    DrivingState,
    _finite_action,
    _finite_option,
)
from hfbench.scenarios.envs.highway_tracks import HighwayTrack, highway_track
from hfbench.scenarios.envs.observations import observation_factory
from hfbench.scenarios.highway.kinematics_observation import KinematicsObservation
from hfbench.scenarios.highway.lane_route import LaneRoute
from hfbench.scenarios.vehicle.kinematic_bicycle import BicycleParams

_STALL_PROGRESS = 0.1  # [m] progress beyond the best so far that counts as new (as DrivingEnv)

# One route per (track, lane): lanes are geometry, equal at every highway-env reset.
_ROUTES: dict[tuple[str, int], LaneRoute] = {}


def highway_car(config: dict[str, Any]) -> BicycleParams:
    """The suite's description of highway-env's kinematic ``Vehicle`` under ``config``."""
    from highway_env.vehicle.kinematics import Vehicle

    accel = config["action"]["acceleration_range"]
    steer = config["action"]["steering_range"]
    return BicycleParams(
        wheelbase=Vehicle.LENGTH,  # its yaw rate is v sin β / (LENGTH / 2)
        max_steer=float(steer[1]),
        min_accel=float(accel[0]),
        max_accel=float(accel[1]),
        length=Vehicle.LENGTH,
        width=Vehicle.WIDTH,
        dt=1.0 / config["policy_frequency"],
    )


class HighwayDrivingEnv(DrivingEnv):
    """A highway-env scenario with the suite's action, reward, ends and privileged state.

    A ``DrivingEnv`` by interface: it overrides every method that touches SUMO or the
    suite's car (reset, step, render, close, the state and the info).

    Args:
        scenario: A highway-env scenario name, e.g. ``"highway:racetrack"``.
        config: A ``DrivingConfig`` or a dict of its fields; ``vehicle`` and ``friction``
            are set to highway-env's kinematic car (no grip limit).
        render_mode: ``None``, ``"rgb_array"`` (highway-env's top-down view) or ``"human"``
            (the same in a pygame window).

    Raises:
        ScenarioNotFound: Unknown scenario.
        ValueError: An observation mode the scenario does not offer, a bad config value
            or render mode.
    """

    metadata = {"render_modes": ["rgb_array", "human"], "render_fps": 10}  # noqa: RUF012

    def __init__(
        self,
        scenario: str = "highway:racetrack",
        config: DrivingConfig | dict[str, Any] | None = None,
        render_mode: str | None = None,
    ) -> None:
        import highway_env  # noqa: F401 - registers highway-env's ids

        self.track: HighwayTrack = highway_track(scenario)
        if isinstance(config, dict):
            from hfbench.scenarios.envs.config_dict import from_dict

            config = from_dict(DrivingConfig, config)
        config = config if config is not None else DrivingConfig(obs="kinematics")
        self.config = replace(config, vehicle="kinematic", friction=1.0)
        if self.config.obs not in self.track.observations:
            known = ", ".join(self.track.observations)
            raise ValueError(f"observation mode {self.config.obs!r} not available (have: {known})")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode must be None, rgb_array or human, got {render_mode!r}")
        self.render_mode = render_mode
        self._window: Any = None
        self._viewer = None
        self._sim = None
        self._vehicles = np.zeros((0, 4))
        hw_config = self.track.highway_config()
        # rgb_array: highway-env draws offscreen (no display needed); rendering is on demand.
        self.highway: Any = gym.make(self.track.highway_id, config=hw_config).unwrapped
        """The highway-env env itself (its road, vehicles, observation and viewer)."""
        # Its rgb_array mode draws on an offscreen surface, on demand (lane-keeping-v0's
        # constructor takes no render_mode: set after it).
        self.highway.render_mode = "rgb_array"
        self._params = highway_car(hw_config)
        self.car = self._params
        self.cruise_speed = self.track.cruise_speed
        self.max_steps = self.config.max_steps or self.track.max_steps
        self.traffic_enabled = True
        # As on the suite's default car: a command below -throttle_offset drives slower
        # than the offset's 10 m/s (racetrack-v1 is driven at 5 m/s).
        self.min_throttle = -1.0
        self._reward_scale = 1.0 / self.car.accel_range
        self.scenario = self.track.spec()
        self._route = self._route_of(0)
        self.road = self._route.road
        self.action_space = gym.spaces.Box(
            np.array([-1.0, self.min_throttle], dtype=np.float32),
            np.array([1.0, 1.0], dtype=np.float32),
            dtype=np.float32,
        )
        if self.config.obs == "kinematics":
            self._obs_model: Any = KinematicsObservation(self)
        else:
            self._obs_model = observation_factory(self, self.config.obs)
        self.observation_space = self._obs_model.space
        self._clear_episode()
        self._highway_reward = 0.0
        self._read_pose()

    # ------------------------------------------------------------------ gymnasium API

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[Any, dict[str, Any]]:
        """highway-env's reset (its scene, traffic and spawn), then the suite's spawn offsets.

        Args:
            seed: Seeds ``self.np_random``, which seeds highway-env's reset.
            options: Optional fixed spawn: ``"s"`` [m] along the route (open roads:
                before the end), ``"lateral"`` [m], ``"heading_offset"`` [rad],
                ``"speed"`` [m/s] ≥ 0.

        Raises:
            ValueError: An option is not a finite number, or out of its range.
        """
        gym.Env.reset(self, seed=seed)
        rng, cfg = self.np_random, self.config
        options = options or {}
        self.highway.reset(seed=int(rng.integers(0, 2**31 - 1)))
        vehicle = self.highway.vehicle
        lat0 = _finite_option(
            options, "lateral", rng.uniform(-cfg.spawn_lateral, cfg.spawn_lateral)
        )
        dh = _finite_option(
            options, "heading_offset", rng.uniform(-cfg.spawn_heading, cfg.spawn_heading)
        )
        speed = options.get("speed", cfg.spawn_speed)
        speed = self.cruise_speed if speed is None else _finite_option({"speed": speed}, "speed", 0)
        if not 0.0 <= speed <= self.car.max_speed:
            raise ValueError(
                f"reset option speed must lie in [0, {self.car.max_speed}] m/s, got {speed}"
            )
        self._route = self._route_of(int(vehicle.lane_index[2]))
        self.road = self._route.road
        self._clear_episode()
        if "s" in options:
            s0 = _finite_option(options, "s", 0.0)
            if not self.road.closed and not 0.0 <= s0 < self.road.length - END_MARGIN:
                raise ValueError(
                    f"reset option s must lie in [0, {self.road.length - END_MARGIN:.1f}) m "
                    f"on this open road, got {s0}"
                )
            s0 = float(self.road.wrap_s(s0))
            px, py = self.road.point_at(s0)
            x, y, h = float(px), float(py), float(self.road.heading_at(s0))
        else:  # highway-env's spawn
            lane = self._route.lanes[self.track.edges.index(tuple(vehicle.lane_index[:2]))]
            long, lat = lane.local_coordinates(vehicle.position)
            h = float(lane.heading_at(long))
            x, y = (float(v) for v in lane.position(long, lat))
        vehicle.position = np.array([x - lat0 * math.sin(h), y + lat0 * math.cos(h)])
        vehicle.heading = float(wrap_angle(h + dh))
        vehicle.speed = float(speed)
        vehicle.on_state_update()
        self._read_pose()
        if self.render_mode == "human":
            self.render()
        return self._obs_model.observe(self), self._info(False)

    def step(self, action: Any) -> tuple[Any, float, bool, bool, dict[str, Any]]:
        """Apply ``[steer, throttle]`` through highway-env; the module docstring gives the
        reward and the ends.

        Raises:
            ValueError: ``action`` is not two finite numbers.
        """
        steer_cmd, throttle = _finite_action(action)
        steer_cmd = clamp(steer_cmd, -1.0, 1.0)
        throttle = clamp(throttle, self.min_throttle, 1.0)
        throttle = clamp(throttle + self.config.throttle_offset, 0.0, 1.0)
        self._executed = (steer_cmd, throttle)
        car = self._params
        speed = float(self.highway.vehicle.speed)
        accel = clamp(
            car.speed_gain * (throttle * car.max_speed - speed), car.min_accel, car.max_accel
        )
        accel_cmd = 2.0 * (accel - car.min_accel) / car.accel_range - 1.0
        _, self._highway_reward, *_ = self.highway.step(
            np.array([accel_cmd, steer_cmd], dtype=np.float32)
        )
        self._advance()
        lap_completed = self._goal_reached()
        failed = self._failed()
        reward = OFF_ROAD_PENALTY if failed else self._reward()
        terminated = failed or lap_completed
        truncated = not terminated and self._steps >= self.max_steps
        if self.render_mode == "human":
            self.render()
        info = self._info(lap_completed and not failed)
        return self._obs_model.observe(self), reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """highway-env's view (``rgb_array``: RGB (H, W, 3) uint8) or a window (``human``)."""
        if self.render_mode is None:
            return None
        highway = self.highway
        if highway.viewer is None:
            highway.render()  # builds its EnvViewer
        highway.viewer.enabled = True  # off under SDL_VIDEODRIVER=dummy: it draws offscreen
        frame = np.ascontiguousarray(highway.render())
        if self.render_mode == "rgb_array":
            return frame
        if self._window is None:
            from hfbench.scenarios.render.chase_view import ChaseWindow

            self._window = ChaseWindow(f"hfbench {self.track.name}", self.metadata["render_fps"])
        self._window.show(frame)
        return None

    def close(self) -> None:
        """Close highway-env (its viewer), the window and the observation model."""
        if self._window is not None:
            self._window.close()
            self._window = None
        self.highway.close()
        closer = getattr(self._obs_model, "close", None)
        if closer is not None:
            closer()

    # ------------------------------------------------------------------ state

    def _route_of(self, lane_index: int) -> LaneRoute:
        """The route along lane ``lane_index`` of the track (built once per process)."""
        key = (self.track.name, lane_index)
        if key not in _ROUTES:
            network = self.highway.road.network
            _ROUTES[key] = LaneRoute(network, self.track.edges, lane_index, self.track.closed)
        return _ROUTES[key]

    def _read_pose(self) -> None:
        """The car's pose from highway-env, projected on the route."""
        vehicle = self.highway.vehicle
        self._x, self._y = (float(v) for v in vehicle.position)
        self._heading = float(vehicle.heading)
        self._speed = float(vehicle.speed)
        pose = self._route.locate(vehicle.position, self._heading, self._seg)
        self._seg = pose.segment
        self._s, self._lateral, self._heading_error = pose.s, pose.lateral, pose.heading_error
        self._steer = float(vehicle.action.get("steering", 0.0)) if vehicle.action else 0.0
        self._on_road = bool(vehicle.on_road)
        self._collision = bool(vehicle.crashed)
        others = [v for v in self.highway.road.vehicles if v is not vehicle]
        self._vehicles = np.array(
            [[v.position[0], v.position[1], v.heading, v.speed] for v in others], dtype=float
        ).reshape(-1, 4)

    def _advance(self) -> None:
        """Progress, stall and wrong way after highway-env's step (as ``DrivingEnv._move``)."""
        s_prev = self._s
        self._read_pose()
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

    def _reward(self) -> float:
        """The speed along the lane over the acceleration range: speed · cos(course error)
        / accel range, the course error being the heading error plus the sideslip
        (highway-env's ``BicycleVehicle``; 0 for its kinematic car)."""
        course_error = self._heading_error + self._sideslip()
        return self._speed * math.cos(course_error) * self._reward_scale

    def _sideslip(self) -> float:
        """Sideslip angle [rad] of highway-env's dynamic bicycle, 0 for its kinematic car."""
        lateral_speed = float(getattr(self.highway.vehicle, "lateral_speed", 0.0))
        return math.atan2(lateral_speed, max(self._speed, 1e-6)) if lateral_speed else 0.0

    def _lateral_accel(self) -> float:
        """Lateral acceleration of the kinematic car [m/s²]: speed × yaw rate."""
        beta = math.atan(0.5 * math.tan(self._steer))
        return self._speed**2 * math.sin(beta) / (0.5 * self.car.wheelbase)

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
            "lateral_accel": self._lateral_accel(),
            "executed_action": self._executed,
            "throttle_offset": self.config.throttle_offset,
            "highway_reward": float(self._highway_reward),
        }

    def privileged_state(self) -> DrivingState:
        """The truth about the car and its lane, from highway-env (never seen by the policy)."""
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
            friction=math.inf,  # the kinematic car has no grip limit
            lateral_accel=self._lateral_accel(),
            max_speed=self.car.max_speed,
            min_throttle=self.min_throttle,
        )


def make_highway_env(
    scenario: str = "highway:racetrack", config: Any = None, render_mode: str | None = None
) -> gym.Env:
    """The suite ids' entry point (``hfbench/HighwayRacetrack-v0`` and
    ``hfbench/HighwayLaneKeeping-v0``): a ``HighwayDrivingEnv``; a dict ``config`` goes over
    ``{"obs": "kinematics"}``."""
    if config is None or isinstance(config, dict):
        config = {"obs": "kinematics", **(config or {})}
    return HighwayDrivingEnv(scenario, config, render_mode)
