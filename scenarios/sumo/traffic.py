"""libsumo coupling: background traffic around the ego car.

The ego is a SUMO vehicle that SUMO does not drive: every step it is placed at the
bicycle model's pose with ``vehicle.moveToXY(..., keepRoute=2)`` (free mapping to the
nearest lane, the fast one; keepRoute 1 or 3 get slow on long routes: docs/design-notes.md,
"SUMO"), so the background vehicles see it and follow it; then SUMO advances one step.

**libsumo holds one simulation per process.** Only one ``TrafficSim`` may be open at
a time; opening a second raises ``TrafficSimBusy``. A driving env opens its world with
``traffic_process.open_traffic``, which runs every further one in a process of its own
(``TrafficProcess``), so several traffic envs work in one process.

Positions: SUMO reports a vehicle's *front bumper*; this module converts to the
*centre* of the car (the bicycle model's reference) both ways. Angles: SUMO uses
degrees clockwise from north; this module uses radians counter-clockwise from +x.
"""

from __future__ import annotations

import contextlib
import math
from pathlib import Path

import numpy as np

from hfbench.scenarios.common.errors import UserError

_ACTIVE: TrafficSim | None = None
EGO_ID = "ego"
_MATCH_THRESHOLD = 5.0  # [m] lane search radius of moveToXY: small radius, fast search
_CLEAR_RADIUS = 15.0  # [m] background vehicles inserted this close to the ego are removed


class TrafficSimBusy(UserError, RuntimeError):
    """A second libsumo simulation was requested while one is open in this process.

    A ``UserError``: the CLI prints it as one line (exit 2); it stays a ``RuntimeError``
    for code that caught it as one.
    """


def sumo_angle(heading: float) -> float:
    """SUMO angle [deg, clockwise from north] of a heading [rad, counter-clockwise from +x]."""
    return 90.0 - math.degrees(heading)


