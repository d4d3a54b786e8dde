"""SB3's ``NatureCNN`` for N agents at once: the ``camera`` observation's features extractor.

SB3's ``CnnPolicy`` for SAC gives the actor, the critic (shared by its two Q-networks) and
the target critic a ``NatureCNN`` each (``share_features_extractor=False``): the image,
channels first and divided by 255 (``preprocess_obs``), goes through three ReLU
convolutions (32 × 8×8 stride 4, 64 × 4×4 stride 2, 64 × 3×3 stride 1), is flattened in
(channel, row, column) order and goes through one ReLU ``Linear`` to ``FEATURES`` values
(``stable_baselines3/common/torch_layers.py::NatureCNN``). Here each convolution holds the
agents' kernels stacked, ``(N, out, in, k, k)``, and runs as one grouped convolution (one
group per agent) over the agents' images side by side on the channel axis; the last layer
is one ``torch.baddbmm``. Initialisation is torch's default for ``Conv2d`` and ``Linear``
(SAC's policies do no orthogonal init): U(±1/√fan_in) for weights and biases.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor
from torch.nn import functional

# NatureCNN's convolutions: (out channels, kernel, stride).
CONVOLUTIONS = ((32, 8, 4), (64, 4, 2), (64, 3, 1))
FEATURES = 512  # NatureCNN's features_dim default
SB3_CONV_INDICES = (0, 2, 4)  # positions of the Conv2d layers in NatureCNN.cnn


def _side_after(side: int, kernel: int, stride: int) -> int:
    return (side - kernel) // stride + 1


def flat_size(height: int, width: int) -> int:
    """Length of the flattened output of the convolutions for an image [px], as NatureCNN's
    ``n_flatten``.

    Raises:
        ValueError: The image is too small for the kernels (NatureCNN needs 36 px or more).
    """
    h, w = height, width
    for _, kernel, stride in CONVOLUTIONS:
        h, w = _side_after(h, kernel, stride), _side_after(w, kernel, stride)
    if h < 1 or w < 1:
        raise ValueError(f"a {height}x{width} image is too small for NatureCNN's kernels")
    return CONVOLUTIONS[-1][0] * h * w


class StackedNatureCNN:
    """N ``NatureCNN`` features extractors with their weights stacked along a leading axis.

    Args:
        generators: One per agent: its weights are drawn from it, in SB3's layer order.
        shape: The image ``(height, width, channels)``, as the camera observation gives it.
        device: Where the weights live.
    """

    def __init__(
        self,
        generators: list[torch.Generator],
        shape: tuple[int, int, int],
        device: torch.device,
    ) -> None:
        self.shape = shape
        height, width, channels = shape
        self.n_flatten = flat_size(height, width)
        per_agent = [self._init(g, channels) for g in generators]
        layers = len(per_agent[0])
        self.weights = [
            torch.stack([a[k][0] for a in per_agent]).to(device).requires_grad_()
            for k in range(layers)
        ]
        self.biases = [
            torch.stack([a[k][1] for a in per_agent]).to(device).requires_grad_()
            for k in range(layers)
        ]

    def _init(self, g: torch.Generator, channels: int) -> list[tuple[Tensor, Tensor]]:
        layers = []
        n_in = channels
        for n_out, kernel, _ in CONVOLUTIONS:
            bound = 1.0 / math.sqrt(n_in * kernel * kernel)
            w = torch.empty(n_out, n_in, kernel, kernel).uniform_(-bound, bound, generator=g)
            b = torch.empty(n_out).uniform_(-bound, bound, generator=g)
            layers.append((w, b))
            n_in = n_out
        bound = 1.0 / math.sqrt(self.n_flatten)
        # (in, out) and (1, out), the layout of ``sac.mlp``'s layers.
        w = torch.empty(self.n_flatten, FEATURES).uniform_(-bound, bound, generator=g)
        b = torch.empty(1, FEATURES).uniform_(-bound, bound, generator=g)
        layers.append((w, b))
        return layers

    def params(self) -> list[Tensor]:
        """The stacked weights, then the stacked biases."""
        return [*self.weights, *self.biases]

    def set_params(self, params: list[Tensor]) -> None:
        """Take ``params`` (as ``params()`` orders them) as the weights and biases."""
        half = len(params) // 2
        self.weights, self.biases = list(params[:half]), list(params[half:])

    def __call__(self, obs: Tensor) -> Tensor:
        """Features of each agent's images.

        Args:
            obs: (N, B, H·W·C) flat images, values 0..255 (any float or uint8 dtype).

        Returns:
            (N, B, FEATURES).
        """
        n, b = obs.shape[0], obs.shape[1]
        height, width, channels = self.shape
        images = obs.reshape(n, b, height, width, channels).float() / 255.0
        # (B, N·C, H, W): agent-major channels, so that group g of a grouped conv is agent g.
        x = images.permute(1, 0, 4, 2, 3).reshape(b, n * channels, height, width)
        for k, (_, _, stride) in enumerate(CONVOLUTIONS):
            w = self.weights[k]
            x = functional.conv2d(
                x, w.reshape(-1, *w.shape[2:]), self.biases[k].reshape(-1), stride=stride, groups=n
            )
            x = torch.relu_(x)
        flat = x.reshape(b, n, self.n_flatten).transpose(0, 1)  # (N, B, C'·H'·W')
        return torch.relu_(torch.baddbmm(self.biases[-1], flat, self.weights[-1]))

    def sb3_state(self, agent: int, prefix: str) -> dict[str, Tensor]:
        """Agent ``agent``'s extractor as SB3's ``NatureCNN`` entries under ``prefix``
        (e.g. ``actor.features_extractor``)."""
        out: dict[str, Tensor] = {}
        for k, index in enumerate(SB3_CONV_INDICES):
            out[f"{prefix}.cnn.{index}.weight"] = self.weights[k][agent].detach().clone().cpu()
            out[f"{prefix}.cnn.{index}.bias"] = self.biases[k][agent].detach().clone().cpu()
        w, b = self.weights[-1][agent], self.biases[-1][agent]
        out[f"{prefix}.linear.0.weight"] = (
            w.detach().T.clone(memory_format=torch.contiguous_format).cpu()
        )
        out[f"{prefix}.linear.0.bias"] = b.detach().reshape(-1).clone().cpu()
        return out

    @torch.no_grad()
    def load_sb3_state(self, agent: int, state: dict[str, Tensor], prefix: str) -> None:
        """Inverse of ``sb3_state``."""
        for k, index in enumerate(SB3_CONV_INDICES):
            self.weights[k][agent].copy_(state[f"{prefix}.cnn.{index}.weight"])
            self.biases[k][agent].copy_(state[f"{prefix}.cnn.{index}.bias"])
        self.weights[-1][agent].copy_(state[f"{prefix}.linear.0.weight"].T)
        self.biases[-1][agent].copy_(state[f"{prefix}.linear.0.bias"].reshape(1, -1))
