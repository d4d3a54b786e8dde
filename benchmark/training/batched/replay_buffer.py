"""The replay buffers of N agents, stacked: SB3 2.9's ``ReplayBuffer`` for every agent at once.

Agent k's transitions are row ``rows[k]`` of tensors shaped ``(rows, capacity, ...)``; all
agents store one transition per env step, so one write position serves them all. As SB3's
(``stable_baselines3/common/buffers.py::ReplayBuffer``, ``optimize_memory_usage=False``,
``handle_timeout_termination=True``): a circular buffer of observations, next observations,
actions scaled to [-1, 1], rewards and terminations, sampled uniformly over the written slots.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch
from torch import Tensor

# The buffers' attributes, in the order of the saved state's tensors.
FIELDS = ("observations", "next_observations", "actions", "rewards", "dones")


class Batch(NamedTuple):
    """One minibatch for every agent (SB3's ``ReplayBufferSamples``, stacked).

    Attributes:
        observations: (N, B, obs_dim) float32 (uint8 for camera pixels).
        actions: (N, B, act_dim) float32, scaled to [-1, 1].
        next_observations: (N, B, obs_dim), as ``observations``.
        dones: (N, B, 1) float32: 1 where the episode terminated (not truncated).
        rewards: (N, B, 1) float32.
    """

    observations: Tensor
    actions: Tensor
    next_observations: Tensor
    dones: Tensor
    rewards: Tensor


class BatchedReplayBuffer:
    """One replay buffer per agent, the agents' buffers stacked along a leading axis.

    Args:
        n_agents: Agents, >= 1.
        capacity: Transitions each agent's buffer holds [transitions], >= 1.
        obs_dim: Observation length.
        act_dim: Action length.
        device: Where the tensors live.
        obs_dtype: How observations are stored: float32, or uint8 for camera pixels (a
            quarter of the memory; SB3 keeps the observation space's dtype too).
    """

    def __init__(
        self,
        n_agents: int,
        capacity: int,
        obs_dim: int,
        act_dim: int,
        device: torch.device,
        obs_dtype: torch.dtype = torch.float32,
    ) -> None:
        self.capacity = capacity
        self.device = device
        shape = (n_agents, capacity)
        # Uninitialised: ``sample`` reads only written slots, and a large empty tensor takes
        # memory page by page as transitions arrive (zeros would fill all of it at once).
        self.observations = torch.empty((*shape, obs_dim), dtype=obs_dtype, device=device)
        self.next_observations = torch.empty((*shape, obs_dim), dtype=obs_dtype, device=device)
        self.actions = torch.empty((*shape, act_dim), device=device)
        self.rewards = torch.empty((*shape, 1), device=device)
        self.dones = torch.empty((*shape, 1), device=device)
        # Agent k's row: ``retain`` drops agents without moving the buffers.
        self.rows = torch.arange(n_agents, device=device)
        self.pos = 0
        self.full = False

    def add(
        self,
        obs: np.ndarray,
        scaled_actions: np.ndarray,
        rewards: np.ndarray,
        next_obs: np.ndarray,
        terminated: np.ndarray,
    ) -> None:
        """Store one transition per agent (SB3's ``ReplayBuffer.add``; with
        ``handle_timeout_termination`` a truncated step stores done = 0, so ``terminated``
        is what goes in).

        Args:
            obs: (N, obs_dim).
            scaled_actions: (N, act_dim) in [-1, 1].
            rewards: (N,).
            next_obs: (N, obs_dim): the final observation where an episode ended.
            terminated: (N,) bool.
        """
        p, dev, rows = self.pos, self.device, self.rows
        f32, stored = torch.float32, self.observations.dtype
        self.observations[rows, p] = torch.as_tensor(obs, dtype=f32, device=dev).to(stored)
        self.next_observations[rows, p] = torch.as_tensor(next_obs, dtype=f32, device=dev).to(
            stored
        )
        self.actions[rows, p] = torch.as_tensor(scaled_actions, dtype=f32, device=dev)
        self.rewards[rows, p, 0] = torch.as_tensor(rewards, dtype=f32, device=dev)
        self.dones[rows, p, 0] = torch.as_tensor(terminated, dtype=f32, device=dev)
        self.pos += 1
        if self.pos == self.capacity:
            self.full, self.pos = True, 0

    def sample(self, batch_size: int, generators: list[torch.Generator]) -> Batch:
        """A uniform minibatch per agent over the written slots.

        Args:
            batch_size: Transitions per agent, B.
            generators: One per kept agent, in row order: agent k's indices are drawn from
                ``generators[k]`` (the agent's own stream, which its action noise shares).
        """
        upper = self.capacity if self.full else self.pos
        idx = torch.stack(
            [
                torch.randint(0, upper, (batch_size,), generator=g, device=self.device)
                for g in generators
            ]
        )
        rows = self.rows.unsqueeze(1)
        return Batch(
            self.observations[rows, idx],
            self.actions[rows, idx],
            self.next_observations[rows, idx],
            self.dones[rows, idx],
            self.rewards[rows, idx],
        )

    def fill_random(self, seed: int) -> None:
        """Fill every slot with random transitions (observations, next observations and
        actions standard normal, rewards uniform on [0, 1)), for timing updates."""
        g = torch.Generator(device=self.observations.device).manual_seed(seed)
        for buffer in (self.observations, self.next_observations, self.actions):
            buffer.normal_(generator=g)
        self.rewards.uniform_(generator=g)
        self.pos, self.full = 0, True

    def retain(self, keep: Tensor) -> None:
        """Keep the agents at positions ``keep`` (ascending): their rows, not moved."""
        self.rows = self.rows[keep]

    def tensors(self) -> list[Tensor]:
        """The buffers, in the order of ``FIELDS``."""
        return [getattr(self, name) for name in FIELDS]

    def take_over(self, saved: list[Tensor], pos: int, full: bool) -> None:
        """Become the saved buffers (``tensors()`` of a buffer of this shape and these rows):
        the tensors themselves, moved to the device, not copies, so a resumed batch holds
        them once."""
        for name, tensor in zip(FIELDS, saved, strict=True):
            dtype = getattr(self, name).dtype  # float32, or uint8 pixels
            setattr(self, name, tensor.to(device=self.device, dtype=dtype))
        self.pos, self.full = pos, full
