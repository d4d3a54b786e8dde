"""SAC for N agents at once: SB3 2.9's SAC at its defaults, written once in torch with every
network stacked along a leading agent axis.

Each agent has its own actor, twin critics, target critics, entropy coefficient, replay
buffer (``replay_buffer.py``) and torch generator; one ``update()`` is one SB3 gradient step
for every agent. The networks are stacks of weights shaped ``(G, in, out)`` multiplied with
``torch.baddbmm`` (G = N for the actor, 2N for the critics). Adam acts elementwise, so one
Adam over the stacked tensors is exactly N independent Adams. The losses are summed over
agents before ``backward``: no agent's gradient depends on another agent's data.

What follows SB3 (``stable_baselines3/sac/sac.py::SAC.train``, ``sac/policies.py``,
``common/distributions.py::SquashedDiagGaussianDistribution``) is noted where it matters.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import torch
from torch import Tensor

from hfbench.protocol.config import SACConfig
from hfbench.records.provenance import cpu_has_native_bf16
from hfbench.training.batched.heap_memory import keep_freed_memory
from hfbench.training.batched.image_features import FEATURES, StackedNatureCNN
from hfbench.training.batched.narrow_linear import NARROW_OUTPUTS, narrow_linear
from hfbench.training.batched.replay_buffer import Batch, BatchedReplayBuffer

LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # sac/policies.py: the actor's log-std clamp
SQUASH_EPSILON = 1e-6  # SquashedDiagGaussianDistribution: log(1 - tanh^2 + eps)
ENT_COEF_INIT = 1.0  # ent_coef="auto": log_ent_coef starts at log(1.0)
HALF_LOG_2PI = 0.5 * math.log(2.0 * math.pi)


class Losses(NamedTuple):
    """Per-agent losses of one update, each (N,) float32 (as SB3 logs them)."""

    actor: Tensor
    critic: Tensor
    ent_coef: Tensor
    ent_coef_value: Tensor


def resolve_device(name: str) -> torch.device:
    """``"auto"`` is CUDA where available, else the CPU.

    Raises:
        ValueError: ``"cuda"`` asked for on a machine without CUDA.
    """
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: no CUDA device is available")
    if name not in ("cpu", "cuda"):
        raise ValueError(f"unknown device {name!r} (choose from: auto, cpu, cuda)")
    return torch.device(name)


def resolve_precision(name: str, device: torch.device) -> str:
    """``"auto"`` is bf16 where the hardware computes it natively, fp32 otherwise.

    Raises:
        ValueError: An unknown name, or bf16 on a CUDA device without bf16 support.
    """
    if name not in ("auto", "fp32", "bf16"):
        raise ValueError(f"unknown precision {name!r} (choose from: auto, fp32, bf16)")
    if device.type == "cuda":
        supported = torch.cuda.is_bf16_supported()
        if name == "bf16" and not supported:
            raise ValueError("--precision bf16: this CUDA device does not support bf16")
        return "bf16" if name == "auto" and supported else ("fp32" if name == "auto" else name)
    if name == "auto":
        return "bf16" if cpu_has_native_bf16() else "fp32"
    return name


def _linear_init(generator: torch.Generator, n_in: int, n_out: int) -> tuple[Tensor, Tensor]:
    # torch.nn.Linear's default init, which SB3's SAC keeps (no orthogonal init for SAC):
    # kaiming_uniform(a=sqrt(5)) on the weight and U(+-1/sqrt(fan_in)) on the bias, both
    # amount to U(-1/sqrt(n_in), 1/sqrt(n_in)).
    bound = 1.0 / math.sqrt(n_in)
    w = torch.empty(n_in, n_out).uniform_(-bound, bound, generator=generator)
    b = torch.empty(1, n_out).uniform_(-bound, bound, generator=generator)
    return w, b


def _step(
    optimizer: torch.optim.Optimizer, params: list[Tensor], grads: tuple[Tensor, ...]
) -> None:
    """One optimiser step with gradients computed by ``torch.autograd.grad``."""
    optimizer.zero_grad()
    for p, g in zip(params, grads, strict=True):
        p.grad = g
    optimizer.step()


def _cut_optimizer(
    optimizer: torch.optim.Optimizer,
    params: list[Tensor],
    rows: Tensor | list[Tensor],
    lr: float,
    fused: bool = False,
) -> torch.optim.Adam:
    """A new Adam over ``params`` with ``optimizer``'s state cut to ``rows`` of each tensor
    (its moments; the step count is shared); ``rows`` may differ per tensor (a list)."""
    per_param = rows if isinstance(rows, list) else [rows] * len(params)
    saved = optimizer.state_dict()  # its entries are the optimiser's own: build new ones
    saved["state"] = {
        index: {
            name: value[per_param[index]] if value.dim() > 0 else value
            for name, value in entry.items()
        }
        for index, entry in saved["state"].items()
    }
    cut = torch.optim.Adam(params, lr=lr, fused=fused)
    cut.load_state_dict(saved)
    return cut


def mlp(x: Tensor, weights: list[Tensor], biases: list[Tensor]) -> Tensor:
    """Stacked MLP with ReLU between layers, none after the last (a last layer of few
    outputs through ``narrow_linear``).

    Args:
        x: (G, B, in).
        weights: Per layer (G, in_k, out_k).
        biases: Per layer (G, 1, out_k).

    Returns:
        (G, B, out_last).
    """
    last = len(weights) - 1
    for k, (w, b) in enumerate(zip(weights, biases, strict=True)):
        if k == last and w.shape[-1] <= NARROW_OUTPUTS:
            return narrow_linear(x, w, b)
        x = torch.baddbmm(b, x, w)  # under autocast its bias is cast once, as the weight
        if k < last:
            x = torch.relu_(x)
    return x


@dataclass
class AgentSpaces:
    """What the agents' networks need to know of their env (the same for all agents).

    Attributes:
        obs_dim: Length of the flat observation.
        action_low: (act_dim,) lower action bounds, env units.
        action_high: (act_dim,) upper action bounds, env units.
        image_shape: ``(height, width, channels)`` of an image observation (``camera``:
            uint8 pixels, seen through SB3's ``NatureCNN``, ``image_features.py``), or None
            for a vector one (seen by the MLPs directly).
    """

    obs_dim: int
    action_low: np.ndarray
    action_high: np.ndarray
    image_shape: tuple[int, int, int] | None = None

    @property
    def act_dim(self) -> int:
        """Length of the action."""
        return int(self.action_low.shape[0])


class BatchedSAC:
    """N SAC agents trained together, one gradient step for all per ``update()``.

    Args:
        spaces: Observation length and action bounds shared by all agents.
        seeds: One seed per agent (its weights, minibatches and action noise), >= 0.
        sac: Hyper-parameters (SB3 defaults; ``torch_threads`` is ignored here).
        buffer_size: Replay capacity per agent [transitions], >= 1.
        device: Where networks and buffers live.
        precision: ``"fp32"`` or ``"bf16"`` (autocast on the matrix products).
    """

    def __init__(
        self,
        spaces: AgentSpaces,
        seeds: list[int],
        sac: SACConfig,
        buffer_size: int,
        device: torch.device | str = "cpu",
        precision: str = "fp32",
    ) -> None:
        # Adam's second moments and the critics' gradients reach denormal magnitudes, which
        # x86 cores compute tens of times slower; flushing them to zero (a process-wide
        # setting, as SB3 leaves it off) makes the update about a quarter faster and changes
        # no value above 1e-38.
        torch.set_flush_denormal(True)
        keep_freed_memory()  # the update's temporaries on warm pages (heap_memory.py)
        self.spaces = spaces
        self.n = len(seeds)
        self.sac = sac
        self.device = torch.device(device)
        self.precision = precision
        self.target_entropy = float(-np.prod((spaces.act_dim,)).astype(np.float32))
        dev = self.device
        self.generators = [torch.Generator(device=dev).manual_seed(int(s)) for s in seeds]
        init_generators = [torch.Generator().manual_seed(int(s)) for s in seeds]
        obs_dim, act_dim = spaces.obs_dim, spaces.act_dim
        hidden = list(sac.net_arch)
        image = spaces.image_shape
        # Images: each of actor, critic and target critic sees them through its own
        # NatureCNN (SB3's CnnPolicy for SAC), whose features the MLPs then take.
        self.actor_cnn: StackedNatureCNN | None = None
        self.critic_cnn: StackedNatureCNN | None = None
        self.target_cnn: StackedNatureCNN | None = None
        features = obs_dim
        if image is not None:
            self.actor_cnn = StackedNatureCNN(init_generators, image, dev)
            features = FEATURES
        # Actor: latent_pi (obs -> hidden...) then one head holding mu and log_std side by side.
        actor_sizes = [features, *hidden]
        self.actor_w, self.actor_b = self._stack_layers(init_generators, actor_sizes, 1)
        heads = [self._head(g, hidden[-1], act_dim) for g in init_generators]
        self.actor_w.append(torch.stack([h[0] for h in heads]).to(dev).requires_grad_())
        self.actor_b.append(torch.stack([h[1] for h in heads]).to(dev).requires_grad_())
        if image is not None:
            self.critic_cnn = StackedNatureCNN(init_generators, image, dev)
        critic_sizes = [features + act_dim, *hidden, 1]
        self.critic_w, self.critic_b = self._stack_layers(init_generators, critic_sizes, 2)
        self.target_w = [w.detach().clone() for w in self.critic_w]
        self.target_b = [b.detach().clone() for b in self.critic_b]
        if self.critic_cnn is not None:
            self.target_cnn = copy.copy(self.critic_cnn)
            self.target_cnn.set_params([t.detach().clone() for t in self.critic_cnn.params()])
        self.log_ent_coef = torch.full(
            (self.n, 1), math.log(ENT_COEF_INIT), device=dev
        ).requires_grad_()
        lr = sac.learning_rate
        # SB3's SACPolicy passes no optimizer_kwargs: torch's Adam defaults (eps 1e-8).
        self.actor_optimizer = torch.optim.Adam(self.actor_params(), lr=lr, fused=True)
        self.critic_optimizer = torch.optim.Adam(self.critic_params(), lr=lr, fused=True)
        self.ent_coef_optimizer = torch.optim.Adam([self.log_ent_coef], lr=lr)
        # Pixels stay uint8 in the buffers, as SB3's ReplayBuffer keeps the space's dtype.
        obs_dtype = torch.float32 if image is None else torch.uint8
        self.replay_buffer = BatchedReplayBuffer(
            self.n, buffer_size, obs_dim, act_dim, dev, obs_dtype=obs_dtype
        )
        self.low = torch.as_tensor(spaces.action_low, dtype=torch.float32, device=dev)
        self.high = torch.as_tensor(spaces.action_high, dtype=torch.float32, device=dev)
        self.updates = 0

    # ------------------------------------------------------------------ construction

    def _stack_layers(
        self, generators: list[torch.Generator], sizes: list[int], per_agent: int
    ) -> tuple[list[Tensor], list[Tensor]]:
        ws: list[list[Tensor]] = [[] for _ in range(len(sizes) - 1)]
        bs: list[list[Tensor]] = [[] for _ in range(len(sizes) - 1)]
        for g in generators:
            for _ in range(per_agent):
                for k in range(len(sizes) - 1):
                    w, b = _linear_init(g, sizes[k], sizes[k + 1])
                    ws[k].append(w)
                    bs[k].append(b)
        dev = self.device
        return (
            [torch.stack(w).to(dev).requires_grad_() for w in ws],
            [torch.stack(b).to(dev).requires_grad_() for b in bs],
        )

    @staticmethod
    def _head(g: torch.Generator, n_in: int, act_dim: int) -> tuple[Tensor, Tensor]:
        mu_w, mu_b = _linear_init(g, n_in, act_dim)
        ls_w, ls_b = _linear_init(g, n_in, act_dim)
        return torch.cat([mu_w, ls_w], dim=1), torch.cat([mu_b, ls_b], dim=1)

    def actor_params(self) -> list[Tensor]:
        """The actor's stacked weights and biases (its CNN's last, with images)."""
        cnn = [] if self.actor_cnn is None else self.actor_cnn.params()
        return [*self.actor_w, *self.actor_b, *cnn]

    def critic_params(self) -> list[Tensor]:
        """Both critics' stacked weights and biases (agent i's critics at 2i and 2i+1), then
        with images their shared CNN's (agent i's at i)."""
        cnn = [] if self.critic_cnn is None else self.critic_cnn.params()
        return [*self.critic_w, *self.critic_b, *cnn]

    def target_params(self) -> list[Tensor]:
        """The target critics' tensors, in ``critic_params``'s order."""
        cnn = [] if self.target_cnn is None else self.target_cnn.params()
        return [*self.target_w, *self.target_b, *cnn]

    def _autocast(self) -> Any:
        return torch.autocast(
            self.device.type, dtype=torch.bfloat16, enabled=self.precision == "bf16"
        )

    # ------------------------------------------------------------------ networks

    def actor_forward(self, obs: Tensor) -> tuple[Tensor, Tensor]:
        """Mean and clamped log-std of the pre-squash Gaussian.

        Args:
            obs: (N, B, obs_dim).

        Returns:
            Two (N, B, act_dim) float32 tensors.
        """
        with self._autocast():
            x = obs if self.actor_cnn is None else self.actor_cnn(obs)
            out = mlp(x, self.actor_w, self.actor_b)
        out = out.float()
        act_dim = self.spaces.act_dim
        mean, log_std = out[..., :act_dim], out[..., act_dim:]
        return mean, torch.clamp(log_std, LOG_STD_MIN, LOG_STD_MAX)

    def action_log_prob(self, obs: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
        """Reparameterised squashed action and its log-probability (SB3's
        ``Actor.action_log_prob``).

        Args:
            obs: (N, B, obs_dim).
            noise: (N, B, act_dim) standard normal draws.

        Returns:
            Actions (N, B, act_dim) in [-1, 1] and log-probabilities (N, B, 1).
        """
        mean, log_std = self.actor_forward(obs)
        std = torch.ones_like(mean) * log_std.exp()
        gaussian = mean + noise * std
        actions = torch.tanh(gaussian)
        # torch.distributions.Normal.log_prob, then the tanh correction of
        # SquashedDiagGaussianDistribution.log_prob.
        log_prob = -((gaussian - mean) ** 2) / (2 * std**2) - std.log() - HALF_LOG_2PI
        log_prob = log_prob.sum(dim=-1) - torch.log(1 - actions**2 + SQUASH_EPSILON).sum(dim=-1)
        return actions, log_prob.unsqueeze(-1)

    def q_values(
        self,
        weights: list[Tensor],
        biases: list[Tensor],
        obs: Tensor,
        actions: Tensor,
        cnn: StackedNatureCNN | None = None,
    ) -> Tensor:
        """Both critics' Q-values.

        Args:
            weights: Critic or target-critic weights, per layer (2N, in, out).
            biases: Matching biases (2N, 1, out).
            obs: (N, B, obs_dim).
            actions: (N, B, act_dim), scaled.
            cnn: With images, the critic's or target critic's CNN (one per agent, shared
                by its two critics).

        Returns:
            (N, 2, B) float32.
        """
        if cnn is not None:
            with self._autocast():
                obs = cnn(obs).to(actions.dtype)
        x = torch.cat([obs, actions], dim=-1)
        x = x.repeat_interleave(2, dim=0)  # (2N, B, in): agent i feeds critics 2i and 2i+1
        with self._autocast():
            q = mlp(x, weights, biases)
        return q.float().view(self.n, 2, -1)

    def _normal(self, batch: int) -> Tensor:
        # One draw per agent from its own generator: agents never share a random stream.
        act_dim = self.spaces.act_dim
        return torch.stack(
            [
                torch.empty(batch, act_dim, device=self.device).normal_(generator=g)
                for g in self.generators
            ]
        )

    # ------------------------------------------------------------------ acting

    def scale_action(self, action: Tensor) -> Tensor:
        """Env units -> [-1, 1] (SB3's ``BasePolicy.scale_action``)."""
        return 2.0 * ((action - self.low) / (self.high - self.low)) - 1.0

    def unscale_action(self, scaled: Tensor) -> Tensor:
        """[-1, 1] -> env units (SB3's ``BasePolicy.unscale_action``)."""
        return self.low + 0.5 * (scaled + 1.0) * (self.high - self.low)

    @torch.no_grad()
    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Every agent's action for its observation, in env units.

        Args:
            obs: (N, obs_dim).
            deterministic: tanh of the mean instead of a sample.

        Returns:
            (N, act_dim) float32.
        """
        x = torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(1)
        mean, log_std = self.actor_forward(x)
        if deterministic:
            scaled = torch.tanh(mean)
        else:
            scaled = torch.tanh(mean + self._normal(1).view_as(mean) * log_std.exp())
        return self.unscale_action(scaled[:, 0]).cpu().numpy().astype(np.float32)

    # ------------------------------------------------------------------ learning

    def update(
        self, batch: Batch | None = None, noise: tuple[Tensor, Tensor] | None = None
    ) -> Losses:
        """One SB3 gradient step for every agent (``SAC.train`` with ``gradient_steps=1``).

        Args:
            batch: The minibatch; sampled from the buffers when None.
            noise: The two (N, B, act_dim) standard normal draws SB3 makes (actions at the
                batch's observations, then at its next observations); drawn when None.

        Returns:
            Per-agent losses and the entropy coefficient used.
        """
        sac = self.sac
        if batch is None:
            batch = self.replay_buffer.sample(sac.batch_size, self.generators)
        b = batch.observations.shape[1]
        # Two autocast regions: inside one, each weight is cast to bf16 once (autocast caches
        # the casts of leaf tensors), not at every product; the critic's optimiser step
        # ends the first, so the actor's loss sees the stepped critic, as in SB3.
        with self._autocast():
            noise_pi = self._normal(b) if noise is None else noise[0]
            actions_pi, log_prob = self.action_log_prob(batch.observations, noise_pi)

            # Entropy coefficient: the loss uses log_ent_coef, the rest its value before the
            # step.
            ent_coef = torch.exp(self.log_ent_coef.detach())  # (N, 1)
            ent_terms = (log_prob + self.target_entropy).detach()
            ent_coef_loss = -(self.log_ent_coef.unsqueeze(1) * ent_terms).mean(dim=(1, 2))
            self.ent_coef_optimizer.zero_grad()
            ent_coef_loss.sum().backward()
            self.ent_coef_optimizer.step()

            with torch.no_grad():
                noise_next = self._normal(b) if noise is None else noise[1]
                next_actions, next_log_prob = self.action_log_prob(
                    batch.next_observations, noise_next
                )
                next_q = self.q_values(
                    self.target_w,
                    self.target_b,
                    batch.next_observations,
                    next_actions,
                    self.target_cnn,
                )
                next_q = next_q.min(dim=1).values.unsqueeze(-1)  # (N, B, 1)
                next_q = next_q - ent_coef.unsqueeze(1) * next_log_prob
                target_q = batch.rewards + (1 - batch.dones) * sac.gamma * next_q

            current_q = self.q_values(
                self.critic_w, self.critic_b, batch.observations, batch.actions, self.critic_cnn
            )
            # 0.5 * sum over both critics of F.mse_loss, per agent.
            critic_loss = 0.5 * ((current_q - target_q.transpose(1, 2)) ** 2).mean(dim=2).sum(1)
            critic_params = self.critic_params()
            grads = torch.autograd.grad(critic_loss.sum(), critic_params)
        _step(self.critic_optimizer, critic_params, grads)

        with self._autocast():
            q_pi = self.q_values(
                self.critic_w, self.critic_b, batch.observations, actions_pi, self.critic_cnn
            )
            min_q_pi = q_pi.min(dim=1).values.unsqueeze(-1)  # (N, B, 1)
            actor_loss = (ent_coef.unsqueeze(1) * log_prob - min_q_pi).mean(dim=(1, 2))
            actor_params = self.actor_params()
            # Only the actor's gradient: SB3 also fills the critic's, then zeroes it unused.
            grads = torch.autograd.grad(actor_loss.sum(), actor_params)
        _step(self.actor_optimizer, actor_params, grads)

        with torch.no_grad():  # common/utils.py::polyak_update, every step
            targets = self.target_params()
            torch._foreach_mul_(targets, 1 - sac.tau)
            torch._foreach_add_(targets, [p.detach() for p in critic_params], alpha=sac.tau)
        self.updates += 1
        return Losses(
            actor_loss.detach(),
            critic_loss.detach(),
            ent_coef_loss.detach(),
            ent_coef.squeeze(1),
        )

    # ------------------------------------------------------------------ shrinking

    def retain(self, agents: list[int]) -> None:
        """Keep only ``agents`` (indices in the current order, ascending, at least one) and
        drop the rest, so that updates cost only what the kept agents need.

        Their networks, Adam moments and random streams are carried over unchanged, so each
        kept agent goes on exactly as it would have in the larger batch. The replay buffers
        are not moved: the kept agents' rows stay where they are (``replay_buffer.rows``).

        Raises:
            ValueError: ``agents`` is empty, unsorted, repeats or is out of range.
        """
        if not agents or agents != sorted(set(agents)) or not 0 <= agents[0] <= agents[-1] < self.n:
            raise ValueError(f"cannot retain agents {agents} of a batch of {self.n}")
        keep = torch.as_tensor(agents, dtype=torch.long, device=self.device)
        pairs = torch.stack([2 * keep, 2 * keep + 1], dim=1).reshape(-1)  # their critics
        lr = self.sac.learning_rate
        actor_layers, critic_layers = len(self.actor_w), len(self.critic_w)

        def cut(params: list[Tensor], rows: list[Tensor]) -> list[Tensor]:
            return [t.detach()[r].requires_grad_() for t, r in zip(params, rows, strict=True)]

        # The critics' MLPs hold two rows per agent, their shared CNN (images) one.
        critic_rows = [pairs] * (2 * critic_layers)
        critic_rows += [keep] * (len(self.critic_params()) - len(critic_rows))
        actor = cut(self.actor_params(), [keep] * len(self.actor_params()))
        critic = cut(self.critic_params(), critic_rows)
        (ent,) = cut([self.log_ent_coef], [keep])
        self.actor_optimizer = _cut_optimizer(self.actor_optimizer, actor, keep, lr, fused=True)
        self.critic_optimizer = _cut_optimizer(
            self.critic_optimizer, critic, critic_rows, lr, fused=True
        )
        self.ent_coef_optimizer = _cut_optimizer(self.ent_coef_optimizer, [ent], keep, lr)
        targets = [t[r] for t, r in zip(self.target_params(), critic_rows, strict=True)]
        self.actor_w, self.actor_b = actor[:actor_layers], actor[actor_layers : 2 * actor_layers]
        self.critic_w = critic[:critic_layers]
        self.critic_b = critic[critic_layers : 2 * critic_layers]
        self.target_w = targets[:critic_layers]
        self.target_b = targets[critic_layers : 2 * critic_layers]
        if self.actor_cnn is not None:
            self.actor_cnn.set_params(actor[2 * actor_layers :])
        if self.critic_cnn is not None and self.target_cnn is not None:
            self.critic_cnn.set_params(critic[2 * critic_layers :])
            self.target_cnn.set_params(targets[2 * critic_layers :])
        self.log_ent_coef = ent
        self.generators = [self.generators[k] for k in agents]
        self.replay_buffer.retain(keep)
        self.n = len(agents)

    # ------------------------------------------------------------------ state

    def state_dict(self) -> dict[str, Any]:
        """Everything that determines future updates: weights, optimisers, buffers,
        generators, counters (CPU tensors, for ``torch.save``)."""
        cpu = [t.detach().cpu() for t in self._tensors()]
        buffer = self.replay_buffer
        return {
            "tensors": cpu,
            "actor_optimizer": self.actor_optimizer.state_dict(),
            "critic_optimizer": self.critic_optimizer.state_dict(),
            "ent_coef_optimizer": self.ent_coef_optimizer.state_dict(),
            "generators": [g.get_state() for g in self.generators],
            "buffer_rows": buffer.rows.cpu(),
            "pos": buffer.pos,
            "full": buffer.full,
            "updates": self.updates,
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Inverse of ``state_dict``. The replay buffers become the saved tensors themselves
        (moved to the device) rather than copies: a resumed batch then holds its buffers
        once, not twice (the unwritten pages of a new batch's buffers are never touched).
        ``state`` is taken over: do not use it again.

        Raises:
            ValueError: A saved tensor's shape is not this batch's, or the saved state holds
                other agents (``retain`` this batch to the saved agents first).
        """
        saved_tensors = state["tensors"]
        own = self._tensors()
        if len(saved_tensors) != len(own) or any(
            t.shape != saved.shape for t, saved in zip(own, saved_tensors, strict=True)
        ):
            raise ValueError("the saved state is not of a batch of this shape")
        if not torch.equal(state["buffer_rows"], self.replay_buffer.rows.cpu()):
            raise ValueError("the saved state holds other agents than this batch")
        learned = len(own) - len(self.replay_buffer.tensors())
        with torch.no_grad():
            for t, saved in zip(own[:learned], saved_tensors[:learned], strict=True):
                t.copy_(saved)
        self.replay_buffer.take_over(saved_tensors[learned:], state["pos"], state["full"])
        self.actor_optimizer.load_state_dict(state["actor_optimizer"])
        self.critic_optimizer.load_state_dict(state["critic_optimizer"])
        self.ent_coef_optimizer.load_state_dict(state["ent_coef_optimizer"])
        for g, saved in zip(self.generators, state["generators"], strict=True):
            g.set_state(saved)
        self.updates = state["updates"]

    def _tensors(self) -> list[Tensor]:
        return [
            *self.actor_params(),
            *self.critic_params(),
            *self.target_params(),
            self.log_ent_coef,
            *self.replay_buffer.tensors(),  # last: ``load_state_dict`` takes them over
        ]

    # ------------------------------------------------------------------ SB3 interop

    def sb3_state(self, agent: int) -> dict[str, Tensor]:
        """Agent ``agent``'s networks as the ``state_dict`` of SB3's default ``SACPolicy``
        (MlpPolicy: ``actor.latent_pi``, ``actor.mu``, ``actor.log_std``,
        ``critic.qf0/qf1``, ``critic_target.qf0/qf1``; with images ``CnnPolicy``'s, which
        adds each one's ``features_extractor``)."""
        act_dim = self.spaces.act_dim
        out: dict[str, Tensor] = {}

        def put(prefix: str, w: Tensor, b: Tensor) -> None:
            # SB3's nn.Linear stores weight (out, in); ours is (in, out). Copies, never views
            # of the live parameters: a run's final state must not change with later updates.
            out[f"{prefix}.weight"] = (
                w.detach().T.clone(memory_format=torch.contiguous_format).cpu()
            )
            out[f"{prefix}.bias"] = b.detach().reshape(-1).clone().cpu()

        hidden = len(self.sac.net_arch)
        for k in range(hidden):
            put(f"actor.latent_pi.{2 * k}", self.actor_w[k][agent], self.actor_b[k][agent])
        head_w, head_b = self.actor_w[hidden][agent], self.actor_b[hidden][agent]
        put("actor.mu", head_w[:, :act_dim], head_b[:, :act_dim])
        put("actor.log_std", head_w[:, act_dim:], head_b[:, act_dim:])
        for name, ws, bs in (
            ("critic", self.critic_w, self.critic_b),
            ("critic_target", self.target_w, self.target_b),
        ):
            for q in range(2):
                g = 2 * agent + q
                for k in range(hidden + 1):
                    put(f"{name}.qf{q}.{2 * k}", ws[k][g], bs[k][g])
        for name, cnn in self._cnns():
            out.update(cnn.sb3_state(agent, f"{name}.features_extractor"))
        return out

    def _cnns(self) -> list[tuple[str, StackedNatureCNN]]:
        """With images, each network's CNN under the name of SB3's ``CnnPolicy``."""
        named = (("actor", self.actor_cnn), ("critic", self.critic_cnn))
        return [(n, c) for n, c in (*named, ("critic_target", self.target_cnn)) if c is not None]

    def load_sb3_state(self, agent: int, state: dict[str, Tensor], log_ent_coef: float) -> None:
        """Set agent ``agent``'s networks from an SB3 ``SACPolicy.state_dict()`` (inverse of
        ``sb3_state``); for tests that start both trainers from identical weights."""
        hidden = len(self.sac.net_arch)

        def get(prefix: str) -> tuple[Tensor, Tensor]:
            return state[f"{prefix}.weight"].T, state[f"{prefix}.bias"].reshape(1, -1)

        with torch.no_grad():
            for k in range(hidden):
                w, b = get(f"actor.latent_pi.{2 * k}")
                self.actor_w[k][agent].copy_(w)
                self.actor_b[k][agent].copy_(b)
            mu_w, mu_b = get("actor.mu")
            ls_w, ls_b = get("actor.log_std")
            self.actor_w[hidden][agent].copy_(torch.cat([mu_w, ls_w], dim=1))
            self.actor_b[hidden][agent].copy_(torch.cat([mu_b, ls_b], dim=1))
            for name, ws, bs in (
                ("critic", self.critic_w, self.critic_b),
                ("critic_target", self.target_w, self.target_b),
            ):
                for q in range(2):
                    for k in range(hidden + 1):
                        w, b = get(f"{name}.qf{q}.{2 * k}")
                        ws[k][2 * agent + q].copy_(w)
                        bs[k][2 * agent + q].copy_(b)
            for name, cnn in self._cnns():
                cnn.load_sb3_state(agent, state, f"{name}.features_extractor")
            self.log_ent_coef[agent, 0] = log_ent_coef
