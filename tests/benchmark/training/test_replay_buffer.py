"""The stacked replay buffers hold what SB3's ``ReplayBuffer`` holds, agent by agent."""

from __future__ import annotations

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.buffers import ReplayBuffer

from hfbench.training.batched.replay_buffer import BatchedReplayBuffer

CAPACITY, OBS_DIM, ACT_DIM, AGENTS = 8, 3, 2, 3


def _transitions(rng: np.random.Generator, steps: int) -> list[tuple[np.ndarray, ...]]:
    """Per step, for every agent: obs, scaled action, reward, next obs, terminated, truncated."""
    out = []
    for _ in range(steps):
        obs = rng.standard_normal((AGENTS, OBS_DIM)).astype(np.float32)
        action = rng.uniform(-1.0, 1.0, (AGENTS, ACT_DIM)).astype(np.float32)
        reward = rng.standard_normal(AGENTS).astype(np.float32)
        ended = rng.uniform(size=(2, AGENTS)) < 0.3
        out.append((obs, action, reward, obs + 1.0, ended[0], ended[1] & ~ended[0]))
    return out


def test_each_agents_row_is_sb3s_buffer_after_wrapping_around():
    steps = _transitions(np.random.default_rng(0), CAPACITY + 5)  # wraps past the capacity
    ours = BatchedReplayBuffer(AGENTS, CAPACITY, OBS_DIM, ACT_DIM, torch.device("cpu"))
    obs_space = spaces.Box(-np.inf, np.inf, (OBS_DIM,), np.float32)
    act_space = spaces.Box(-1.0, 1.0, (ACT_DIM,), np.float32)
    theirs = [ReplayBuffer(CAPACITY, obs_space, act_space, device="cpu") for _ in range(AGENTS)]
    for obs, action, reward, next_obs, terminated, truncated in steps:
        ours.add(obs, action, reward, next_obs, terminated)
        for k, buffer in enumerate(theirs):
            done = np.array([terminated[k] or truncated[k]])
            info = [{"TimeLimit.truncated": bool(truncated[k])}]
            row = slice(k, k + 1)
            buffer.add(obs[row], next_obs[row], action[row], reward[k], done, info)
    assert ours.full and ours.pos == theirs[0].pos == 5
    for k, buffer in enumerate(theirs):
        np.testing.assert_array_equal(ours.observations[k].numpy(), buffer.observations[:, 0])
        np.testing.assert_array_equal(
            ours.next_observations[k].numpy(), buffer.next_observations[:, 0]
        )
        np.testing.assert_array_equal(ours.actions[k].numpy(), buffer.actions[:, 0])
        np.testing.assert_array_equal(ours.rewards[k, :, 0].numpy(), buffer.rewards[:, 0])
        # SB3 samples ``dones * (1 - timeouts)``: a truncated step does not end the return.
        stored = buffer.dones[:, 0] * (1.0 - buffer.timeouts[:, 0])
        np.testing.assert_array_equal(ours.dones[k, :, 0].numpy(), stored)


def test_samples_come_from_the_written_slots_of_each_kept_row():
    ours = BatchedReplayBuffer(AGENTS, CAPACITY, OBS_DIM, ACT_DIM, torch.device("cpu"))
    for obs, action, reward, next_obs, terminated, _ in _transitions(np.random.default_rng(1), 3):
        ours.add(obs, action, reward, next_obs, terminated)
    ours.retain(torch.tensor([0, 2]))
    generators = [torch.Generator().manual_seed(s) for s in (0, 1)]
    batch = ours.sample(16, generators)
    assert batch.observations.shape == (2, 16, OBS_DIM) and batch.dones.shape == (2, 16, 1)
    for agent, row in enumerate((0, 2)):
        written = ours.observations[row, :3]
        for sampled in batch.observations[agent]:
            assert (written == sampled).all(dim=1).any()  # one of the three written slots
