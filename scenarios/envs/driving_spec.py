"""Driving scenario specs: the catalogue's ``spec.toml`` files and any user ``.net.xml``."""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from hfbench.scenarios.common.errors import InvalidNetwork, ScenarioNotFound
from hfbench.scenarios.road.centre_line import Road, read_net
from hfbench.scenarios.sumo.lane_route import (
    DEFAULT_VCLASS,
    check_vclass,
    longest_route,
    no_route_reason,
)
from hfbench.scenarios.sumo.network import CATALOGUE_DIR, catalogue_scenarios, scenario_network
from hfbench.scenarios.vehicle.kinematic_bicycle import DT

# The camera image encoded by the autoencoder is the paper's state, so latent is the default.
DRIVING_OBSERVATIONS = ("latent", "camera", "truth", "truth_scaled")
USER_CRUISE_SPEED = 10.0  # [m/s] cruise speed of user networks (reward ≈ 1.1 per step)
_STEP_MARGIN = 1.25  # episode step limit of user networks = margin × steps of one pass


@dataclass(frozen=True)
class DrivingSpec:
    """What defines a driving scenario.

    Attributes:
        name: Scenario name (catalogue folder, CLI value) or the user network's stem.
        description: One line for listings.
        route: Edge ids of one lap (closed route) or of the whole road (open route).
        lane_index: Lane driven on each edge, 0 = rightmost.
        lane_count: Lanes per edge of the route (the first edge's for user networks).
        cruise_speed: Speed the expert and the spawn use [m/s].
        max_steps: Episode step limit [steps of 0.1 s].
        traffic: Background SUMO traffic is simulated.
        vehicles: Number of background vehicles (0 without traffic).
        env_id: Registered Gymnasium id, ``None`` for user networks.
        source_dir: Catalogue folder of the XML sources, ``None`` for user networks.
        user_net: The user's ``.net.xml``, ``None`` for catalogue scenarios.
        observations: Observation modes offered, the default first.
        vclass: SUMO vehicle class whose lanes the car may use (``--vclass``).
    """

    name: str
    description: str
    route: tuple[str, ...]
    lane_index: int = 0
    lane_count: int = 1
    cruise_speed: float = USER_CRUISE_SPEED
    max_steps: int = 1000
    traffic: bool = False
    vehicles: int = 0
    env_id: str | None = None
    source_dir: Path | None = None
    user_net: Path | None = None
    observations: tuple[str, ...] = DRIVING_OBSERVATIONS
    vclass: str = DEFAULT_VCLASS

    def net_file(self) -> Path:
        """Path of the ``.net.xml``: the user's, or the catalogue's (built on first use)."""
        if self.user_net is not None:
            return self.user_net
        return scenario_network(self.name)

    def route_file(self) -> Path | None:
        """The ``.rou.xml`` of the background traffic, ``None`` without traffic."""
        if not self.traffic or self.source_dir is None:
            return None
        return self.source_dir / f"{self.name}.rou.xml"

    def road(self) -> Road:
        """The route's ``Road`` (reads the network; cache it if you need it often)."""
        return Road.from_net(self.net_file(), self.route, self.lane_index, self.vclass)


def catalogue_names() -> list[str]:
    """Names of the catalogue's driving scenarios, in listing order."""
    return catalogue_scenarios()


def load_spec(name: str) -> DrivingSpec:
    """Read the ``spec.toml`` of catalogue scenario ``name`` (does not build the network).

    Raises:
        ScenarioNotFound: ``name`` is not in the catalogue.
    """
    path = CATALOGUE_DIR / name / "spec.toml"
    if not path.is_file():
        known = ", ".join(catalogue_names())
        raise ScenarioNotFound(f"unknown driving scenario {name!r} (known: {known})")
    data = tomllib.loads(path.read_text())
    return DrivingSpec(
        name=name,
        description=data["description"],
        route=tuple(data["route"]),
        lane_index=int(data["lane_index"]),
        lane_count=int(data["lane_count"]),
        cruise_speed=float(data["cruise_speed"]),
        max_steps=int(data["max_steps"]),
        traffic=bool(data["traffic"]),
        vehicles=int(data["vehicles"]),
        env_id=data.get("env_id"),
        source_dir=path.parent,
        observations=tuple(data.get("observations", DRIVING_OBSERVATIONS)),
    )


def spec_from_net(
    path: str | Path, route: list[str] | None = None, vclass: str = DEFAULT_VCLASS
) -> DrivingSpec:
    """A spec for any user ``.net.xml`` (OSM import, netgenerate grid or random network).

    Without ``route``, the longest simple loop of edges ``vclass`` can drive is taken
    (searched within a budget on large networks), else the longest simple path; the
    lanes are planned on the lane graph (``lane_route``).

    Args:
        path: The network file.
        route: Edge ids in driving order, or ``None`` to choose one.
        vclass: SUMO vehicle class whose lane permissions apply (default ``passenger``).

    Raises:
        InvalidNetwork: Malformed file, unknown, internal or unconnected route edges, or
            no drivable route at all (the message says which check failed).
        UserError: ``vclass`` is not a SUMO vehicle class.
    """
    check_vclass(vclass)
    path = Path(path)
    net = read_net(path)
    if route is None:
        route = longest_route(net, vclass)
        if not route:
            raise InvalidNetwork(f"{path}: no drivable route: {no_route_reason(net, vclass)}")
    route = list(route)
    road = Road.from_net(path, route, 0, vclass)  # validates edges, lanes and connections
    steps = math.ceil(_STEP_MARGIN * road.length / (USER_CRUISE_SPEED * DT))
    lanes = net.getEdge(route[0]).getLaneNumber()
    kind = "loop" if road.closed else "road"
    return DrivingSpec(
        name=path.name.removesuffix(".net.xml").removesuffix(".xml"),
        description=f"user network {path.name}: {kind} of {len(route)} edges, {road.length:.0f} m",
        route=tuple(route),
        lane_count=lanes,
        max_steps=max(steps, 100),
        user_net=path.resolve(),
        vclass=vclass,
    )
