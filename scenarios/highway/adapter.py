"""highway-env's scenarios behind the suite's driving-env surface: an adapter, not a fork.

``HighwayDrivingEnv`` holds one unmodified highway-env env (``racetrack-v1``,
``lane-keeping-v0``: ``hfbench.scenarios.envs.highway_tracks``) and answers what the
suite's ``DrivingEnv`` answers, so that the trainers, the experts, the watch view and
the observation models use it unchanged:

* ``privileged_state()`` is a ``DrivingState`` computed on highway-env's own lanes
  (``lane_route.LaneRoute``: ``local_coordinates``, ``heading_at``, ``position``); the
  pure-pursuit and LQR oracles, the speed keeper and the human-like channels read it;
* the action is the suite's ``[steer in -1..1, throttle in -1..1]``, the paper's +0.2
  added to the throttle; ``DrivingEnv.step`` takes it as on the suite's roads and hands it
  to the car, highway-env's ego vehicle behind the suite's ``Car`` protocol
  (``highway_car.HighwayCar``: the steer sets highway-env's front-wheel angle, the throttle
  a target speed tracked by an acceleration, and highway-env's step moves its world);
* the car is highway-env's own: on ``racetrack`` its kinematic ``Vehicle``, the same
  equations as the suite's ``--vehicle kinematic`` (slip ``β = atan(tan δ / 2)`` at the
  centre, yaw rate ``v sin β / (L / 2)``, explicit Euler at dt = 0.1 s) with highway-env's
  5 m length as wheelbase; on ``lane-keeping`` its ``BicycleVehicle`` (linear tyres). No
  grip limit, so the friction-limited default car's speed choice never arises here;
  ``DrivingConfig.vehicle`` says which car it is (``HighwayTrack.vehicle``:
  ``"highway-kinematic"``, ``"highway-bicycle"``);
* the reward is the suite's: speed along the lane over the acceleration range,
  ``speed · cos(heading error + sideslip) / 9``, and ``-100`` with the end of the episode when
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
``kinematics_observation``), the suite's ``"truth"`` and ``"truth_scaled"``, computed
on highway-env's lanes, and ``"latent"``: highway-env's view at 64 × 64
(``top_down_view``) through the autoencoder trained on its frames (``DrivingConfig.encoder``
``"highway"``, the default here).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Any

import gymnasium as gym
import numpy as np

from hfbench.scenarios.common.scalar import wrap_angle
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv, finite_option
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_ENCODER, HighwayTrack, highway_track
from hfbench.scenarios.envs.observations import observation_factory
from hfbench.scenarios.highway.highway_car import HighwayCar, highway_car_params
from hfbench.scenarios.highway.kinematics_observation import KinematicsObservation
from hfbench.scenarios.highway.lane_route import LaneRoute

# One route per (track, lane): lanes are geometry, equal at every highway-env reset.
_ROUTES: dict[tuple[str, int], LaneRoute] = {}


class HighwayDrivingEnv(DrivingEnv):
    """A highway-env scenario with the suite's action, reward, ends and privileged state.

    A ``DrivingEnv`` whose car is highway-env's (``HighwayCar``): it overrides what touches
    SUMO or the suite's roads (reset, the move and its projection on highway-env's lanes,
    render, close); the step, reward, ends, info and privileged state are ``DrivingEnv``'s.

    Args:
        scenario: A highway-env scenario name, e.g. ``"highway:racetrack"``.
        config: A ``DrivingConfig`` or a dict of its fields (``obs`` defaults to
            ``"kinematics"``, ``encoder`` to ``"highway"``); ``vehicle`` and ``friction``
            are set to the track's own car (``HighwayTrack.vehicle``; no grip limit).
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
        if config is None or isinstance(config, dict):
            from hfbench.scenarios.envs.config_dict import from_dict

            defaults = {"obs": "kinematics", "encoder": HIGHWAY_ENCODER}
            config = from_dict(DrivingConfig, {**defaults, **(config or {})})
        self.config = replace(config, vehicle=self.track.vehicle, friction=1.0)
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
        params = highway_car_params(hw_config)
        self._highway_car = HighwayCar(self.highway, params)
        self._car = self._highway_car
        self.car = params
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
        lat0 = finite_option(options, "lateral", rng.uniform(-cfg.spawn_lateral, cfg.spawn_lateral))
        dh = finite_option(
            options, "heading_offset", rng.uniform(-cfg.spawn_heading, cfg.spawn_heading)
        )
        speed = self._spawn_speed(options)
        self._route = self._route_of(int(vehicle.lane_index[2]))
        self.road = self._route.road
        self._clear_episode()
        if "s" in options:
            s0 = finite_option(options, "s", 0.0)
            self._check_spawn_s(s0)
            s0 = float(self.road.wrap_s(s0))
            px, py = self.road.point_at(s0)
            x, y, h = float(px), float(py), float(self.road.heading_at(s0))
        else:  # highway-env's spawn
            lane = self._route.lanes[self.track.edges.index(tuple(vehicle.lane_index[:2]))]
            long, lat = lane.local_coordinates(vehicle.position)
            h = float(lane.heading_at(long))
            x, y = (float(v) for v in lane.position(long, lat))
        x, y = x - lat0 * math.sin(h), y + lat0 * math.cos(h)
        self._car.place(x, y, float(wrap_angle(h + dh)), float(speed))
        self._read_pose()
        if self.render_mode == "human":
            self.render()
        return self._obs_model.observe(self), self._info(False)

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

    # ------------------------------------------------------------------ step hooks

    def _move(self, steer_cmd: float, throttle: float) -> None:
        """highway-env's step (the car and its traffic), then the car's place on the route,
        progress, stall and wrong way (``DrivingEnv._count_progress``)."""
        s_prev = self._s
        self._car.step(steer_cmd, throttle)
        self._read_pose()
        self._count_progress(s_prev)

    # ------------------------------------------------------------------ state

    def _route_of(self, lane_index: int) -> LaneRoute:
        """The route along lane ``lane_index`` of the track (built once per process)."""
        key = (self.track.name, lane_index)
        if key not in _ROUTES:
            network = self.highway.road.network
            _ROUTES[key] = LaneRoute(network, self.track.edges, lane_index, self.track.closed)
        return _ROUTES[key]

    def _read_pose(self) -> None:
        """The car's pose from highway-env, projected on the route; its road and crash
        flags and the other vehicles, from highway-env."""
        car, vehicle = self._car, self.highway.vehicle
        self._x, self._y, self._heading, self._speed = car.x, car.y, car.heading, car.speed
        pose = self._route.locate(vehicle.position, self._heading, self._seg)
        self._seg = pose.segment
        self._s, self._lateral, self._heading_error = pose.s, pose.lateral, pose.heading_error
        self._steer = car.steer
        self._on_road = bool(vehicle.on_road)
        self._collision = bool(vehicle.crashed)
        others = [v for v in self.highway.road.vehicles if v is not vehicle]
        self._vehicles = np.array(
            [[v.position[0], v.position[1], v.heading, v.speed] for v in others], dtype=float
        ).reshape(-1, 4)

    def _info(self, lap_completed: bool) -> dict[str, Any]:
        """``DrivingEnv``'s info, with highway-env's own reward of the step."""
        return {**super()._info(lap_completed), "highway_reward": self._highway_car.highway_reward}


def make_highway_env(
    scenario: str = "highway:racetrack", config: Any = None, render_mode: str | None = None
) -> gym.Env:
    """The suite ids' entry point (``hfbench/HighwayRacetrack-v0`` and
    ``hfbench/HighwayLaneKeeping-v0``): a ``HighwayDrivingEnv``; a dict ``config`` goes over
    ``{"obs": "kinematics", "encoder": "highway"}``."""
    return HighwayDrivingEnv(scenario, config, render_mode)
