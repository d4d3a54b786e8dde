"""BatchedSAC's update is SB3's: from identical weights and an identical batch (fp32), one
update gives SB3's losses and SB3's new weights, for every agent of a batch."""

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC
from stable_baselines3.common.type_aliases import ReplayBufferSamples

from hfbench.protocol.config import SACConfig
from hfbench.records.provenance import cpu_has_native_bf16
from hfbench.scenarios.envs.pendulum import make_pendulum_env
from hfbench.training.batched.replay_buffer import Batch
from hfbench.training.batched.sac import AgentSpaces, BatchedSAC

BATCH = 256


def _sb3_model(seed: int) -> SAC:
    return SAC("MlpPolicy", make_pendulum_env(), seed=seed, device="cpu")


def _random_batch(rng: np.random.Generator) -> ReplayBufferSamples:
    obs = torch.as_tensor(rng.normal(size=(BATCH, 4)), dtype=torch.float32)
    return ReplayBufferSamples(
        observations=obs,
        actions=torch.as_tensor(rng.uniform(-1, 1, size=(BATCH, 1)), dtype=torch.float32),
        next_observations=obs + 0.01,
        dones=torch.as_tensor(rng.uniform(size=(BATCH, 1)) < 0.1, dtype=torch.float32),
        rewards=torch.ones(BATCH, 1),
    )


def _sb3_train_once(model: SAC, batch: ReplayBufferSamples, noise_seed: int) -> dict:
    model.replay_buffer.sample = lambda *args, **kwargs: batch  # the same batch for both
    torch.manual_seed(noise_seed)  # SB3 draws its actor noise from torch's global stream
    model._setup_learn(total_timesteps=1)  # a logger for train()
    model.train(gradient_steps=1, batch_size=BATCH)
    return model.logger.name_to_value


def _global_noise(seed: int) -> tuple[torch.Tensor, torch.Tensor]:
    # The two draws SB3's train() makes, in its order (Normal.rsample uses normal_()).
    torch.manual_seed(seed)
    first = torch.empty(BATCH, 1).normal_()
    second = torch.empty(BATCH, 1).normal_()
    return first, second


def test_one_update_matches_sb3_for_every_agent():
    seeds = [0, 1, 2]
    models = [_sb3_model(s) for s in seeds]
    env = make_pendulum_env()
    spaces = AgentSpaces(4, env.action_space.low, env.action_space.high)
    batched = BatchedSAC(spaces, seeds, SACConfig(), buffer_size=10)
    for i, model in enumerate(models):
        batched.load_sb3_state(i, model.policy.state_dict(), 0.0)
    batches = [_random_batch(np.random.default_rng(10 + i)) for i in seeds]
    noises = [_global_noise(100 + i) for i in seeds]
    losses = batched.update(
        Batch(*[torch.stack([getattr(b, f) for b in batches]) for f in Batch._fields]),
        (torch.stack([n[0] for n in noises]), torch.stack([n[1] for n in noises])),
    )
    for i, model in enumerate(models):
        logged = _sb3_train_once(model, batches[i], 100 + i)
        assert float(losses.critic[i]) == pytest.approx(logged["train/critic_loss"], rel=1e-5)
        assert float(losses.actor[i]) == pytest.approx(logged["train/actor_loss"], rel=1e-5)
        assert float(losses.ent_coef[i]) == pytest.approx(
            logged["train/ent_coef_loss"], rel=1e-5, abs=1e-7
        )
        expected = model.policy.state_dict()
        got = batched.sb3_state(i)
        assert set(got) == set(expected)
        for name, value in expected.items():
            torch.testing.assert_close(got[name], value, rtol=1e-5, atol=1e-6, msg=name)
        assert float(batched.log_ent_coef[i, 0].detach()) == pytest.approx(
            float(model.log_ent_coef.detach()), abs=1e-7
        )


def test_the_update_changes_weights_and_the_test_would_notice():
    # The comparison above is not vacuous: SB3's weights move by far more than its tolerance.
    model = _sb3_model(0)
    before = {k: v.clone() for k, v in model.policy.state_dict().items()}
    _sb3_train_once(model, _random_batch(np.random.default_rng(0)), 0)
    moved = max(
        float((model.policy.state_dict()[k] - v).abs().max())
        for k, v in before.items()
        if k.startswith("actor")
    )
    assert moved > 1e-5


def test_agents_do_not_share_random_streams():
    env = make_pendulum_env()
    spaces = AgentSpaces(4, env.action_space.low, env.action_space.high)
    small = SACConfig(net_arch=(8, 8), batch_size=4)
    pair = BatchedSAC(spaces, [5, 5], small, buffer_size=8)
    alone = BatchedSAC(spaces, [5], small, buffer_size=8)
    obs = np.zeros((2, 4), dtype=np.float32)
    first = pair.act(obs)
    assert np.array_equal(first[0], first[1])  # equal seeds, equal streams
    assert np.array_equal(first[0], alone.act(obs[:1])[0])  # a neighbour changes nothing


def test_cpu_flags_decide_bf16():
    assert cpu_has_native_bf16("flags\t: fpu avx512f avx512_bf16\n")
    assert cpu_has_native_bf16("flags\t: fpu amx_bf16 amx_tile\n")
    assert not cpu_has_native_bf16("flags\t: fpu avx2 avx512f\n")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA device")
