"""Batched evaluation: every run of a batch evaluates together, one actor forward per step.

Each run gets exactly what ``hfbench.training.evaluation.evaluate`` gives it for its SB3
policy: its own new env (wrapped in ``EvalProbe`` and SB3's ``Monitor``), reset once with
``eval_seed(seed)`` and then once per episode from the env's generator (the calls SB3's
``evaluate_policy`` makes through its ``DummyVecEnv``), the observation cast to the
observation space's dtype, the deterministic action tanh of the actor's mean unscaled to the
env's bounds (``BasePolicy.predict``), returns and lengths from ``Monitor``. What is shared
is the step: the observations of all runs still evaluating go through one stacked forward of
their actors (``StackedActors``), then each env steps; a run that has done its
``eval_episodes`` drops out of the stack and the others go on.

The actors are built from the SB3 policy state of each run (the weights its policy file
holds, fp32 whatever precision the batch trained in, as the SB3 policy evaluates), not from
``BatchedSAC``'s live networks: a run stopped by its episode budget has left those, and their
``(in, out)`` layout or bf16 autocast round differently from SB3's ``nn.Linear``. Stored as
``nn.Linear`` stores them (``(out, in)``, contiguous per agent), ``torch.baddbmm`` over the
stack gives SB3's bits for the 256-wide layers; but torch picks its CPU kernel by shape, and
for some shapes (the pendulum's one-wide head, on the Xeon measured) the batched one
rounds differently. So each layer's batched product is checked against
``torch.nn.functional.linear`` on a probe whenever a stack is built, and where it differs
that layer is computed agent by agent with SB3's own call. The actions are then SB3's
``predict``'s and the returns, lengths, lap completions and lateral offsets those of the
per-run evaluation, bit for bit (``tests/benchmark/training/test_batched_evaluation.py``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import torch
from gymnasium import spaces
from stable_baselines3.common.monitor import Monitor
from torch import Tensor
from torch.nn import functional

from hfbench.protocol.builders import make_env
from hfbench.protocol.config import RunConfig
from hfbench.protocol.seeds import eval_seed
from hfbench.training.evaluation import EvalProbe, Evaluation

LATENT_PI = "actor.latent_pi"  # SB3 SACPolicy: Sequential(Linear, ReLU, ...), Linear at 2k
MU = "actor.mu"  # the mean head; the log-std head is not needed by a deterministic action
PROBE_SEED = 0  # the probe's own generator: checking a layer draws nothing from torch's


def actor_layers(state: Mapping[str, Tensor]) -> list[str]:
    """The prefixes of an SB3 ``SACPolicy`` state's actor layers, input first."""
    hidden = 0
    while f"{LATENT_PI}.{2 * hidden}.weight" in state:
        hidden += 1
    return [*(f"{LATENT_PI}.{2 * k}" for k in range(hidden)), MU]


class StackedActors:
    """The deterministic actions of several SB3 SAC actors in one forward.

    Args:
        states: Per agent its SB3 ``SACPolicy.state_dict()`` (only the actor's entries are
            read); all of one architecture.
        low: (n, act_dim) lower action bounds per agent, the action space's dtype.
        high: (n, act_dim) upper action bounds.

    Raises:
        ValueError: No states, or bounds that do not match them.
    """

    def __init__(
        self, states: Sequence[Mapping[str, Tensor]], low: np.ndarray, high: np.ndarray
    ) -> None:
        if not states or low.shape[0] != len(states) or high.shape != low.shape:
            raise ValueError("one state and one row of bounds per agent")
        self.states = list(states)
        self.low, self.high = low, high
        names = actor_layers(states[0])
        self.weights = [
            torch.stack([s[f"{n}.weight"].detach().float() for s in states]) for n in names
        ]  # per layer (n, out, in), as nn.Linear's weight
        self.biases = [
            torch.stack([s[f"{n}.bias"].detach().float() for s in states]) for n in names
        ]  # per layer (n, out)
        self.batched = [self._batched_is_exact(k) for k in range(len(names))]

    @property
    def n(self) -> int:
        """Number of agents."""
        return len(self.states)

    def _product(self, k: int, x: Tensor, batched: bool) -> Tensor:
        """Layer ``k`` on x (n, 1, in): (n, 1, out)."""
        w, b = self.weights[k], self.biases[k]
        if batched:
            return torch.baddbmm(b.unsqueeze(1), x, w.mT)
        return torch.stack([functional.linear(x[g], w[g], b[g]) for g in range(self.n)])

    def _batched_is_exact(self, k: int) -> bool:
        """Whether ``baddbmm`` over the stack gives ``functional.linear``'s bits for layer
        ``k`` (the kernel is chosen by shape, so one probe decides for all inputs)."""
        generator = torch.Generator().manual_seed(PROBE_SEED)
        n_in = self.weights[k].shape[2]
        x = torch.randn(self.n, 1, n_in, generator=generator)
        return torch.equal(self._product(k, x, True), self._product(k, x, False))

    @torch.no_grad()
    def act(self, obs: np.ndarray) -> np.ndarray:
        """Every agent's deterministic action for its observation (SB3's ``predict`` with
        ``deterministic=True``).

        Args:
            obs: (n, obs_dim) float32 flat observations.

        Returns:
            (n, act_dim) actions in env units, the bounds' dtype.
        """
        x = torch.as_tensor(obs, dtype=torch.float32).unsqueeze(1)
        last = len(self.weights) - 1
        for k in range(last + 1):
            x = self._product(k, x, self.batched[k])
            if k < last:
                x = torch.relu(x)
        scaled = torch.tanh(x[:, 0]).numpy()
        return self.low + (0.5 * (scaled + 1.0) * (self.high - self.low))  # unscale_action

    def keep(self, agents: list[int]) -> StackedActors:
        """The actors of ``agents`` (indices in this stack's order) stacked anew."""
        return StackedActors([self.states[g] for g in agents], self.low[agents], self.high[agents])


