"""The evaluation episodes both trainers record: SB3's returns unchanged, and per episode its
length, lap completion and mean |lateral offset| (real env, real SB3; an untrained policy)."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

from hfbench.protocol.builders import make_env
from hfbench.protocol.config import RunConfig
from hfbench.protocol.seeds import eval_seed
from hfbench.training.evaluation import EvalProbe, evaluate


def _model(config: RunConfig) -> SAC:
    return SAC("MlpPolicy", make_env(config), seed=config.seed, device="cpu", verbose=0)


@pytest.mark.parametrize("scenario", ["curvy_loop", "pendulum"])
def test_evaluation_keeps_sb3s_returns_and_adds_lengths_successes_lateral(scenario: str) -> None:
    config = RunConfig(scenario=scenario, condition="sac", seed=3, steps=100, eval_episodes=2)
    evaluation = evaluate(_model(config), config)
    # The same model evaluated the way run files were made before: SB3's returns and lengths.
    reference_env = Monitor(make_env(config))
    reference_env.reset(seed=eval_seed(config.seed))
    returns, lengths = evaluate_policy(
        _model(config), reference_env, n_eval_episodes=2, deterministic=True,
        return_episode_rewards=True,
    )  # fmt: skip
    assert evaluation.returns == pytest.approx(returns)
    assert evaluation.lengths == list(lengths)
    assert len(evaluation.successes) == 2
    if scenario == "pendulum":
        assert evaluation.mean_abs_lateral is None  # no road, no lateral offset
    else:
        assert evaluation.mean_abs_lateral is not None
        assert len(evaluation.mean_abs_lateral) == 2
        assert all(v >= 0 for v in evaluation.mean_abs_lateral)


def test_probe_averages_the_lateral_offset_of_each_step() -> None:
    config = RunConfig(scenario="curvy_loop", condition="sac", seed=0, steps=100)
    probe = EvalProbe(make_env(config))
    probe.reset(seed=0)
    seen = []
    for _ in range(500):
        _, _, terminated, truncated, info = probe.step(np.array([0.0, 0.3], dtype=np.float32))
        state = probe.unwrapped.privileged_state()  # type: ignore[attr-defined]
        seen.append(abs(info.get("lateral", state.lateral)))
        if terminated or truncated:
            break
    assert probe.lengths == [len(seen)]
    assert probe.abs_lateral == [pytest.approx(float(np.mean(seen)))]
    assert probe.successes == [bool(info.get("lap_completed", False))]


def test_no_evaluation_episodes_give_an_empty_evaluation() -> None:
    config = RunConfig(scenario="pendulum", condition="sac", seed=0, steps=100, eval_episodes=0)
    evaluation = evaluate(_model(config), config)
    assert (evaluation.returns, evaluation.lengths, evaluation.successes) == ([], [], [])
