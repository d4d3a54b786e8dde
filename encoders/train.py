"""Train the autoencoder of the ``latent`` mode on perturbed pure-pursuit frames.

One call: collect frames of every catalogue scenario but the held-out one
(``hfbench.encoders.collect``), train with Adam on the pixel MSE, evaluate on frames of
the held-out scenario (PSNR) and with linear probes (R²), and write the weights with
their metadata to ``hfbench/encoders/weights/<name>.pt`` (+ ``.json``).

Named highway-env scenarios (``--scenarios highway:racetrack,highway:lane-keeping``) train
on highway-env's own top-down view instead of the SUMO camera; the weights then record
that view's settings (``"view"``) in place of the camera, and serve highway-env's
scenarios only. One encoder trains on one kind of frame.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from stable_baselines3.common.utils import set_random_seed

from hfbench.encoders.autoencoder import (
    ConvAutoencoder,
    Encoder,
    save_weights,
    to_tensor,
    weights_path,
)
from hfbench.encoders.collect import CollectConfig, collect
from hfbench.encoders.evaluate import evaluate_frames
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_spec import catalogue_names, load_spec
from hfbench.scenarios.envs.highway_tracks import highway_track, is_highway
from hfbench.scenarios.render.camera import CameraConfig

DEFAULT_HOLDOUT = "s_bends"


@dataclass(frozen=True)
class TrainConfig:
    """What ``train`` does.

    Attributes:
        scenarios: Training scenarios; empty = every catalogue scenario but ``holdout``.
        holdout: Scenario kept out of training, for the held-out metrics ("" for none).
        frames: Training frames in all [frames], split evenly over the scenarios.
        holdout_frames: Frames of the held-out scenario for evaluation [frames].
        epochs: Passes over the training frames [-].
        batch_size: Frames per update [-].
        lr: Adam learning rate [-].
        latent_size: Latent values [-].
        state_weight: Weight of an auxiliary loss [-], ≥ 0: a linear head on the latent
            regresses the standardised lateral offset and heading error, so that the
            latent holds them linearly (SAC's first layer is linear). 0 trains a plain
            autoencoder (the paper's); the head is dropped after training. Measured
            (4,000 frames, 25 epochs): 0.01 lifts the pooled lateral-offset probe R²
            from 0.79 to 0.99 for 1 dB of held-out PSNR (21.9 → 20.9 dB).
        seed: Seeds collection, initialisation and batch order.
        threads: torch threads while training [-].
        name: Weights name (file ``<name>.pt`` in the weights folder) or a ``.pt`` path.
        camera: The camera the frames come from.
        collect: Perturbations of the driving.
    """

    scenarios: tuple[str, ...] = ()
    holdout: str = DEFAULT_HOLDOUT
    frames: int = 4000
    holdout_frames: int = 500
    epochs: int = 25
    batch_size: int = 64
    lr: float = 1e-3
    latent_size: int = 32
    state_weight: float = 0.01
    seed: int = 0
    threads: int = 1
    name: str = "plain"
    camera: CameraConfig = field(default_factory=CameraConfig)
    collect: CollectConfig = field(default_factory=CollectConfig)

    def training_scenarios(self) -> tuple[str, ...]:
        """The scenarios trained on (validated).

        Raises:
            UserError: Unknown scenario, the held-out one among them, or none left.
        """
        held_out = [self.holdout] if self.holdout else []
        for name in (*self.scenarios, *held_out):  # raises ScenarioNotFound
            if is_highway(name):
                highway_track(name)
            else:
                load_spec(name)
        names = self.scenarios or tuple(n for n in catalogue_names() if n != self.holdout)
        if self.holdout in names:
            raise UserError(f"scenario {self.holdout!r} is both trained on and held out")
        if not names:
            raise UserError("no scenario left to train the encoder on")
        if len({is_highway(name) for name in (*names, *held_out)}) > 1:
            raise UserError(
                "an encoder trains on the SUMO roads' camera or on highway-env's view, not "
                "both: name only highway-env scenarios (--scenarios and --holdout) or none"
            )
        return names


def fit(
    model: ConvAutoencoder,
    frames: np.ndarray,
    epochs: int,
    batch_size: int,
    lr: float,
    generator: torch.Generator,
    log: Any = None,
    targets: np.ndarray | None = None,
    state_weight: float = 0.0,
) -> list[float]:
    """Adam on the pixel MSE (+ the auxiliary state loss); returns each epoch's mean loss.

    Args:
        model: Trained in place.
        frames: uint8 (N, H, W, 3).
        epochs: Passes over ``frames``.
        batch_size: Frames per update.
        lr: Learning rate.
        generator: Batch order.
        log: Called as ``log(epoch, loss)`` after each epoch, if given.
        targets: (N, k) state labels for the auxiliary loss, or ``None``.
        state_weight: Weight of the auxiliary loss (see ``TrainConfig``).
    """
    data = to_tensor(frames)
    params = list(model.parameters())
    head = None
    if targets is not None and state_weight > 0.0:
        y = torch.as_tensor(targets, dtype=torch.float32)
        y = (y - y.mean(0)) / y.std(0).clamp_min(1e-6)
        head = torch.nn.Linear(model.latent_size, y.shape[1])
        params += list(head.parameters())
    opt = torch.optim.Adam(params, lr=lr)
    sched = torch.optim.lr_scheduler.CosineAnnealingLR(opt, T_max=max(epochs, 1))
    model.train()
    losses = []
    for epoch in range(epochs):
        order = torch.randperm(len(data), generator=generator)
        total = 0.0
        for a in range(0, len(data), batch_size):
            idx = order[a : a + batch_size]
            x = data[idx]
            z = model.encode(x)
            loss = torch.mean((model.decode(z) - x) ** 2)
            if head is not None:
                loss = loss + state_weight * torch.mean((head(z) - y[idx]) ** 2)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(x)
        sched.step()
        losses.append(total / len(data))
        if log is not None:
            log(epoch, losses[-1])
    model.eval()
    return losses


def train(config: TrainConfig, log: Any = None, save: bool = True) -> dict[str, Any]:
    """Collect, train, evaluate, save.

    Args:
        config: What to do.
        log: ``log(message: str)`` for progress lines, if given.
        save: Write the weights (``False`` for experiments).

    Returns:
        The weights' metadata (config, metrics, loss curve, path, timings).
    """
    names = config.training_scenarios()
    say = log if log is not None else (lambda _msg: None)
    set_random_seed(config.seed)
    threads = torch.get_num_threads()
    torch.set_num_threads(config.threads)
    try:
        t0 = time.perf_counter()
        per = max(1, config.frames // len(names))
        train_set = collect(
            names, per, seed=config.seed, camera=config.camera, config=config.collect
        )
        holdout = None
        if config.holdout:
            holdout = collect(
                [config.holdout], config.holdout_frames, config.seed, config.camera, config.collect
            )
        t_collect = time.perf_counter() - t0
        say(f"collected {len(train_set.frames)} frames of {', '.join(names)} in {t_collect:.1f} s")

        cam = config.camera
        model = ConvAutoencoder(cam.height, cam.width, config.latent_size)
        gen = torch.Generator().manual_seed(config.seed)
        t1 = time.perf_counter()
        losses = fit(
            model,
            train_set.frames,
            config.epochs,
            config.batch_size,
            config.lr,
            gen,
            (lambda e, v: say(f"epoch {e + 1}/{config.epochs}: loss {v:.5f}")),
            np.stack([train_set.lateral, train_set.heading_error], axis=1),
            config.state_weight,
        )
        t_train = time.perf_counter() - t1
        encoder = Encoder(model, {})
        metrics = evaluate_frames(encoder, train_set, holdout, seed=config.seed)
    finally:
        torch.set_num_threads(threads)
    cfg = asdict(config)
    cfg["scenarios"] = list(names)
    extra = {
        "scenarios": list(names),
        "holdout": config.holdout,
        "frames": len(train_set.frames),
        "epochs": config.epochs,
        "state_weight": config.state_weight,
        "seed": config.seed,
        "train_config": cfg,
        "metrics": metrics,
        "loss_curve": losses,
        "collect_seconds": round(t_collect, 2),
        "train_seconds": round(t_train, 2),
    }
    path = weights_path(config.name)
    view = None
    if is_highway(names[0]):  # highway-env's view, recorded in place of the camera
        from hfbench.scenarios.highway.top_down_view import latent_view_config

        view = latent_view_config(cam.height, cam.width)
    if save:
        meta = save_weights(model, path, train_set.sha256(), config.camera, extra, view)
    else:
        meta = extra
    return {**meta, "path": str(Path(path))}
