"""The convolutional autoencoder of the ``latent`` mode, and its weights files.

Architecture (64 × 64 × 3 input; other sizes divisible by 16 work the same way)::

    encoder: 4 × [conv 4×4 stride 2, ELU]  3→16→32→64→64 channels, 64→4 px
             flatten (64·4·4) → linear → tanh → latent (32)
    decoder: linear, ELU → (64, 4, 4) → 4 × [transposed conv 4×4 stride 2, ELU] → sigmoid

The latent is squashed by ``tanh`` so the observation space is the bounded box
[-1, 1]^latent that SAC's networks like. Pixels go in and come out in [0, 1].

A weights file ``<name>.pt`` holds ``{"state_dict", "metadata"}``; its sidecar
``<name>.json`` repeats the metadata (input size, latent size, training-data hash, hfbench
version, camera, metrics) so it can be read without torch. ``load_encoder`` checks the
metadata against what the env is configured for and raises a ``UserError`` with one
line on any mismatch. Weights trained on highway-env's top-down view (``"highway"``)
record that view's settings under ``"view"`` and no camera; ``check_frames`` keeps them
to highway-env's scenarios, and the camera's weights to the SUMO roads.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import logging
from dataclasses import asdict
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import numpy as np
import torch
from torch import nn

from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_ENCODER, is_highway
from hfbench.scenarios.render.camera import CameraConfig

logger = logging.getLogger("hfbench")

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
DEFAULT_WEIGHTS = "plain"  # reconstruction only, as the paper's autoencoder
HIGHWAY_WEIGHTS = HIGHWAY_ENCODER  # highway-env's view of both of its tracks, reconstruction only
CHANNELS = (16, 32, 64, 64)  # conv channels of the encoder, mirrored by the decoder
FORMAT_VERSION = 1  # bump when the file layout or the architecture changes


class EncoderWeightsError(UserError):
    """Autoencoder weights are missing or do not fit the configured observation."""


def hfbench_version() -> str:
    """The installed hfbench version (``"unknown"`` when run from an uninstalled tree)."""
    try:
        return importlib_metadata.version("hfbench")
    except importlib_metadata.PackageNotFoundError:
        return "unknown"


class ConvAutoencoder(nn.Module):
    """Conv autoencoder: image (N, 3, H, W) in [0, 1] ↔ latent (N, latent_size) in [-1, 1].

    Args:
        height: Image height [px], divisible by 16.
        width: Image width [px], divisible by 16.
        latent_size: Latent values [-].
    """

    def __init__(self, height: int = 64, width: int = 64, latent_size: int = 32) -> None:
        super().__init__()
        if height % 16 or width % 16:
            raise ValueError(f"image size must be divisible by 16, got {height}x{width}")
        self.height, self.width, self.latent_size = height, width, latent_size
        layers: list[nn.Module] = []
        c_in = 3
        for c in CHANNELS:
            layers += [nn.Conv2d(c_in, c, 4, stride=2, padding=1), nn.ELU()]
            c_in = c
        self._grid = (CHANNELS[-1], height // 16, width // 16)
        flat = CHANNELS[-1] * (height // 16) * (width // 16)
        self.encoder = nn.Sequential(*layers, nn.Flatten(), nn.Linear(flat, latent_size), nn.Tanh())
        ups: list[nn.Module] = []
        chans = (*CHANNELS[::-1], 3)
        for a, b in itertools.pairwise(chans):
            ups += [nn.ConvTranspose2d(a, b, 4, stride=2, padding=1), nn.ELU()]
        ups[-1] = nn.Sigmoid()
        self.decoder_fc = nn.Linear(latent_size, flat)
        self.decoder = nn.Sequential(*ups)
        # He initialisation: PyTorch's default (kaiming_uniform, a=√5) shrinks the signal
        # about 3× per layer, so the latent starts near-constant, the decoder learns the
        # mean image and the encoder's gradients vanish (measured: training stalled there).
        for m in self.modules():
            if isinstance(m, nn.Conv2d | nn.ConvTranspose2d | nn.Linear):
                nn.init.kaiming_normal_(m.weight, nonlinearity="relu")
                if m.bias is not None:  # every layer here has one
                    nn.init.zeros_(m.bias)

    def encode(self, x: torch.Tensor) -> torch.Tensor:
        """Latent (N, latent_size) of images (N, 3, H, W) in [0, 1]."""
        return self.encoder(x)

    def decode(self, z: torch.Tensor) -> torch.Tensor:
        """Images (N, 3, H, W) in [0, 1] of latents (N, latent_size)."""
        return self.decoder(nn.functional.elu(self.decoder_fc(z)).view(-1, *self._grid))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Reconstruction of images (N, 3, H, W) in [0, 1]."""
        return self.decode(self.encode(x))


