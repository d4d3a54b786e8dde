"""Driving from the command line: catalogue scenarios, any user network, bad networks."""

import json

import pytest

from hfbench.cli.entry import main
from hfbench.records.run_files import validate
from tests.scenarios.sumo.test_user_network import netgenerate

TINY = ["--seeds", "1", "--steps", "300", "--feedback-steps", "200", "--eval-episodes", "1"]
TINY += ["--trainer", "sb3"]


def test_run_on_a_netgenerate_random_network(tmp_path):
    net = netgenerate(tmp_path, "--rand", "--rand.iterations", "30", "--seed", "5")
    out = tmp_path / "out"
    argv = ["run", "--net", str(net), "--obs", "truth", "--conditions", "sac,steer-discrete"]
    assert main([*argv, *TINY, "--workers", "2", "--quiet", "--out", str(out)]) == 0
    runs = [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*.json"))]
    assert {r["condition"] for r in runs} == {"sac", "steer-discrete"}
    for run in runs:
        validate(run, "run")
        assert run["scenario"] == "net:user"
        assert any(run["episodes"]["trajectories"])
    discrete = next(r for r in runs if r["condition"] == "steer-discrete")
    assert discrete["summary"]["expert_steps"] == 100
    assert discrete["config"]["steer_oracle"] == "lqr"
    assert discrete["summary"]["expert_policy_gap"] > 0


@pytest.mark.parametrize("content", ["<net><edge id=", "<net></net>"], ids=["broken", "empty"])
def test_malformed_network_is_one_line_exit_2(tmp_path, capsys, content):
    net = tmp_path / "bad.net.xml"
    net.write_text(content)
    out = tmp_path / "out"
    code = main(["run", "--net", str(net), *TINY, "--out", str(out)])
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("hfbench: error:")
    assert not out.exists()


def test_latent_is_the_default_driving_observation(tmp_path):
    out = tmp_path / "out"
    argv = ["run", "--scenario", "curvy_loop", "--conditions", "head-discrete", *TINY]
    assert main([*argv, "--workers", "1", "--quiet", "--out", str(out)]) == 0
    (run_file,) = (out / "runs").glob("*.json")
    run = json.loads(run_file.read_text())
    assert run["config"]["obs"] == "latent"
    assert run["summary"]["expert_steps"] == 100


def test_scenarios_build_lists_every_network(capsys):
    assert main(["scenarios", "build"]) == 0
    out = capsys.readouterr().out
    for name in ("curvy_loop", "s_bends", "hairpin", "highway_traffic", "urban_grid"):
        assert name in out and ".net.xml" in out
