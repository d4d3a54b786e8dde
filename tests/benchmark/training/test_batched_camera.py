"""Camera runs in the batched trainer: SB3's CnnPolicy for SAC written for N agents at once.
From identical weights and an identical batch (fp32), one update gives SB3's losses and new
weights, NatureCNNs included; shrinking and resuming keep the CNNs; frames stay uint8 in the
replay buffers; the default command trains a camera sweep and prints a leaderboard."""

from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from hfbench.cli.entry import main
from hfbench.protocol.config import SACConfig
from hfbench.training.batched.replay_buffer import Batch
from hfbench.training.batched.sac import AgentSpaces, BatchedSAC

SHAPE = (64, 64, 3)  # the default camera's frame
BATCH = 16
SMALL = SACConfig(net_arch=(32, 32), batch_size=BATCH)


class Frames(gym.Env):
    """Random camera-shaped frames and a two-dimensional action (only the spaces matter)."""

    observation_space = gym.spaces.Box(0, 255, SHAPE, dtype=np.uint8)
    action_space = gym.spaces.Box(
        np.array([-1.0, -1.0], dtype=np.float32), np.array([1.0, 1.0], dtype=np.float32)
    )

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return self.observation_space.sample(), {}

    def step(self, action):
        return self.observation_space.sample(), 0.0, False, False, {}


def spaces() -> AgentSpaces:
    space = Frames.action_space
    return AgentSpaces(int(np.prod(SHAPE)), space.low, space.high, SHAPE)


def sb3_model(seed: int) -> SAC:
    return SAC(
        "CnnPolicy",
        Frames(),
        buffer_size=1,
        batch_size=BATCH,
        policy_kwargs={"net_arch": list(SMALL.net_arch)},
        seed=seed,
        device="cpu",
    )


def frames(rng: np.random.Generator) -> np.ndarray:
    """(BATCH, H, W, C) uint8."""
    return rng.integers(0, 256, size=(BATCH, *SHAPE), dtype=np.uint8)


def sb3_batch(obs: np.ndarray, next_obs: np.ndarray, rng: np.random.Generator):
    # SB3 transposes images to channels first (VecTransposeImage) and samples them as floats.
    def chw(x: np.ndarray) -> torch.Tensor:
        return torch.as_tensor(x.transpose(0, 3, 1, 2), dtype=torch.float32)

    return ReplayBufferSamples(
        observations=chw(obs),
        actions=torch.as_tensor(rng.uniform(-1, 1, size=(BATCH, 2)), dtype=torch.float32),
        next_observations=chw(next_obs),
        dones=torch.as_tensor(rng.uniform(size=(BATCH, 1)) < 0.2, dtype=torch.float32),
        rewards=torch.as_tensor(rng.normal(size=(BATCH, 1)), dtype=torch.float32),
    )