def to_tensor(frames: np.ndarray) -> torch.Tensor:
    """uint8 frames (N, H, W, 3) → float tensor (N, 3, H, W) in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(frames)).permute(0, 3, 1, 2).float().div_(255.0)


def to_frames(images: torch.Tensor) -> np.ndarray:
    """Float tensor (N, 3, H, W) in [0, 1] → uint8 frames (N, H, W, 3)."""
    out = images.detach().clamp(0.0, 1.0).mul(255.0).round().byte()
    return out.permute(0, 2, 3, 1).contiguous().numpy()


class Encoder:
    """A trained autoencoder with its metadata, for inference (eval mode, no grad).

    Args:
        model: The network.
        metadata: What ``save_weights`` wrote.
    """

    def __init__(self, model: ConvAutoencoder, metadata: dict[str, Any]) -> None:
        self.model = model.eval()
        self.metadata = metadata
        self.latent_size = model.latent_size
        self.image_size = (model.height, model.width)

    def encode(self, frames: np.ndarray) -> np.ndarray:
        """Latents of frames.

        Args:
            frames: uint8 (N, H, W, 3) or one frame (H, W, 3).

        Returns:
            float32 (N, latent_size), or (latent_size,) for one frame.
        """
        single = frames.ndim == 3
        batch = frames[None] if single else frames
        with torch.inference_mode():
            z = self.model.encode(to_tensor(batch)).numpy().astype(np.float32, copy=False)
        return z[0] if single else z

    def reconstruct(self, frames: np.ndarray) -> np.ndarray:
        """uint8 reconstructions (N, H, W, 3) of uint8 frames (N, H, W, 3)."""
        with torch.inference_mode():
            return to_frames(self.model(to_tensor(frames)))


def weights_path(name: str) -> Path:
    """``.pt`` file of a weights name (in ``WEIGHTS_DIR``) or of a path ending in ``.pt``."""
    if name.endswith(".pt") or "/" in name:
        return Path(name).with_suffix(".pt")
    return WEIGHTS_DIR / f"{name}.pt"


def default_weights(scenario: str) -> str:
    """The weights of the ``latent`` mode on ``scenario`` when none are named: ``"highway"``
    on highway-env's scenarios (trained on its view), ``"plain"`` on the SUMO roads."""
    return HIGHWAY_WEIGHTS if is_highway(scenario) else DEFAULT_WEIGHTS


