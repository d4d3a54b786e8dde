"""The simulated human's shipped quality levels (``expert``, ``typical``, ``novice``): they
load, ``expert`` is the published simulated human, ``typical`` errs by at least one
50-bin width, the levels order on the road, and ``hfbench run --channel-profile typical``
records the level in the run config and its id."""

from __future__ import annotations

import json
from importlib import resources
from pathlib import Path

import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.drives.expert_drive import run_drive
from hfbench.oracles.human_model.channels import (
    HeadChannel,
    HeadChannelConfig,
    SteerChannel,
    SteerChannelConfig,
)
from hfbench.oracles.human_model.levels import LEVELS, PROFILE_FOLDER, level_names, load_level
from hfbench.oracles.human_model.quantizer import DEFAULT_BINS, Quantizer
from hfbench.protocol.config import RunConfig

BIN_WIDTH = Quantizer(-1.0, 1.0, DEFAULT_BINS).width  # 0.04 in the [-1, 1] steer range
RUN_ARGV = [
    "run",
    "--scenario",
    "curvy_loop",
    "--conditions",
    "steer-continuous",
    "--seeds",
    "1",
    "--steps",
    "300",
    "--feedback-steps",
    "100",
    "--eval-episodes",
    "0",
    "--trainer",
    "sb3",
    "--quiet",
]


def test_every_shipped_level_loads_with_a_one_line_description() -> None:
    folder = resources.files("hfbench.oracles.human_model") / PROFILE_FOLDER
    shipped = sorted(p.name for p in folder.iterdir() if p.name.endswith(".toml"))
    assert shipped == sorted(f"{name}.toml" for name in LEVELS)
    assert level_names() == ("expert", "typical", "novice")
    for name in LEVELS:
        level = load_level(name)
        assert level.name == name and level.description and "\n" not in level.description
        assert isinstance(level.steer, SteerChannelConfig)
        assert isinstance(level.head, HeadChannelConfig)
    with pytest.raises(ValueError, match="unknown human level 'pro'"):
        load_level("pro")


def test_expert_is_todays_simulated_human() -> None:
    expert = load_level("expert")
    assert expert.steer == SteerChannelConfig() and expert.head == HeadChannelConfig()
    assert expert.params("steer") == () and expert.params("head") == ()
    typical = load_level("typical")
    assert dict(typical.params("steer"))["noise_std"] == BIN_WIDTH
    assert SteerChannelConfig(**dict(typical.params("steer"))) == typical.steer
    assert HeadChannelConfig(**dict(typical.params("head"))) == typical.head


def _steady_outputs(channel: SteerChannel | HeadChannel, value: float) -> np.ndarray:
    """The channel's outputs for a constant input, 20 episodes of 200 steps with their
    first 20 steps (the transient) dropped."""
    outputs = []
    for episode in range(20):
        channel.reset(np.random.default_rng(episode))
        outputs.append([channel(value) for _ in range(200)][20:])
    return np.asarray(outputs)


@pytest.mark.parametrize("value", [0.0, 0.2])
def test_typical_continuous_channels_err_by_at_least_one_bin_width(value: float) -> None:
    """The noise (std) and the error (RMS against the ideal command) of both channels at
    ``typical`` are at least one 50-bin width; the expert's wheel stays under half of it."""
    typical = load_level("typical")
    wheel = _steady_outputs(SteerChannel(typical.steer, dt=0.1), value)
    head_config = typical.head
    head = _steady_outputs(HeadChannel(head_config, dt=0.1), value / head_config.gain)
    for outputs in (wheel, head):
        assert outputs.std() >= BIN_WIDTH
        assert np.sqrt(np.mean((outputs - value) ** 2)) >= BIN_WIDTH
    expert_wheel = _steady_outputs(SteerChannel(load_level("expert").steer, dt=0.1), value)
    assert expert_wheel.std() < 0.5 * BIN_WIDTH


@pytest.mark.parametrize("name", ["typical", "novice"])
def test_levels_are_reproducible_per_seed(name: str) -> None:
    level = load_level(name)
    commands = np.sin(np.linspace(0.0, 6.0, 80))

    def run(channel: SteerChannel | HeadChannel, seed: int) -> list[float]:
        channel.reset(np.random.default_rng(seed))
        return [channel(float(c)) for c in commands]

    for make in (lambda: SteerChannel(level.steer), lambda: HeadChannel(level.head)):
        assert run(make(), 3) == run(make(), 3)
        assert run(make(), 3) != run(make(), 4)


@pytest.mark.parametrize("channel", ["steer", "head"])
def test_novice_drives_worse_than_typical_worse_than_expert(channel: str) -> None:
    """``hfbench drive``'s drive: one lap of curvy_loop on the dynamic car per level."""
    results = {
        name: run_drive("curvy_loop", channel=channel, seed=0, channel_profile=name)
        for name in LEVELS
    }
    lateral = [results[name].mean_abs_lateral for name in LEVELS]
    assert lateral[0] < lateral[1] < lateral[2], lateral
    assert results["expert"].laps_completed == results["typical"].laps_completed == 1
    assert results["typical"].channel_profile == "typical"


def test_a_run_with_channel_profile_typical_records_it_in_config_and_id(
    tmp_path: Path,
) -> None:
    assert main([*RUN_ARGV, "--channel-profile", "typical", "--out", str(tmp_path)]) == 0
    (path,) = (tmp_path / "runs").glob("*.json")
    record = json.loads(path.read_text())
    params = load_level("typical").params("steer")
    assert [tuple(p) for p in record["config"]["channel_params"]] == list(params)
    config = RunConfig.from_dict(record["config"])
    assert record["run_id"] == config.run_id() and record["run_id"] in path.name
    without = RunConfig.from_dict({**record["config"], "channel_params": []})
    assert without.run_id() != record["run_id"]


def test_the_profile_names_the_run_ids_of_every_human_channel() -> None:
    from hfbench.cli.cmd_run import build_configs
    from hfbench.cli.entry import build_parser

    argv = ["run", "--scenario", "curvy_loop", "--obs", "truth", "--steps", "10", "--seeds", "1"]

    def configs(*extra: str) -> dict[str, RunConfig]:
        args = build_parser().parse_args([*argv, *extra])
        return {c.condition: c for c in build_configs(args)}

    plain, expert = configs(), configs("--channel-profile", "expert")
    typical = configs("--channel-profile", "typical")
    novice = configs("--channel-profile", "novice")
    assert {c: x.run_id() for c, x in expert.items()} == {c: x.run_id() for c, x in plain.items()}
    for condition, config in plain.items():
        ids = {config.run_id(), typical[condition].run_id(), novice[condition].run_id()}
        human = condition.startswith(("steer-", "head-"))
        assert len(ids) == (3 if human else 1), condition
        if human:
            channel = condition.split("-")[0]
            assert typical[condition].channel_params == load_level("typical").params(channel)


def test_list_shows_the_simulated_human_profiles(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["list", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert list(data["human_profiles"]) == list(LEVELS)
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in LEVELS:
        line = next(li for li in out.splitlines() if f"simulated human {name} " in li)
        assert load_level(name).description[:40] in line


def test_an_unknown_profile_is_one_line_exit_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([*RUN_ARGV, "--channel-profile", "pro", "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "expert, typical, novice" in err
