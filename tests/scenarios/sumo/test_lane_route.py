"""Lane-level routes on real networks: netgenerate grids, spiders and random networks with
1-3 lanes, and an OSM-style network (ramps, bus lanes, sidewalks, a bus-only road) built
with netconvert from the hand-written ``tests/data/ramps_and_restricted_lanes.osm``."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.drives.expert_drive import drive_spec, run_drive
from hfbench.scenarios.common.errors import InvalidNetwork, UserError
from hfbench.scenarios.envs.driving_spec import spec_from_net
from hfbench.scenarios.road.centre_line import Road, read_net
from hfbench.scenarios.road.corner_rounding import MIN_TURN_RADIUS
from hfbench.scenarios.sumo import lane_route
from hfbench.scenarios.sumo.network import sumo_binary

OSM_FILE = Path(__file__).parents[2] / "data" / "ramps_and_restricted_lanes.osm"
GENERATORS = {
    "grid": ["--grid", "--grid.number", "3", "--grid.length", "100"],
    "spider": [
        "--spider",
        "--spider.arm-number",
        "5",
        "--spider.circle-number",
        "3",
        "--spider.space-radius",
        "60",
    ],
    "random": ["--rand", "--rand.iterations", "40", "--seed", "3"],
}
# One of each kind, and every lane count, in the default run; the rest with -m slow.
DEFAULT = {("grid", 2), ("spider", 3), ("random", 1)}
KINDS_AND_LANES = [(kind, lanes) for kind in GENERATORS for lanes in (1, 2, 3)]


def _matrix(default: set[tuple[str, int]]) -> list:
    """The netgenerate matrix as params, ``slow`` but for ``default``; then the OSM network."""
    params = [
        pytest.param(
            kind,
            lanes,
            id=f"{kind}-{lanes}",
            marks=() if (kind, lanes) in default else (pytest.mark.slow,),
        )
        for kind, lanes in KINDS_AND_LANES
    ]
    return [*params, pytest.param("osm", 0, id="osm")]


def _env() -> dict[str, str]:
    import os

    import sumo

    return {**os.environ, "SUMO_HOME": sumo.SUMO_HOME}


@pytest.fixture(scope="module")
def build(tmp_path_factory):
    """``build(kind, lanes)`` -> path of the network, generated once per module."""
    made: dict[tuple[str, int], Path] = {}
    folder = tmp_path_factory.mktemp("nets")

    def get(kind: str, lanes: int) -> Path:
        if (kind, lanes) not in made:
            out = folder / f"{kind}{lanes}.net.xml"
            if kind == "osm":
                cmd = [
                    str(sumo_binary("netconvert")),
                    "--osm-files",
                    str(OSM_FILE),
                    "--osm.bike-access",
                    "--osm.sidewalks",
                    "--osm.lane-access",
                    "--ramps.guess",
                    "--geometry.remove",
                    "--junctions.join",
                ]
            else:
                cmd = [str(sumo_binary("netgenerate")), *GENERATORS[kind], "-L", str(lanes)]
            subprocess.run(
                [*cmd, "--output-file", str(out)], check=True, capture_output=True, env=_env()
            )
            made[(kind, lanes)] = out
        return made[(kind, lanes)]

    return get


@pytest.mark.parametrize(("kind", "lanes"), _matrix(DEFAULT))
def test_expert_drives_a_lap_without_leaving_the_road(build, kind, lanes, capsys) -> None:
    net = build(kind, lanes)
    assert main(["drive", "--net", str(net), "--laps", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["laps_completed"] == 1, result
    assert result["off_road_events"] == 0 and result["truncations"] == 0, result


# Training is the slow part: the OSM-style network in the default run, the rest with -m slow.
@pytest.mark.parametrize(("kind", "lanes"), _matrix(set()))
def test_run_trains_on_the_network(build, kind, lanes, tmp_path, capsys) -> None:
    net = build(kind, lanes)
    argv = [
        "run",
        "--net",
        str(net),
        "--obs",
        "truth",
        "--conditions",
        "steer-discrete",
        "--seeds",
        "1",
        "--steps",
        "300",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(tmp_path),
    ]
    assert main(argv) == 0, capsys.readouterr().err
    (run_file,) = (tmp_path / "runs").glob("*.json")
    record = json.loads(run_file.read_text())
    assert record["summary"]["expert_steps"] > 0


def test_multi_lane_routes_change_lanes_smoothly(build) -> None:
    spec = spec_from_net(build("spider", 2))
    net = read_net(spec.user_net)
    plan = lane_route.plan_lanes(spec.user_net, [net.getEdge(e) for e in spec.route])
    assert plan.closed and plan.lane_changes > 0  # one lane index cannot make the loop
    road = spec.road()
    assert np.abs(road._curv_grid).max() <= 1.0 / MIN_TURN_RADIUS + 0.02
    step = np.hypot(*np.diff(road.points, axis=0).T)
    assert step.max() < 30.0  # no jump between lanes


def test_osm_route_keeps_off_restricted_lanes_and_uses_the_ramps(build) -> None:
    spec = spec_from_net(build("osm", 0))
    net = read_net(spec.user_net)
    road = spec.road()
    assert road.closed
    lanes = [net.getLane(i) for i in road.lane_ids]
    assert all(ln.allows("passenger") for ln in lanes if not ln.getID().startswith(":"))
    edges = {ln.getEdge() for ln in lanes}
    kinds = {e.getType() for e in edges}
    assert "highway.motorway" in kinds and "highway.motorway_link" in kinds
    assert "highway.busway" not in kinds  # bus-only road: not for passenger cars
    # The ring's bus lanes and sidewalks lie beside the route, never on it.
    beside = {ln.getID() for e in edges for ln in e.getLanes() if not ln.allows("passenger")}
    assert beside and not beside & set(road.lane_ids)
    plan = lane_route.plan_lanes(spec.user_net, [net.getEdge(e) for e in spec.route])
    assert plan.lane_changes > 0


def test_vclass_selects_the_lanes_of_that_class(build) -> None:
    net_file = build("osm", 0)
    bus = spec_from_net(net_file, vclass="bus")
    assert bus.vclass == "bus"
    net = read_net(net_file)
    road = bus.road()
    assert all(net.getLane(i).allows("bus") for i in road.lane_ids if not i.startswith(":"))


@pytest.fixture
def circuit(tmp_path: Path) -> Path:
    """A circuit whose lanes allow one vehicle class only (``custom1``)."""
    net = tmp_path / "circuit.net.xml"
    subprocess.run(
        [
            str(sumo_binary("netgenerate")),
            "--grid",
            "--grid.number",
            "2",
            "--grid.length",
            "150",
            "--default.allow",
            "custom1",
            "--output-file",
            str(net),
        ],
        check=True,
        capture_output=True,
    )
    return net


def test_circuit_for_one_class_needs_vclass(circuit: Path) -> None:
    net = circuit
    with pytest.raises(InvalidNetwork, match=r"no lane allows vehicle class 'passenger'.*custom1"):
        spec_from_net(net)
    spec = spec_from_net(net, vclass="custom1")
    assert spec.road().closed
    result = run_drive(drive_spec(net=net, vclass="custom1"), laps=1)
    assert result.laps_completed == 1 and result.off_road_events == 0


def test_unknown_vclass_is_a_user_error(build) -> None:
    with pytest.raises(UserError, match="unknown SUMO vehicle class 'hovercraft'"):
        spec_from_net(build("grid", 2), vclass="hovercraft")


def test_internal_edge_in_route_is_refused(build) -> None:
    net_file = build("grid", 2)
    internal = next(
        e.getID()
        for e in read_net(net_file).getEdges(withInternal=True)
        if e.getFunction() == "internal"
    )
    with pytest.raises(InvalidNetwork, match="junction-internal"):
        Road.from_net(net_file, [internal])


def test_route_and_vclass_apply_to_net_only(capsys) -> None:
    for flag in (["--route", "e0,e1"], ["--vclass", "bus"]):
        for command in (["run", "--obs", "truth"], ["drive"]):
            assert main([*command, "--scenario", "curvy_loop", *flag]) == 2
            err = capsys.readouterr().err
            assert err.count("\n") == 1 and "apply to --net only" in err


def test_no_drivable_route_is_one_line_naming_the_check(circuit: Path, tmp_path, capsys) -> None:
    runs = [
        "run",
        "--net",
        str(circuit),
        "--obs",
        "truth",
        "--conditions",
        "sac",
        "--seeds",
        "1",
        "--steps",
        "10",
        "--out",
        str(tmp_path / "out"),
    ]
    for argv in (runs, ["drive", "--net", str(circuit)]):
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "no lane allows vehicle class 'passenger'" in err
        assert "custom1" in err and "--vclass" in err
    assert not (tmp_path / "out").exists()
