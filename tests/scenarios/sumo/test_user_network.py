"""Any user .net.xml: netgenerate networks load, malformed ones fail with InvalidNetwork."""

from __future__ import annotations

import subprocess
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from hfbench.scenarios.common.errors import InvalidNetwork, UserError
from hfbench.scenarios.envs.driving_env import DrivingEnv
from hfbench.scenarios.envs.driving_spec import spec_from_net
from hfbench.scenarios.sumo.network import sumo_binary


def netgenerate(tmp_path: Path, *args: str) -> Path:
    out = tmp_path / "user.net.xml"
    subprocess.run(
        [str(sumo_binary("netgenerate")), *args, "--output-file", str(out)],
        check=True,
        capture_output=True,
    )
    return out


@pytest.fixture(scope="module")
def random_net(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("rand")
    return netgenerate(tmp, "--rand", "--rand.iterations", "40", "--seed", "3")


def test_random_network_loads_and_runs(random_net: Path) -> None:
    spec = spec_from_net(random_net)
    assert spec.user_net == random_net.resolve() and len(spec.route) >= 2
    env = DrivingEnv(spec)
    assert env.road.length > 100
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    env.action_space.seed(0)
    for _ in range(200):
        obs, _, term, trunc, _ = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        if term or trunc:
            obs, _ = env.reset()


def test_grid_network_gives_a_loop(tmp_path: Path) -> None:
    net = netgenerate(tmp_path, "--grid", "--grid.number", "3", "--grid.length", "80")
    spec = spec_from_net(net)
    road = spec.road()
    assert road.closed and road.length > 4 * 80
    # Along the loop the heading has turned by a multiple of 2π.
    turn = road._theta[-1] - road._theta[0]
    assert turn / (2 * np.pi) == pytest.approx(round(turn / (2 * np.pi)), abs=1e-6)


def test_given_route_is_used(random_net: Path) -> None:
    auto = spec_from_net(random_net)
    route = list(auto.route[:3])
    spec = spec_from_net(random_net, route)
    assert list(spec.route) == route and not spec.road().closed


@pytest.mark.parametrize(
    ("content", "match"),
    [
        ("<net><edge id='a'", "malformed XML|not a readable SUMO network"),
        ("<routes/>", "no edges"),
        ("", "malformed XML"),
    ],
)
def test_malformed_network(tmp_path: Path, content: str, match: str) -> None:
    path = tmp_path / "bad.net.xml"
    path.write_text(content)
    with pytest.raises(InvalidNetwork, match=match) as err:
        spec_from_net(path)
    assert isinstance(err.value, UserError) and str(path) in str(err.value)


def test_missing_file(tmp_path: Path) -> None:
    with pytest.raises(InvalidNetwork, match="not found"):
        spec_from_net(tmp_path / "nope.net.xml")


def test_unknown_or_unconnected_route(random_net: Path) -> None:
    with pytest.raises(InvalidNetwork, match="not in the network"):
        spec_from_net(random_net, ["no_such_edge"])
    auto = spec_from_net(random_net)
    with pytest.raises(InvalidNetwork, match="not connected"):
        spec_from_net(random_net, [auto.route[2], auto.route[0]])


def test_network_without_drivable_edges(tmp_path: Path) -> None:
    net = netgenerate(tmp_path, "--grid", "--grid.number", "2", "--default.disallow", "passenger")
    with pytest.raises(InvalidNetwork, match="no drivable route"):
        spec_from_net(net)