class TrafficSim:
    """One libsumo simulation with an externally driven ego vehicle.

    Args:
        net_file: The ``.net.xml``.
        route_file: The ``.rou.xml`` with the background vehicles.
        ego_route: Edge ids of the ego's route (SUMO needs one to insert it).
        step_length: SUMO step [s], equal to the env's dt.
        ego_length: Ego body length [m].
        ego_width: Ego body width [m].

    Raises:
        TrafficSimBusy: Another ``TrafficSim`` is open in this process.
    """

    def __init__(
        self,
        net_file: Path,
        route_file: Path,
        ego_route: tuple[str, ...],
        step_length: float,
        ego_length: float = 4.5,
        ego_width: float = 1.8,
    ) -> None:
        global _ACTIVE
        if _ACTIVE is not None:
            raise TrafficSimBusy(
                "libsumo holds one simulation per process and another traffic env is open "
                "in this one: close it first, or open it with traffic_process.open_traffic, "
                "which runs it in a process of its own"
            )
        _ACTIVE = self
        self.net_file = Path(net_file)
        self.route_file = Path(route_file)
        self.ego_route = tuple(ego_route)
        self.step_length = float(step_length)
        self.ego_length = float(ego_length)
        self.ego_width = float(ego_width)
        self._started = False
        self._closed = False
        self._ids: list[str] = []
        self._half_len: dict[str, float] = {}
        self.vehicles = np.zeros((0, 4))
        """Background vehicles (n, 4): centre x [m], y [m], heading [rad], speed [m/s]."""

    def _args(self, seed: int) -> list[str]:
        return [
            "-n",
            str(self.net_file),
            "-r",
            str(self.route_file),
            "--step-length",
            f"{self.step_length}",
            "--seed",
            str(seed),
            "--no-step-log",
            "true",
            "--no-warnings",
            "true",
            "--collision.action",
            "none",  # collisions are the env's business (episode ends)
            "--time-to-teleport",
            "-1",
        ]

    def reset(self, seed: int, x: float, y: float, heading: float, speed: float) -> np.ndarray:
        """(Re)load the simulation with ``seed`` and insert the ego at its pose.

        Args:
            seed: SUMO's ``--seed`` (drawn from the env's ``np_random``).
            x: Ego centre x [m] (network frame).
            y: Ego centre y [m].
            heading: Ego heading [rad].
            speed: Ego speed [m/s].

        Returns:
            Background vehicles (n, 4), as ``vehicles``.
        """
        import libsumo

        if self._closed:
            raise RuntimeError("TrafficSim is closed")
        if self._started:
            libsumo.load(self._args(seed))
        else:
            libsumo.start(["sumo", *self._args(seed)])
            self._started = True
        libsumo.route.add("ego_route", list(self.ego_route))
        libsumo.vehicle.add(EGO_ID, "ego_route", depart="now", departSpeed=f"{speed:.3f}")
        libsumo.vehicle.setLength(EGO_ID, self.ego_length)
        libsumo.vehicle.setWidth(EGO_ID, self.ego_width)
        libsumo.vehicle.setSpeedMode(EGO_ID, 0)
        libsumo.vehicle.setLaneChangeMode(EGO_ID, 0)
        libsumo.vehicle.setColor(EGO_ID, (220, 30, 30, 255))
        self._place(x, y, heading, speed)
        libsumo.simulationStep()
        self._ids = [v for v in libsumo.vehicle.getIDList() if v != EGO_ID]
        for vid in list(self._ids):
            px, py = libsumo.vehicle.getPosition(vid)
            if math.hypot(px - x, py - y) < _CLEAR_RADIUS:
                libsumo.vehicle.remove(vid)
                self._ids.remove(vid)
        from libsumo import constants as tc

        self._half_len = {v: 0.5 * libsumo.vehicle.getLength(v) for v in self._ids}
        for vid in self._ids:
            libsumo.vehicle.subscribe(vid, [tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED])
        self._read()
        return self.vehicles

    def _place(self, x: float, y: float, heading: float, speed: float) -> None:
        import libsumo

        # SUMO places the front bumper; the bicycle pose is the car's centre.
        half = 0.5 * self.ego_length
        fx, fy = x + half * math.cos(heading), y + half * math.sin(heading)
        angle = sumo_angle(heading)
        try:
            libsumo.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, angle, 2, _MATCH_THRESHOLD)
        except libsumo.TraCIException:
            # Off every lane by more than the threshold: search the whole network.
            libsumo.vehicle.moveToXY(EGO_ID, "", -1, fx, fy, angle, 2)
        libsumo.vehicle.setPreviousSpeed(EGO_ID, speed)

    def step(self, x: float, y: float, heading: float, speed: float) -> np.ndarray:
        """Place the ego at its new pose and advance SUMO one step.

        Returns:
            Background vehicles (n, 4) after the step, as ``vehicles``.
        """
        import libsumo

        self._place(x, y, heading, speed)
        libsumo.simulationStep()
        self._read()
        return self.vehicles

    def _read(self) -> None:
        import libsumo
        from libsumo import constants as tc

        results = libsumo.vehicle.getAllSubscriptionResults()
        pos, ang, spd = tc.VAR_POSITION, tc.VAR_ANGLE, tc.VAR_SPEED
        ids = [v for v in self._ids if v in results]  # vehicles may leave the network
        rows = [(*results[v][pos], results[v][ang], results[v][spd]) for v in ids]
        raw = np.array(rows, dtype=float).reshape(-1, 4)
        h = np.radians(90.0 - raw[:, 2])
        half = np.array([self._half_len[v] for v in ids])
        raw[:, 0] -= half * np.cos(h)
        raw[:, 1] -= half * np.sin(h)
        raw[:, 2] = h
        self.vehicles = raw

    def ego_position(self) -> tuple[float, float]:
        """The ego's centre in SUMO [m] (from SUMO's front-bumper position and angle)."""
        import libsumo

        px, py = libsumo.vehicle.getPosition(EGO_ID)
        h = math.radians(90.0 - libsumo.vehicle.getAngle(EGO_ID))
        half = 0.5 * self.ego_length
        return px - half * math.cos(h), py - half * math.sin(h)

    def close(self) -> None:
        """End the simulation and free libsumo for another ``TrafficSim``."""
        global _ACTIVE
        if self._started and not self._closed:
            import libsumo

            libsumo.close()
        self._closed = True
        if _ACTIVE is self:
            _ACTIVE = None

    def __del__(self) -> None:  # a garbage-collected env must not block libsumo forever
        with contextlib.suppress(Exception):
            self.close()


def collides(
    x: float,
    y: float,
    heading: float,
    vehicles: np.ndarray,
    length: float,
    width: float,
    other_length: float = 4.5,
    other_width: float = 1.8,
) -> bool:
    """Whether the ego's box overlaps any vehicle's (others taken as aligned with the ego).

    A separating-axis test on the ego's axes only: exact for parallel cars, slightly
    conservative for crossing ones, which is fine on lanes.

    Args:
        x: Ego centre x [m].
        y: Ego centre y [m].
        heading: Ego heading [rad].
        vehicles: (n, 4) centre x, y [m], heading [rad], speed [m/s].
        length: Ego length [m].
        width: Ego width [m].
        other_length: Length of the others [m].
        other_width: Width of the others [m].
    """
    if len(vehicles) == 0:
        return False
    dx, dy = vehicles[:, 0] - x, vehicles[:, 1] - y
    c, s = math.cos(heading), math.sin(heading)
    lon, lat = dx * c + dy * s, -dx * s + dy * c
    hit = (np.abs(lon) < 0.5 * (length + other_length)) & (
        np.abs(lat) < 0.5 * (width + other_width)
    )
    return bool(hit.any())
