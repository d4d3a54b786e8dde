"""Batched evaluation (issue 30): all runs' evaluation episodes stepped together, one actor
forward per step, give every run exactly what its own SB3 evaluation gives (real envs, real
SB3, a briefly trained batch)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from hfbench.protocol.config import RunConfig
from hfbench.sweep.batched_units import policy_state, sb3_model
from hfbench.training.batched.evaluation import StackedActors, evaluate_batch
from hfbench.training.batched.trainer import BatchTrainer
from hfbench.training.evaluation import Evaluation, evaluate

STEPS = 130  # 30 updates after the 100 warm-up steps: weights that are not the initial ones


@pytest.fixture(scope="module", params=["pendulum", "curvy_loop"])
def trained(request) -> BatchTrainer:
    """A batch of three sac runs trained 130 steps (2 evaluation episodes each)."""
    configs = [
        RunConfig(scenario=request.param, condition="sac", seed=s, steps=STEPS, eval_episodes=2)
        for s in range(3)
    ]
    trainer = BatchTrainer(configs)
    trainer.train()
    yield trainer
    trainer.close()


def _own_evaluation(trainer: BatchTrainer, index: int, config: RunConfig) -> Evaluation:
    """Today's per-run evaluation of the run's SB3 policy (what train_batch did per run)."""
    return evaluate(sb3_model(trainer, index), config)


def _states(trainer: BatchTrainer) -> list[dict]:
    return [policy_state(trainer, i)[0] for i in range(len(trainer.runs))]


def test_batched_evaluation_equals_each_runs_own(trained):
    configs = [run.config for run in trained.runs]
    batched = evaluate_batch(configs, _states(trained))
    own = [_own_evaluation(trained, i, c) for i, c in enumerate(configs)]
    assert batched == own  # returns, lengths, lap completions and lateral offsets, exactly
    assert all(len(e.returns) == 2 for e in batched)
    assert len({tuple(e.returns) for e in batched}) == 3  # three different policies


def test_actions_are_sb3s_deterministic_predict_bit_for_bit(trained):
    states = _states(trained)
    models = [sb3_model(trained, i) for i in range(len(states))]
    space = models[0].action_space
    low = np.stack([space.low] * len(states))
    actors = StackedActors(states, low, np.stack([space.high] * len(states)))
    chosen = list(actors.batched)
    obs_dim = trained.agents.spaces.obs_dim
    rng = np.random.default_rng(0)
    for _ in range(5):
        obs = rng.normal(size=(len(states), obs_dim)).astype(np.float32)
        expected = np.concatenate(
            [m.predict(obs[i : i + 1], deterministic=True)[0] for i, m in enumerate(models)]
        )
        assert np.array_equal(actors.act(obs), expected)  # tolerance 0 (no last-bit drift)
        # Layer by layer with SB3's own call (where the batched product would round
        # differently) gives the same actions: the choice changes no bit.
        actors.batched = [False] * len(actors.batched)
        assert np.array_equal(actors.act(obs), expected)
        actors.batched = list(chosen)


def test_runs_that_end_early_do_not_stall_the_others(trained):
    # One run does a single episode, one four, one none: each still gets its own episodes.
    episodes = (1, 4, 0)
    configs = [
        replace(run.config, eval_episodes=k) for run, k in zip(trained.runs, episodes, strict=True)
    ]
    batched = evaluate_batch(configs, _states(trained))
    assert [len(e.returns) for e in batched] == [1, 4, 0]
    assert batched[:2] == [_own_evaluation(trained, i, configs[i]) for i in range(2)]
    assert batched[2] == Evaluation()


def test_no_evaluation_episodes_make_no_env():
    config = RunConfig(scenario="pendulum", condition="sac", seed=0, steps=100, eval_episodes=0)
    assert evaluate_batch([config, replace(config, seed=1)], [{}, {}]) == [Evaluation()] * 2
    assert evaluate_batch([], []) == []
    with pytest.raises(ValueError, match="one policy state per run"):
        evaluate_batch([config], [])
