"""FeedbackSAC: the executed action is the expert's on schedule, and the buffer stores it."""

import numpy as np
import pytest
from stable_baselines3 import SAC
from stable_baselines3.common.utils import set_random_seed

from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.protocol.config import RunConfig, SACConfig
from hfbench.scenarios.envs.pendulum import make_pendulum_env
from hfbench.training.sb3_run import train

SMALL = SACConfig(learning_starts=50, batch_size=32, net_arch=(32, 32))


def small_run(condition: str, steps: int = 300, window: int = 200) -> RunConfig:
    return RunConfig(
        scenario="pendulum",
        condition=condition,
        seed=3,
        steps=steps,
        feedback_steps=window,
        eval_episodes=0,
        sac=SMALL,
    )


@pytest.mark.parametrize("condition", ["oracle-discrete", "oracle-continuous"])
def test_buffer_holds_the_expert_actions_on_expert_steps(condition):
    config = small_run(condition)
    model, log, _ = train(config, record_expert_actions=True)
    buffer = model.replay_buffer
    env = make_pendulum_env()
    oracle = PendulumLQR(env)
    quantizer = Quantizer(-3.0, 3.0, config.bins)
    steps = [t for t, _ in model.expert_log]
    assert steps == list(range(0, config.feedback_steps, config.period))
    for t, executed in model.expert_log:
        # Recompute the expert's action from the state stored in the buffer (obs = qpos, qvel).
        expected = oracle.act_on_state(buffer.observations[t, 0])
        if condition == "oracle-discrete":
            expected = quantizer(expected)
            assert np.isin(executed, quantizer.centres.astype(np.float32)).all()
        assert executed == pytest.approx(expected, abs=1e-6)
        stored = model.policy.unscale_action(buffer.actions[t, 0])
        assert stored == pytest.approx(executed, abs=1e-6)
    assert model.expert_steps == len(steps) == config.feedback_steps // config.period
    assert model.policy_steps == config.steps - model.expert_steps
    assert sum(log.expert_steps) <= model.expert_steps


def test_no_expert_action_after_the_window():
    config = small_run("oracle-discrete", steps=300, window=100)
    model, _, _ = train(config, record_expert_actions=True)
    assert max(t for t, _ in model.expert_log) < config.feedback_steps
    assert model.expert_steps == 50


def test_sac_condition_is_plain_sb3_sac():
    config = small_run("sac")
    model, log, _ = train(config)
    assert model.expert_steps == 0 and model.policy_steps == config.steps

    set_random_seed(config.seed)
    env = make_pendulum_env()
    env.reset(seed=config.seed)
    env.action_space.seed(config.seed)
    reference = SAC(
        "MlpPolicy",
        env,
        buffer_size=config.steps,
        learning_starts=SMALL.learning_starts,
        batch_size=SMALL.batch_size,
        policy_kwargs={"net_arch": list(SMALL.net_arch)},
        seed=config.seed,
        device="cpu",
    )
    reference.learn(total_timesteps=config.steps)
    n = reference.replay_buffer.size()
    assert np.array_equal(reference.replay_buffer.actions[:n], model.replay_buffer.actions[:n])
    for ours, theirs in zip(model.policy.parameters(), reference.policy.parameters(), strict=True):
        assert np.array_equal(ours.detach().numpy(), theirs.detach().numpy())
    assert len(log.returns) > 0


def test_same_seed_gives_identical_episode_returns():
    first = train(small_run("oracle-discrete"))[1]
    second = train(small_run("oracle-discrete"))[1]
    assert first.returns == second.returns and len(first.returns) > 3


def test_a_run_leaves_no_logger_folder_in_the_temp_directory(tmp_path, monkeypatch):
    import tempfile

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    monkeypatch.delenv("SB3_LOGDIR", raising=False)
    train(small_run("sac", steps=100, window=0))
    assert list(tmp_path.glob("SB3-*")) == []