class _EvalEpisodes:
    """One run's evaluation env and its episodes so far, stepped as ``evaluate_policy``
    steps a one-env ``DummyVecEnv``."""

    def __init__(self, config: RunConfig) -> None:
        self.config = config
        self.probe = EvalProbe(make_env(config))
        self.env = Monitor(self.probe)
        space = self.env.observation_space
        actions = self.env.action_space
        # The batched trainer trains MLPs on Box observations and actions.
        assert isinstance(space, spaces.Box) and isinstance(actions, spaces.Box)
        self.space = space
        self.low, self.high = actions.low, actions.high
        self.returns: list[float] = []
        self.lengths: list[int] = []
        self.env.reset(seed=eval_seed(config.seed))
        observation, _ = self.env.reset(seed=None)  # DummyVecEnv.reset: the seed used once
        self.obs = self._flat(observation)

    def _flat(self, observation: Any) -> np.ndarray:
        # DummyVecEnv's buffer holds the space's dtype; SB3's preprocessing then .float()s.
        buffer = np.zeros(self.space.shape, dtype=self.space.dtype)
        buffer[...] = observation
        return buffer.reshape(-1).astype(np.float32)

    @property
    def done(self) -> bool:
        """All the run's evaluation episodes have ended."""
        return len(self.returns) >= self.config.eval_episodes

    def step(self, action: np.ndarray) -> None:
        """Step the env with ``action``, end the episode and reset where it ends (not after
        the last: that reset, which ``DummyVecEnv`` makes, changes no result)."""
        observation, _, terminated, truncated, info = self.env.step(action)
        if terminated or truncated:
            self.returns.append(float(info["episode"]["r"]))  # Monitor's, as evaluate_policy
            self.lengths.append(int(info["episode"]["l"]))
            if self.done:
                return
            observation, _ = self.env.reset()
        self.obs = self._flat(observation)

    def evaluation(self) -> Evaluation:
        """The episodes' ``Evaluation``, as ``hfbench.training.evaluation.evaluate`` builds it."""
        n = len(self.returns)
        lateral = [float(v) for v in self.probe.abs_lateral[:n] if v is not None]
        return Evaluation(
            returns=list(self.returns),
            lengths=list(self.lengths),
            successes=self.probe.successes[:n],
            mean_abs_lateral=lateral if len(lateral) == n else None,
        )

    def close(self) -> None:
        """Close the env."""
        self.env.close()


def evaluate_batch(
    configs: Sequence[RunConfig], states: Sequence[Mapping[str, Tensor]]
) -> list[Evaluation]:
    """``config.eval_episodes`` deterministic episodes of every run, stepped together.

    The batched trainer closes the training envs first (their SUMO worlds and camera
    scenes); traffic envs beyond a process's first run their worlds in processes of their own.

    Args:
        configs: The runs (any ``eval_episodes`` >= 0 each).
        states: Per run its trained policy's SB3 ``SACPolicy.state_dict()``.

    Returns:
        Per run, in order, its ``Evaluation`` (empty for ``eval_episodes == 0``), equal to
        what ``evaluate`` gives for the same policy.
    """
    if len(configs) != len(states):
        raise ValueError("one policy state per run")
    evaluations = [Evaluation() for _ in configs]
    todo = [i for i, c in enumerate(configs) if c.eval_episodes > 0]
    if not todo:
        return evaluations
    opened: list[_EvalEpisodes] = []
    try:
        for i in todo:
            opened.append(_EvalEpisodes(configs[i]))
        running = list(opened)
        low, high = np.stack([r.low for r in running]), np.stack([r.high for r in running])
        actors = StackedActors([states[i] for i in todo], low, high)
        while running:
            actions = actors.act(np.stack([r.obs for r in running]))
            for episodes, action in zip(running, actions, strict=True):
                episodes.step(action)
            keep = [k for k, r in enumerate(running) if not r.done]
            if len(keep) < len(running):
                running = [running[k] for k in keep]
                if keep:
                    actors = actors.keep(keep)
        for i, episodes in zip(todo, opened, strict=True):
            evaluations[i] = episodes.evaluation()
    finally:
        for episodes in opened:
            episodes.close()
    return evaluations
