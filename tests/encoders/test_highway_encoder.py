"""The ``latent`` mode on highway-env's scenarios: the shipped ``highway`` weights (trained on
highway-env's own view), the env that encodes its view, and the checks that keep camera
weights and view weights apart."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from hfbench.encoders.autoencoder import (
    WEIGHTS_DIR,
    EncoderWeightsError,
    default_weights,
    hfbench_version,
    load_encoder,
    read_metadata,
)
from hfbench.encoders.collect import collect
from hfbench.encoders.evaluate import EVAL_SEED, evaluate_frames
from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
from hfbench.scenarios.envs.highway_tracks import HIGHWAY_ENCODER, HIGHWAY_TRACKS
from hfbench.scenarios.highway.adapter import HighwayDrivingEnv
from hfbench.scenarios.highway.top_down_view import latent_view_config
from hfbench.scenarios.render.shared_camera import shared_scenes

torch.set_num_threads(1)

# Reconstruction PSNR of the shipped weights on fresh frames of both tracks (seed
# EVAL_SEED): 19.88 dB on the training frames, 20.17 dB on 100 fresh frames per track
# (measured), where the mean image scores 19.08 dB: the view is mostly the grey road, and
# the encoder draws the lane lines and the car. The threshold sits between the two.
FRESH_PSNR_MIN = 19.6


@pytest.fixture(autouse=True)
def _headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # the view must draw without a display


def test_the_shipped_weights_record_highway_envs_view_and_no_camera() -> None:
    meta = read_metadata(HIGHWAY_ENCODER)
    assert meta["scenarios"] == list(HIGHWAY_TRACKS) and meta["state_weight"] == 0.0
    assert meta["input_size"] == [64, 64, 3] and meta["latent_size"] == 32
    assert meta["view"] == latent_view_config(64, 64) and "camera" not in meta
    assert meta["hfbench_version"] == hfbench_version()
    assert {"train_psnr", "lateral_r2", "heading_error_r2"} <= set(meta["metrics"])
    assert (WEIGHTS_DIR / f"{HIGHWAY_ENCODER}.pt").stat().st_size < 5e6
    assert default_weights("highway:racetrack") == HIGHWAY_ENCODER
    assert default_weights("curvy_loop") == "plain"


def test_the_weights_reconstruct_fresh_frames_better_than_the_mean_image() -> None:
    fresh = collect(list(HIGHWAY_TRACKS), 60, seed=EVAL_SEED)
    assert fresh.frames.shape == (120, 64, 64, 3) and fresh.frames.std() > 5.0
    metrics = evaluate_frames(load_encoder(HIGHWAY_ENCODER), fresh, None, seed=0)
    mean = fresh.frames.mean(axis=0) / 255.0
    mean_psnr = -10.0 * np.log10(np.mean((fresh.frames / 255.0 - mean) ** 2))
    assert metrics["train_psnr"] > FRESH_PSNR_MIN > mean_psnr, (metrics, mean_psnr)


@pytest.mark.parametrize("name", list(HIGHWAY_TRACKS))
def test_the_latent_env_encodes_highway_envs_view(name: str) -> None:
    env = HighwayDrivingEnv(name, {"obs": "latent"})
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    model = env._obs_model
    frame = model.frame(env)
    assert frame.shape == (64, 64, 3) and frame.std() > 5.0  # not blank under the dummy driver
    np.testing.assert_array_equal(obs, model.encoder.encode(frame))
    assert env.observation_space.contains(obs)
    env.close()


def test_camera_weights_are_refused_on_highway_env_and_view_weights_on_sumo() -> None:
    with pytest.raises(EncoderWeightsError, match="--encoder highway"):
        HighwayDrivingEnv("highway:racetrack", DrivingConfig(obs="latent", encoder="plain"))
    before = shared_scenes()
    with pytest.raises(EncoderWeightsError, match="trained on highway-env's view"):
        DrivingEnv("curvy_loop", DrivingConfig(obs="latent", encoder=HIGHWAY_ENCODER))
    assert shared_scenes() == before  # the refused env holds no camera scene