def save_weights(
    model: ConvAutoencoder,
    path: Path,
    data_hash: str,
    camera: CameraConfig,
    extra: dict[str, Any] | None = None,
    view: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Write ``path`` (.pt) and its ``.json`` sidecar; returns the metadata.

    Args:
        model: Trained network.
        path: Target ``.pt`` file (folders are created); written atomically.
        data_hash: SHA-256 (hex) of the training frames and labels.
        camera: The camera the frames came from (recorded unless ``view`` is given).
        extra: More metadata (scenarios, frames, epochs, metrics...).
        view: highway-env's view's settings, for frames of highway-env's view
            (``hfbench.scenarios.highway.top_down_view``); recorded instead of the camera.
    """
    frames_from = {"camera": asdict(camera)} if view is None else {"view": view}
    meta: dict[str, Any] = {
        "format": FORMAT_VERSION,
        "input_size": [model.height, model.width, 3],
        "latent_size": model.latent_size,
        "channels": list(CHANNELS),
        "data_sha256": data_hash,
        "hfbench_version": hfbench_version(),
        "torch_version": str(torch.__version__),
        **frames_from,
        **(extra or {}),
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".pt.tmp")
    state = {k: v.detach().clone() for k, v in model.state_dict().items()}
    torch.save({"state_dict": state, "metadata": meta}, tmp)
    tmp.replace(path)
    side = path.with_suffix(".json")
    tmp = side.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(meta, indent=1) + "\n")
    tmp.replace(side)
    return meta


# Keys every weights' metadata must hold (what load_encoder reads).
REQUIRED_METADATA = ("format", "input_size", "latent_size")
# And what ``hfbench encoder eval`` reads too: the scenarios it was trained on (and the
# camera, or highway-env's view, ``check_frames``).
EVAL_METADATA = ("scenarios",)


def encoder_identity(name: str) -> tuple[str, str]:
    """The name and the SHA-256 (hex) of the weights file of ``name``, checked to exist.

    Raises:
        EncoderWeightsError: The ``.pt`` or its ``.json`` is missing or unreadable.
    """
    read_metadata(name)
    return name, hashlib.sha256(weights_path(name).read_bytes()).hexdigest()


def read_metadata(name: str) -> dict[str, Any]:
    """The sidecar metadata of weights ``name`` (no torch load).

    Raises:
        EncoderWeightsError: The ``.pt`` or its ``.json`` is missing or unreadable.
    """
    path = weights_path(name)
    side = path.with_suffix(".json")
    if not path.is_file() or not side.is_file():
        missing = path if not path.is_file() else side
        raise EncoderWeightsError(
            f"encoder weights {name!r} not found ({missing} missing); "
            "train them with 'hfbench encoder train'"
        )
    try:
        meta = json.loads(side.read_text())
    except (OSError, ValueError) as exc:
        reason = " ".join(str(exc).split())
        raise EncoderWeightsError(f"encoder metadata {side} unreadable: {reason}") from None
    if not isinstance(meta, dict):
        raise EncoderWeightsError(f"encoder metadata {side} is not a JSON object")
    absent = [key for key in REQUIRED_METADATA if key not in meta]
    if absent:
        raise EncoderWeightsError(
            f"encoder metadata {side} lacks {', '.join(repr(k) for k in absent)}; "
            "retrain with 'hfbench encoder train'"
        )
    size = meta["input_size"]
    if not (isinstance(size, list) and len(size) == 3 and all(isinstance(v, int) for v in size)):
        raise EncoderWeightsError(
            f"encoder metadata {side}: input_size must be [height, width, 3], got {size!r}"
        )
    return meta


def check_metadata(
    meta: dict[str, Any], name: str, image_size: tuple[int, int], latent_size: int
) -> None:
    """Raise ``EncoderWeightsError`` unless the weights fit the configured observation.

    Args:
        meta: Weights metadata.
        name: Weights name, for the message.
        image_size: Configured camera (height, width) [px].
        latent_size: Configured latent size.
    """
    if meta.get("format") != FORMAT_VERSION:
        raise EncoderWeightsError(
            f"encoder weights {name!r} have format {meta.get('format')!r}, this hfbench "
            f"reads format {FORMAT_VERSION}; retrain with 'hfbench encoder train'"
        )
    h, w = image_size
    got = tuple(meta.get("input_size", ()))
    if got != (h, w, 3):
        raise EncoderWeightsError(
            f"encoder weights {name!r} take {got[0]}x{got[1]} images but the camera is "
            f"configured for {h}x{w}; retrain or set DrivingConfig.camera to match"
            if len(got) == 3
            else f"encoder weights {name!r} lack a valid input_size in their metadata"
        )
    if meta.get("latent_size") != latent_size:
        raise EncoderWeightsError(
            f"encoder weights {name!r} have latent size {meta.get('latent_size')} but "
            f"DrivingConfig.latent_size is {latent_size}; retrain or set it to match"
        )


def check_frames(meta: dict[str, Any], name: str, view: dict[str, Any] | None) -> None:
    """Raise ``EncoderWeightsError`` unless the weights were trained on the env's kind of frame.

    Args:
        meta: Weights metadata.
        name: Weights name, for the message.
        view: highway-env's view's settings where the env's frames are that view (a
            highway-env scenario), ``None`` where they are the SUMO camera's. Other view
            settings than the training view's only log a warning (as a camera's do).
    """
    trained = meta.get("view")
    if view is None and trained is not None:
        raise EncoderWeightsError(
            f"encoder weights {name!r} were trained on highway-env's view, not on the SUMO "
            f"camera's frames: use --encoder {DEFAULT_WEIGHTS} (or another camera's weights)"
        )
    if view is not None and trained is None:
        raise EncoderWeightsError(
            f"encoder weights {name!r} were trained on the SUMO camera's frames, not on "
            f"highway-env's view: use --encoder {HIGHWAY_WEIGHTS}"
        )
    if view is not None and trained != view:
        logger.warning(
            "encoder %r was trained on highway-env's view %s, now %s", name, trained, view
        )


_CACHE: dict[tuple, Encoder] = {}


def _first_reason(exc: Exception) -> str:
    """The first informative line of a (possibly multi-line) torch error, with a count of
    the others: ``load_state_dict`` lists every mismatched tensor on its own line."""
    lines = [" ".join(line.split()) for line in str(exc).splitlines()]
    lines = [line for line in lines if line]
    if not lines:
        return "no details"
    if len(lines) > 1 and lines[0].startswith("Error(s) in loading state_dict"):
        lines = lines[1:]
    more = f" (and {len(lines) - 1} more)" if len(lines) > 1 else ""
    return lines[0] + more


def load_encoder(
    name: str = DEFAULT_WEIGHTS,
    image_size: tuple[int, int] = (64, 64),
    latent_size: int = 32,
    camera: CameraConfig | None = None,
) -> Encoder:
    """Load (and cache per process) checked autoencoder weights.

    Args:
        name: Weights name in ``WEIGHTS_DIR`` or a ``.pt`` path.
        image_size: Configured camera (height, width) [px].
        latent_size: Configured latent size.
        camera: Configured camera; a geometry different from the training camera's
            only logs a warning (the encoder then sees images unlike its training data).

    Raises:
        EncoderWeightsError: Missing weights, or metadata that do not fit.
    """
    path = weights_path(name)
    meta = read_metadata(name)
    check_metadata(meta, name, image_size, latent_size)
    if camera is not None:
        trained = {k: v for k, v in meta.get("camera", {}).items() if k != "renderer"}
        wanted = {k: v for k, v in asdict(camera).items() if k != "renderer"}
        if trained != wanted:
            logger.warning(
                "encoder %r was trained with camera %s, configured camera is %s",
                name,
                trained,
                wanted,
            )
    stat = path.stat()
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _CACHE:
        try:
            blob = torch.load(path, map_location="cpu", weights_only=True)
            model = ConvAutoencoder(image_size[0], image_size[1], latent_size)
            model.load_state_dict(blob["state_dict"])
        except Exception as exc:  # torch raises many types on truncated or foreign files
            raise EncoderWeightsError(
                f"encoder weights {path} unreadable or not this network's "
                f"({type(exc).__name__}: {_first_reason(exc)})"
            ) from None
        if blob.get("metadata", {}).get("data_sha256") != meta.get("data_sha256"):
            raise EncoderWeightsError(
                f"encoder weights {path} and their sidecar {path.with_suffix('.json')} disagree"
            )
        for param in model.parameters():
            param.requires_grad_(False)
        _CACHE[key] = Encoder(model, meta)
    return _CACHE[key]
