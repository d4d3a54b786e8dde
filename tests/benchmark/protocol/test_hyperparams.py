"""SAC hyper-parameter files: read into SACConfig, recorded in the run config, bad ones
refused in one line."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from hfbench.cli.entry import main
from hfbench.protocol.config import SACConfig
from hfbench.protocol.hyperparams import load_hyperparams
from hfbench.scenarios.common.errors import UserError


def test_a_toml_file_sets_the_named_fields_and_keeps_the_rest(tmp_path: Path) -> None:
    path = tmp_path / "sac.toml"
    path.write_text("learning_rate = 1e-3\nbatch_size = 64\nnet_arch = [64, 64]\n")
    sac = load_hyperparams(path)
    assert sac == SACConfig(learning_rate=1e-3, batch_size=64, net_arch=(64, 64))


def test_rl_zoo_yaml_with_one_env_table(tmp_path: Path) -> None:
    path = tmp_path / "sac.yml"
    path.write_text("curvy_loop:\n  gamma: 0.98\n  tau: 0.01\n")
    assert load_hyperparams(path) == SACConfig(gamma=0.98, tau=0.01)


@pytest.mark.parametrize(
    "text, message",
    [
        ("learning_rat = 1e-3\n", "unknown SAC setting"),
        ("batch_size = 1.5\n", "batch_size must be an integer"),
        ("gamma = 1.5\n", "gamma must lie in"),
        ("learning_rate = nan\n", "finite"),
        ("net_arch = [64, -1]\n", "net_arch"),
        ("learning_rate = ", "not valid TOML"),
    ],
)
def test_bad_files_are_user_errors(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "sac.toml"
    path.write_text(text)
    with pytest.raises(UserError, match=message):
        load_hyperparams(path)


def test_hfbench_run_records_the_file_in_every_run(tmp_path: Path, capsys) -> None:
    path = tmp_path / "sac.toml"
    path.write_text("learning_rate = 5e-4\nnet_arch = [32, 32]\n")
    out = tmp_path / "runs"
    argv = ["run", "--scenario", "pendulum", "--conditions", "sac", "--seeds", "1"]
    argv += ["--steps", "150", "--eval-episodes", "0", "--quiet", "--out", str(out)]
    assert main([*argv, "--hyperparams", str(path)]) == 0
    (run_file,) = (out / "runs").glob("*.json")
    sac = json.loads(run_file.read_text())["config"]["sac"]
    assert sac["learning_rate"] == 5e-4 and sac["net_arch"] == [32, 32]
    assert main([*argv, "--hyperparams", str(tmp_path / "missing.toml")]) == 2
    assert "missing.toml" in capsys.readouterr().err
