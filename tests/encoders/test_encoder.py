"""The autoencoder: shipped weights' quality, metadata checks, the ``latent`` env, CLIs."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

import hfbench.encoders.latent  # noqa: F401 - registers the latent mode
from hfbench.cli.entry import main
from hfbench.encoders.autoencoder import (
    WEIGHTS_DIR,
    ConvAutoencoder,
    EncoderWeightsError,
    hfbench_version,
    load_encoder,
    read_metadata,
    save_weights,
)
from hfbench.encoders.collect import collect
from hfbench.encoders.evaluate import EVAL_SEED, evaluate_frames
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.render.camera import CameraConfig

torch.set_num_threads(1)

# Held-out PSNR of the shipped weights on fresh s_bends frames (seed EVAL_SEED), measured:
# 20.85 dB at training (500 frames), 20.78 dB on 500 fresh frames, 20.86 dB on the 120
# frames this test draws. The threshold leaves ~1.3 dB for platform differences; a
# collapsed encoder (it outputs the mean image) scores 13.8 dB. Lateral probe R², same
# frames: 0.96 on the test split of the training scenarios, 0.83 on the held-out one.
HOLDOUT_PSNR_MIN = 19.5
LATERAL_R2_MIN = 0.8


@pytest.fixture(scope="module")
def shipped():
    return load_encoder("readout")


@pytest.fixture(scope="module")
def fresh_frames(shipped):
    meta = shipped.metadata
    train = collect(meta["scenarios"], 150, seed=EVAL_SEED)
    holdout = collect([meta["holdout"]], 120, seed=EVAL_SEED)
    return train, holdout


@pytest.mark.parametrize(("name", "state_weight"), [("plain", 0.0), ("readout", 0.01)])
def test_shipped_weights_metadata(name: str, state_weight: float) -> None:
    meta = read_metadata(name)
    assert meta["state_weight"] == state_weight  # plain: reconstruction only (the paper's)
    assert meta["input_size"] == [64, 64, 3] and meta["latent_size"] == 32
    assert meta["hfbench_version"] == hfbench_version()
    assert len(meta["data_sha256"]) == 64
    assert meta["holdout"] not in meta["scenarios"]
    assert meta["camera"] == json.loads(json.dumps(CameraConfig().__dict__))
    size = (WEIGHTS_DIR / f"{name}.pt").stat().st_size
    assert size < 5e6, size  # a few MB at most


def test_encode_shapes(shipped, fresh_frames) -> None:
    frames = fresh_frames[1].frames[:5]
    z = shipped.encode(frames)
    assert z.shape == (5, 32) and z.dtype == np.float32
    assert np.all(np.abs(z) <= 1.0)
    np.testing.assert_allclose(shipped.encode(frames[0]), z[0], atol=1e-5)  # batch kernels
    assert shipped.reconstruct(frames).shape == frames.shape


def test_heldout_psnr_and_lateral_probe(shipped, fresh_frames) -> None:
    train, holdout = fresh_frames
    metrics = evaluate_frames(shipped, train, holdout, seed=0)
    assert metrics["holdout_psnr"] > HOLDOUT_PSNR_MIN, metrics
    assert metrics["lateral_r2"] >= LATERAL_R2_MIN, metrics
    assert metrics["lateral_r2_holdout"] >= 0.7, metrics  # a road it never saw


def _copy_weights(tmp_path: Path, **changes) -> str:
    meta = read_metadata("readout")
    meta.update(changes)
    shutil.copy(WEIGHTS_DIR / "readout.pt", tmp_path / "w.pt")
    (tmp_path / "w.json").write_text(json.dumps(meta))
    return str(tmp_path / "w.pt")


def test_mismatched_latent_size_is_a_clear_error(tmp_path: Path) -> None:
    name = _copy_weights(tmp_path, latent_size=16)
    with pytest.raises(EncoderWeightsError, match=r"latent size 16 but DrivingConfig\.latent_size"):
        load_encoder(name, (64, 64), 32)
    assert issubclass(EncoderWeightsError, UserError)


def test_mismatched_image_size_is_a_clear_error(tmp_path: Path) -> None:
    name = _copy_weights(tmp_path)
    with pytest.raises(EncoderWeightsError, match=r"take 64x64 images but the camera is .* 96x96"):
        load_encoder(name, (96, 96), 32)
    cfg = DrivingConfig(obs="latent", encoder=name, camera=CameraConfig(width=96, height=96))
    with pytest.raises(EncoderWeightsError, match="96x96"):
        DrivingEnv("curvy_loop", cfg)


def test_sidecar_disagreeing_with_weights(tmp_path: Path) -> None:
    name = _copy_weights(tmp_path, data_sha256="0" * 64)
    with pytest.raises(EncoderWeightsError, match="disagree"):
        load_encoder(name)


def test_missing_weights(tmp_path: Path, capsys) -> None:
    with pytest.raises(EncoderWeightsError, match=r"not found.*hfbench encoder train"):
        load_encoder(str(tmp_path / "nope.pt"))
    code = main(["encoder", "eval", "--name", str(tmp_path / "nope.pt")])
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1 and "not found" in err


def test_save_and_load_round_trip(tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = ConvAutoencoder(latent_size=8)
    meta = save_weights(model, tmp_path / "tiny.pt", "ab" * 32, CameraConfig())
    assert json.loads((tmp_path / "tiny.json").read_text()) == meta
    enc = load_encoder(str(tmp_path / "tiny.pt"), (64, 64), 8)
    x = np.random.default_rng(0).integers(0, 256, (2, 64, 64, 3), dtype=np.uint8)
    with torch.inference_mode():
        expected = model.eval().encode(torch.from_numpy(x).permute(0, 3, 1, 2).float() / 255)
    np.testing.assert_allclose(enc.encode(x), expected.numpy(), atol=1e-6)


@pytest.mark.parametrize("include_speed", [False, True])
def test_latent_env_passes_check_env(include_speed: bool) -> None:
    cfg = DrivingConfig(obs="latent", latent_include_speed=include_speed, max_steps=20)
    env = DrivingEnv("curvy_loop", cfg)
    try:
        n = 32 + include_speed
        assert env.observation_space.shape == (n,)
        check_env(env, skip_render_check=True)
        obs, _ = env.reset(seed=0)
        assert obs.dtype == np.float32 and obs.shape == (n,)
        if include_speed:
            assert obs[-1] == pytest.approx(10.0)
    finally:
        env.close()


def test_latent_equals_encoded_camera_frame() -> None:
    cam = DrivingEnv("hairpin", DrivingConfig(obs="camera"))
    lat = DrivingEnv("hairpin", DrivingConfig(obs="latent"))
    frame, _ = cam.reset(seed=4)
    z, _ = lat.reset(seed=4)
    np.testing.assert_allclose(z, load_encoder().encode(frame), atol=1e-6)
    cam.close()
    lat.close()


def test_render_cli_writes_pngs_and_video(tmp_path: Path, capsys) -> None:
    video = tmp_path / "v.mp4"
    code = main(
        ["render", "--scenario", "curvy_loop", "--frames", "4", "--out", str(tmp_path), "--video",
         str(video), "--scale", "2"]
    )  # fmt: skip
    assert code == 0, capsys.readouterr().err
    pngs = sorted(tmp_path.glob("frame_*.png"))
    assert len(pngs) == 4 and cv2.imread(str(pngs[0])).shape == (64, 64, 3)
    cap = cv2.VideoCapture(str(video))
    fourcc = int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little").decode().lower()
    ok, first = cap.read()
    count = 1 + sum(1 for _ in iter(lambda: cap.read()[0], False))
    assert ok and first.shape == (128, 256, 3) and count == 4
    assert fourcc in ("avc1", "h264")  # the suite's one video writer: H.264


def test_render_cli_unknown_scenario(capsys) -> None:
    assert main(["render", "--scenario", "nowhere", "--out", "/tmp/x"]) == 2
    assert "unknown driving scenario" in capsys.readouterr().err


def test_encoder_train_cli_tiny(tmp_path: Path, capsys) -> None:
    target = tmp_path / "tiny.pt"
    argv = ["encoder", "train", "--scenarios", "curvy_loop", "--holdout", "hairpin"]
    argv += ["--frames", "48", "--epochs", "1", "--name", str(target), "--json"]
    assert main(argv) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["frames"] == 48 and out["holdout"] == "hairpin"
    assert {"holdout_psnr", "lateral_r2", "heading_error_r2"} <= set(out["metrics"])
    assert target.is_file() and target.with_suffix(".json").is_file()
    assert main([*argv[:4], "--holdout", "curvy_loop", *argv[6:]]) == 2
    assert "both trained on and held out" in capsys.readouterr().err


def test_plain_encoder_reconstructs_the_heldout_road(fresh_frames) -> None:
    # The paper's encoder: reconstruction only, so only the PSNR is asked of it.
    metrics = evaluate_frames(load_encoder("plain"), *fresh_frames, seed=0)
    assert metrics["holdout_psnr"] > HOLDOUT_PSNR_MIN, metrics
