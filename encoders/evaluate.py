"""How good an encoder is: reconstruction PSNR and linear-probe R² of the road state.

* **PSNR** of the reconstruction, ``10 log10(1 / MSE)`` [dB] with pixels in [0, 1], on
  frames of the held-out scenario (one the encoder never saw).
* **Linear probe**: least squares (numpy, with a bias) from the latent to the lateral
  offset and to the heading error; R² on a random test split of frames of the training
  scenarios, and R² on the held-out scenario of the probe fitted on all training frames.
  A high R² means a linear layer of SAC's networks can read the car's place on the road.
"""

from __future__ import annotations

import numpy as np
import torch

from hfbench.encoders.autoencoder import EVAL_METADATA, Encoder, EncoderWeightsError, to_tensor
from hfbench.encoders.collect import FrameSet, collect

PROBE_TARGETS = ("lateral", "heading_error")
EVAL_SEED = 1_000_003  # frames of ``evaluate_encoder`` differ from the training frames
_BATCH = 256


def reconstruction_mse(encoder: Encoder, frames: np.ndarray) -> float:
    """Mean squared error of the reconstruction, pixels in [0, 1].

    Args:
        encoder: The autoencoder.
        frames: uint8 (N, H, W, 3).
    """
    total, count = 0.0, 0
    with torch.inference_mode():
        for a in range(0, len(frames), _BATCH):
            x = to_tensor(frames[a : a + _BATCH])
            total += float(torch.sum((encoder.model(x) - x) ** 2))
            count += x.numel()
    return total / max(count, 1)


def psnr(mse: float) -> float:
    """Peak signal-to-noise ratio [dB] of an MSE of pixels in [0, 1]."""
    return float(10.0 * np.log10(1.0 / max(mse, 1e-12)))


def fit_probe(z: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares weights (latent + 1,) of ``y ≈ [z, 1] @ w``.

    Args:
        z: Latents (N, latent).
        y: Targets (N,).
    """
    a = np.hstack([z, np.ones((len(z), 1))]).astype(np.float64)
    w, *_ = np.linalg.lstsq(a, y.astype(np.float64), rcond=None)
    return w


def r2_score(z: np.ndarray, y: np.ndarray, w: np.ndarray) -> float:
    """Coefficient of determination of the probe ``w`` on (z (N, latent), y (N,))."""
    pred = np.hstack([z, np.ones((len(z), 1))]) @ w
    ss_res = float(np.sum((y - pred) ** 2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0 else float("nan")


def probe_scores(
    z_train: np.ndarray,
    labels_train: dict[str, np.ndarray],
    z_holdout: np.ndarray | None,
    labels_holdout: dict[str, np.ndarray] | None,
    rng: np.random.Generator,
    test_fraction: float = 0.2,
) -> dict[str, float]:
    """Probe R² per target: ``"<target>_r2"`` (test split) and ``"<target>_r2_holdout"``.

    Args:
        z_train: Latents of training-scenario frames (N, latent).
        labels_train: Target name → values (N,).
        z_holdout: Latents of held-out-scenario frames (M, latent), or ``None``.
        labels_holdout: Target name → values (M,), or ``None``.
        rng: Draws the split.
        test_fraction: Share of ``z_train`` kept for testing the probe.
    """
    perm = rng.permutation(len(z_train))
    n_test = max(1, int(test_fraction * len(z_train)))
    test, fit = perm[:n_test], perm[n_test:]
    out = {}
    for name, y in labels_train.items():
        out[f"{name}_r2"] = r2_score(z_train[test], y[test], fit_probe(z_train[fit], y[fit]))
        if z_holdout is not None and labels_holdout is not None:
            w = fit_probe(z_train, y)
            out[f"{name}_r2_holdout"] = r2_score(z_holdout, labels_holdout[name], w)
    return out


def _labels(fs: FrameSet) -> dict[str, np.ndarray]:
    return {"lateral": fs.lateral, "heading_error": fs.heading_error}


def evaluate_frames(
    encoder: Encoder, train: FrameSet, holdout: FrameSet | None, seed: int = 0
) -> dict[str, float]:
    """PSNR and probe R² of an encoder on given frames.

    Returns:
        ``holdout_mse``, ``holdout_psnr`` (when ``holdout``), ``train_mse``,
        ``train_psnr`` and the probe scores of ``probe_scores``.
    """
    out: dict[str, float] = {}
    mse = reconstruction_mse(encoder, train.frames)
    out["train_mse"], out["train_psnr"] = mse, psnr(mse)
    z_hold = None
    if holdout is not None:
        mse = reconstruction_mse(encoder, holdout.frames)
        out["holdout_mse"], out["holdout_psnr"] = mse, psnr(mse)
        z_hold = encoder.encode(holdout.frames)
    z = encoder.encode(train.frames)
    rng = np.random.default_rng(seed)
    out.update(probe_scores(z, _labels(train), z_hold, _labels(holdout) if holdout else None, rng))
    return out


def evaluate_encoder(
    encoder: Encoder, frames_per_scenario: int = 300, seed: int = EVAL_SEED
) -> dict[str, float]:
    """Evaluate on fresh frames of the encoder's training scenarios and its held-out one.

    The scenarios, held-out scenario and camera come from the weights' metadata (weights
    of highway-env's view: frames of its view at the weights' input size).
    """
    from hfbench.scenarios.render.camera import CameraConfig

    meta = encoder.metadata
    missing = [key for key in EVAL_METADATA if key not in meta]
    if missing:
        raise EncoderWeightsError(
            f"encoder metadata lacks {', '.join(repr(k) for k in missing)} (needed to collect "
            "evaluation frames like the training ones); retrain with 'hfbench encoder train'"
        )
    if "view" in meta:
        height, width, _ = meta["input_size"]
        camera = CameraConfig(width=width, height=height)  # only its size: highway-env draws
    elif "camera" not in meta:
        raise EncoderWeightsError(
            "encoder metadata lacks 'camera' (needed to collect evaluation frames like the "
            "training ones); retrain with 'hfbench encoder train'"
        )
    else:
        try:
            camera = CameraConfig(**meta["camera"])
        except TypeError as error:
            raise EncoderWeightsError(f"encoder metadata has an invalid camera: {error}") from None
    train = collect(meta["scenarios"], frames_per_scenario, seed=seed, camera=camera)
    holdout = None
    if meta.get("holdout"):
        holdout = collect([meta["holdout"]], frames_per_scenario, seed=seed, camera=camera)
    return evaluate_frames(encoder, train, holdout, seed=seed)
