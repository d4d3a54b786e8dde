"""The simulated-human levels on the pendulum: ``expert`` is the published ideal LQR bit for
bit, ``typical``'s hand errs by at least one 50-bin width, every level still balances, and
``--channel-profile`` reaches the pendulum's run configs and ids."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR, delayed_plant, linearise
from hfbench.oracles.experts.expert import OracleExpert
from hfbench.oracles.experts.pendulum_expert import PendulumHumanExpert, make_pendulum_expert
from hfbench.oracles.human_model.levels import LEVELS, load_level
from hfbench.oracles.human_model.pendulum_hand import PendulumHand, PendulumHandConfig
from hfbench.oracles.human_model.quantizer import DEFAULT_BINS, Quantizer
from hfbench.protocol.builders import make_env, make_expert
from hfbench.protocol.config import RunConfig
from hfbench.protocol.seeds import expert_rng
from hfbench.scenarios.envs.pendulum import make_pendulum_env
from hfbench.studies.pendulum_levels import balance

ACTION_BIN_WIDTH = Quantizer(-3.0, 3.0, DEFAULT_BINS).width  # 0.12 over the [-3, 3] action
ORACLE_CONDITIONS = ("oracle-continuous", "oracle-discrete")


def _configs(*extra: str) -> dict[str, RunConfig]:
    from hfbench.cli.cmd_run import build_configs
    from hfbench.cli.entry import build_parser

    argv = ["run", "--scenario", "pendulum", "--steps", "10", "--seeds", "1", *extra]
    return {c.condition: c for c in build_configs(build_parser().parse_args(argv))}


def _actions(config: RunConfig, steps: int = 150) -> np.ndarray:
    """The run's expert acting on every step of one episode from the run's reset."""
    env = make_env(config)
    env.reset(seed=config.seed)
    expert = make_expert(config, env)
    assert expert is not None
    expert.reset(expert_rng(config.seed))
    actions = []
    for _ in range(steps):
        action = np.asarray(expert.act(env), dtype=np.float64)
        actions.append(action.copy())
        env.step(action.astype(np.float32))
    return np.asarray(actions)


@pytest.mark.parametrize("condition", ORACLE_CONDITIONS)
def test_expert_level_is_the_published_lqr_bit_for_bit(condition: str) -> None:
    config = _configs("--channel-profile", "expert")[condition]
    assert config.channel_params == () and load_level("expert").pendulum.is_ideal
    env = make_pendulum_env()
    assert isinstance(make_expert(config, env), OracleExpert)
    env.reset(seed=0)
    bins = Quantizer(-3.0, 3.0, config.bins) if condition == "oracle-discrete" else None
    published, actions = OracleExpert(PendulumLQR(env), bins), []
    for _ in range(150):
        action = np.asarray(published.act(env), dtype=np.float64)
        actions.append(action.copy())
        env.step(action.astype(np.float32))
    np.testing.assert_array_equal(_actions(config), np.asarray(actions))


@pytest.mark.parametrize("command", [0.0, 1.0])
def test_typical_hand_noise_is_at_least_one_bin_width(command: float) -> None:
    hand = PendulumHand(load_level("typical").pendulum, 0.04, -3.0, 3.0)
    outputs = []
    for episode in range(20):
        hand.reset(np.random.default_rng(episode))
        outputs.append([hand(command) for _ in range(300)][50:])
    assert np.std(outputs) >= ACTION_BIN_WIDTH
    assert dict(load_level("typical").params("pendulum"))["noise_std"] >= ACTION_BIN_WIDTH


@pytest.mark.parametrize("name", LEVELS)
def test_every_level_balances_in_most_episodes(name: str) -> None:
    """The level's expert acting on every step, four short episodes."""
    hand = load_level(name).pendulum
    result = balance(lambda env: make_pendulum_expert(env, hand), seeds=(0, 1, 2, 3), steps=300)
    assert result.balanced_fraction >= 0.75, result


def test_the_human_expert_reproduces_per_seed_and_differs_across_seeds() -> None:
    config = _configs("--channel-profile", "typical")["oracle-continuous"]
    env = make_env(config)
    assert isinstance(make_expert(config, env), PendulumHumanExpert)
    first, again = _actions(config, 60), _actions(config, 60)
    np.testing.assert_array_equal(first, again)
    other = RunConfig.from_dict({**config.to_dict(), "seed": config.seed + 1})
    assert not np.array_equal(first, _actions(other, 60))


def test_without_delay_and_lag_the_extended_plant_is_the_plant() -> None:
    a, b = linearise(make_pendulum_env())
    big_a, big_b = delayed_plant(a, b, 0, 1.0)
    np.testing.assert_array_equal(big_a[:4, :4], a)
    np.testing.assert_array_equal(big_b[:4], b)
    assert not big_a[:4, 4].any()
    delayed_a, delayed_b = delayed_plant(a, b, 3, 0.5)
    assert delayed_a.shape == (8, 8) and delayed_b[:4].sum() == 0.0 and delayed_b[6, 0] == 1.0


def test_run_ids_differ_per_level_and_expert_keeps_the_plain_ids() -> None:
    plain, expert = _configs(), _configs("--channel-profile", "expert")
    typical = _configs("--channel-profile", "typical")
    novice = _configs("--channel-profile", "novice")
    assert {c: x.run_id() for c, x in expert.items()} == {c: x.run_id() for c, x in plain.items()}
    for condition, config in plain.items():
        ids = {config.run_id(), typical[condition].run_id(), novice[condition].run_id()}
        assert len(ids) == (3 if condition in ORACLE_CONDITIONS else 1), condition
    assert typical["oracle-discrete"].channel_params == load_level("typical").params("pendulum")
    with pytest.raises(TypeError):
        PendulumHandConfig(**dict(load_level("typical").params("steer")))


def test_pendulum_run_with_typical_records_it_and_prints_a_leaderboard(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    argv = ["run", "--scenario", "pendulum", "--channel-profile", "typical"]
    argv += ["--conditions", "oracle-discrete", "--seeds", "1", "--steps", "300"]
    assert main([*argv, "--eval-episodes", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "oracle-discrete" in out and "leaderboard" in out.lower()
    (path,) = (tmp_path / "runs").glob("*.json")
    record = json.loads(path.read_text())
    params = load_level("typical").params("pendulum")
    assert [tuple(p) for p in record["config"]["channel_params"]] == list(params)
    assert record["run_id"] == RunConfig.from_dict(record["config"]).run_id()
    assert record["run_id"] in path.name
