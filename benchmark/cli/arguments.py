"""argparse types shared by the ``cmd_*`` modules (no command module imports another)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path


def _integer_at_least(text: str, minimum: int, requirement: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"{requirement}, got {value}")
    return value


def positive_int(text: str) -> int:
    """argparse type: an integer >= 1."""
    return _integer_at_least(text, 1, "must be a positive integer")


def non_negative_int(text: str) -> int:
    """argparse type: an integer >= 0 (seeds: numpy's generators take no negative seed)."""
    return _integer_at_least(text, 0, "must be >= 0")


def positive_float(text: str) -> float:
    """argparse type: a finite number > 0 (a duration, say)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(value) or value <= 0:
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text}")
    return value


def edge_list(text: str) -> str:
    """argparse type of ``--route``: comma-separated edge ids, at least one (an empty
    ``--route ''`` would otherwise drive the default route without a word)."""
    if not any(e.strip() for e in text.split(",")):
        raise argparse.ArgumentTypeError("give at least one edge id (comma-separated)")
    return text


def add_skip_invalid(parser: argparse.ArgumentParser) -> None:
    """``--skip-invalid`` of the commands that read sweep folders."""
    parser.add_argument(
        "--skip-invalid",
        action="store_true",
        help="go on without unreadable or wrong-schema run files (each is named on stderr)",
    )


def add_road_arguments(parser: argparse.ArgumentParser, scenario_help: str) -> None:
    """Where a driving command drives: ``--scenario`` or ``--net`` (one of them), with
    ``--route`` and ``--vclass`` for a network."""
    from hfbench.scenarios.sumo.lane_route import DEFAULT_VCLASS

    where = parser.add_mutually_exclusive_group(required=True)
    where.add_argument("--scenario", help=scenario_help)
    where.add_argument("--net", type=Path, help="any SUMO .net.xml to drive on")
    parser.add_argument(
        "--route", type=edge_list, help="comma-separated edge ids of the route on --net"
    )
    parser.add_argument("--vclass", default=DEFAULT_VCLASS, help="SUMO vehicle class on --net")


def car_options(
    scenario: str | None, vehicle: str | None, friction: float | None
) -> tuple[str, float]:
    """``--vehicle`` and ``--friction`` of ``run`` and ``drive``, ``RunConfig``'s defaults
    where not given (``"dynamic"``, 1.0: dry asphalt).

    Raises:
        UserError: Either given on a highway-env scenario, which drives highway-env's own
            car (``HighwayTrack.vehicle``, no grip limit) whatever they say.
    """
    from hfbench.protocol.config import default_of
    from hfbench.scenarios.common.errors import UserError
    from hfbench.scenarios.envs.highway_tracks import highway_track, is_highway

    if scenario is not None and is_highway(scenario):
        options = (("--vehicle", vehicle), ("--friction", friction))
        given = [flag for flag, value in options if value is not None]
        if given:
            car = highway_track(scenario).vehicle
            raise UserError(
                f"{' and '.join(given)} {'does' if len(given) == 1 else 'do'} not apply to "
                f"{scenario}: it drives highway-env's "
                f"own car (vehicle {car!r}, no grip limit)"
            )
    if friction is None:
        friction = default_of("friction")
    return vehicle or default_of("vehicle"), friction