def test_one_camera_update_matches_sb3s_cnn_policy_for_every_agent():
    seeds = [0, 1]
    models = [sb3_model(s) for s in seeds]
    batched = BatchedSAC(spaces(), seeds, SMALL, buffer_size=4)
    for i, model in enumerate(models):
        batched.load_sb3_state(i, model.policy.state_dict(), 0.0)
    # Deterministic actions equal SB3's predict before any update.
    probe = np.random.default_rng(7).integers(0, 256, size=(2, *SHAPE), dtype=np.uint8)
    got = batched.act(probe.reshape(2, -1).astype(np.float32), deterministic=True)
    for i, model in enumerate(models):
        expected, _ = model.predict(probe[i], deterministic=True)
        np.testing.assert_allclose(got[i], expected, rtol=1e-5, atol=1e-6)
    samples, images, noises = [], [], []
    for i in seeds:
        rng = np.random.default_rng(10 + i)
        obs, next_obs = frames(rng), frames(rng)
        samples.append(sb3_batch(obs, next_obs, rng))
        images.append((obs.reshape(BATCH, -1), next_obs.reshape(BATCH, -1)))  # flat uint8
        torch.manual_seed(100 + i)  # SB3's two draws, in its order
        noises.append((torch.empty(BATCH, 2).normal_(), torch.empty(BATCH, 2).normal_()))
    batch = Batch(
        observations=torch.stack([torch.as_tensor(o) for o, _ in images]),
        actions=torch.stack([s.actions for s in samples]),
        next_observations=torch.stack([torch.as_tensor(n) for _, n in images]),
        dones=torch.stack([s.dones for s in samples]),
        rewards=torch.stack([s.rewards for s in samples]),
    )
    losses = batched.update(
        batch, (torch.stack([n[0] for n in noises]), torch.stack([n[1] for n in noises]))
    )
    for i, model in enumerate(models):
        model.replay_buffer.sample = lambda *a, s=samples[i], **k: s
        torch.manual_seed(100 + i)
        model._setup_learn(total_timesteps=1)
        model.train(gradient_steps=1, batch_size=BATCH)
        logged = model.logger.name_to_value
        assert float(losses.critic[i]) == pytest.approx(logged["train/critic_loss"], rel=1e-5)
        assert float(losses.actor[i]) == pytest.approx(logged["train/actor_loss"], rel=1e-5)
        expected = model.policy.state_dict()
        state = batched.sb3_state(i)
        assert set(state) == set(expected)
        for name, value in expected.items():
            # Adam's first step moves a weight by about lr = 3e-4; the grouped convolutions
            # round their gradients otherwise than SB3's one-agent ones, which moves a few
            # weights of near-zero gradient by up to 3e-6 (measured). A wrong layout or
            # update would differ by ~3e-4 in most of them.
            torch.testing.assert_close(state[name], value, rtol=1e-4, atol=1e-5, msg=name)


def test_frames_stay_uint8_and_a_smaller_batch_and_a_resume_keep_the_cnns():
    agents = BatchedSAC(spaces(), [3, 4, 5], SMALL, buffer_size=BATCH)
    rng = np.random.default_rng(0)
    for _ in range(BATCH):
        obs = rng.integers(0, 256, size=(3, int(np.prod(SHAPE)))).astype(np.float32)
        agents.replay_buffer.add(obs, np.zeros((3, 2)), np.ones(3), obs, np.zeros(3))
    assert agents.replay_buffer.observations.dtype == torch.uint8
    agents.update()
    before = agents.sb3_state(2)
    agents.retain([0, 2])
    assert agents.actor_cnn.weights[0].shape[0] == 2 and agents.target_cnn.biases[-1].shape[0] == 2
    for name, value in agents.sb3_state(1).items():
        assert torch.equal(value, before[name]), name
    agents.update()
    saved = agents.state_dict()
    copy = BatchedSAC(spaces(), [3, 4, 5], SMALL, buffer_size=BATCH)
    copy.retain([0, 2])
    copy.load_state_dict(saved)
    state, copied = agents.sb3_state(1), copy.sb3_state(1)
    assert all(torch.equal(state[k], copied[k]) for k in state)


def test_the_default_trainer_trains_a_camera_sweep_and_prints_a_leaderboard(tmp_path, capsys):
    argv = ["run", "--scenario", "curvy_loop", "--obs", "camera", "--seeds", "1"]
    argv += ["--conditions", "sac,steer-discrete", "--steps", "110", "--eval-episodes", "1"]
    assert main([*argv, "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "leaderboard" in out and "steer-discrete" in out
    runs = [json.loads(p.read_text()) for p in (tmp_path / "runs").glob("*.json")]
    assert {r["config"]["trainer"] for r in runs} == {"batched"} and len(runs) == 2
    assert {r["config"]["obs"] for r in runs} == {"camera"}
    policy = SAC.load(tmp_path / runs[0]["policy_file"], device="cpu")
    assert policy.policy.actor.features_extractor.__class__.__name__ == "NatureCNN"