def test_update_runs_on_cuda():
    env = make_pendulum_env()
    spaces = AgentSpaces(4, env.action_space.low, env.action_space.high)
    agents = BatchedSAC(spaces, [0, 1], SACConfig(batch_size=8), buffer_size=16, device="cuda")
    for _ in range(16):
        agents.replay_buffer.add(
            np.zeros((2, 4)), np.zeros((2, 1)), np.ones(2), np.zeros((2, 4)), np.zeros(2)
        )
    losses = agents.update()
    assert torch.isfinite(losses.critic).all()


def test_a_resume_takes_over_the_saved_buffers_and_learns_on_from_them():
    """``load_state_dict`` keeps the checkpoint's buffer tensors (held once, not copied into
    new ones) and the resumed agents then update exactly as the saved ones do."""
    import io

    sac = SACConfig(learning_starts=0, batch_size=8, net_arch=(16, 16))
    spaces = AgentSpaces(3, np.array([-1.0]), np.array([1.0]))
    saved = BatchedSAC(spaces, [0, 1], sac, buffer_size=20)
    rng = np.random.default_rng(0)
    for _ in range(12):
        obs = rng.standard_normal((2, 3))
        saved.replay_buffer.add(
            obs, rng.uniform(-1, 1, (2, 1)), rng.standard_normal(2), obs, np.zeros(2, bool)
        )
    saved.update()
    stream = io.BytesIO()
    torch.save(saved.state_dict(), stream)
    stream.seek(0)
    state = torch.load(stream, weights_only=False)
    resumed = BatchedSAC(spaces, [0, 1], sac, buffer_size=20)
    resumed.load_state_dict(state)
    assert resumed.replay_buffer.observations.data_ptr() == state["tensors"][-5].data_ptr()
    assert resumed.replay_buffer.dones.data_ptr() == state["tensors"][-1].data_ptr()
    a, b = saved.update(), resumed.update()
    assert torch.equal(a.critic, b.critic) and torch.equal(a.actor, b.actor)
    with pytest.raises(ValueError, match="not of a batch of this shape"):
        BatchedSAC(spaces, [0, 1, 2], sac, buffer_size=20).load_state_dict(state)


def _filled(seeds: list[int], rng: np.random.Generator) -> tuple[BatchedSAC, list]:
    sac = SACConfig(learning_starts=0, batch_size=8, net_arch=(16, 16))
    spaces = AgentSpaces(3, np.array([-2.0]), np.array([2.0]))
    agents = BatchedSAC(spaces, seeds, sac, buffer_size=40)
    transitions = []
    for _ in range(30):
        obs = rng.standard_normal((len(seeds), 3))
        step = (obs, rng.uniform(-1, 1, (len(seeds), 1)), rng.standard_normal(len(seeds)))
        transitions.append((*step, obs + 0.1, rng.uniform(size=len(seeds)) < 0.1))
    for t in transitions[:20]:
        agents.replay_buffer.add(*t)
    for _ in range(3):
        agents.update()
    return agents, transitions


def test_retained_agents_go_on_exactly_as_in_the_full_batch():
    """Dropping agent 1 of three leaves agents 0 and 2 updating, acting and storing exactly as
    they would have beside it (weights, targets, entropy coefficients, Adam moments)."""
    full, transitions = _filled([0, 1, 2], np.random.default_rng(0))
    cut, _ = _filled([0, 1, 2], np.random.default_rng(0))
    cut.retain([0, 2])
    assert cut.n == 2 and cut.replay_buffer.rows.tolist() == [0, 2]
    kept = [0, 2]
    for t in transitions[20:]:
        full.replay_buffer.add(*t)
        cut.replay_buffer.add(*(np.asarray(x)[kept] for x in t))
        a, b = full.update(), cut.update()
        assert torch.equal(a.critic[kept], b.critic) and torch.equal(a.actor[kept], b.actor)
    obs = np.random.default_rng(1).standard_normal((3, 3)).astype(np.float32)
    assert np.array_equal(full.act(obs)[kept], cut.act(obs[kept]))
    for agent, row in enumerate(kept):
        mine, theirs = cut.sb3_state(agent), full.sb3_state(row)
        assert all(torch.equal(mine[k], theirs[k]) for k in mine), f"agent {row} drifted"
    moments = full.critic_optimizer.state[full.critic_w[0]]["exp_avg_sq"]
    assert torch.equal(
        cut.critic_optimizer.state[cut.critic_w[0]]["exp_avg_sq"], moments[[0, 1, 4, 5]]
    )
    assert torch.equal(cut.log_ent_coef, full.log_ent_coef[kept])


def test_retain_refuses_what_is_not_a_subset_and_a_resume_needs_the_same_agents():
    agents, _ = _filled([0, 1, 2], np.random.default_rng(0))
    for bad in ([], [2, 0], [0, 0], [3]):
        with pytest.raises(ValueError, match="cannot retain"):
            agents.retain(bad)
    agents.retain([1, 2])
    state = agents.state_dict()
    other, _ = _filled([0, 1, 2], np.random.default_rng(0))
    other.retain([0, 1])  # as many agents, other rows
    with pytest.raises(ValueError, match="other agents"):
        other.load_state_dict(state)
