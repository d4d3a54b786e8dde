"""highway-env's scenarios through the command line, on the real highway-env, tiny budgets:
``drive`` reports the lap, ``run`` prints a leaderboard (the batched trainer, the
``kinematics`` and the ``latent`` modes), ``watch`` of its policy draws real frames, and
``--vehicle``/``--friction`` are refused there, not ignored."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.protocol.config import RunConfig


@pytest.fixture(autouse=True)
def _headless(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")


def _video_frames(path: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    frames = []
    ok, frame = capture.read()
    while ok:
        frames.append(frame)
        ok, frame = capture.read()
    capture.release()
    return frames


def test_drive_completes_a_racetrack_lap_and_says_which_car(capsys) -> None:
    assert main(["drive", "--scenario", "highway:racetrack", "--laps", "1", "--json"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["scenario"] == "highway:racetrack"
    assert result["laps_completed"] == 1 and len(result["lap_times"]) == 1
    assert result["off_road_events"] == result["collisions"] == 0
    assert result["vehicle"] == "highway-kinematic" and result["grip_limit"] is None


@pytest.mark.parametrize("command", ["drive", "run"])
@pytest.mark.parametrize(
    ("flags", "named"),
    [
        (["--vehicle", "dynamic"], "--vehicle"),
        (["--vehicle", "kinematic"], "--vehicle"),
        (["--friction", "0.6"], "--friction"),
        (["--vehicle", "dynamic", "--friction", "1.0"], "--vehicle and --friction"),
    ],
)
def test_car_options_are_refused_on_highway_env(command: str, flags, named: str, capsys) -> None:
    argv = [command, "--scenario", "highway:lane-keeping", *flags]
    assert main([*argv, "--out", "/nonexistent/x"] if command == "run" else argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    verb = "do" if " and " in named else "does"
    assert f"{named} {verb} not apply to highway:lane-keeping" in err
    assert "'highway-bicycle'" in err


def test_run_configs_record_highway_envs_own_cars_and_keep_other_ids() -> None:
    race = RunConfig(scenario="highway:racetrack", condition="sac", seed=0, steps=10)
    lane = RunConfig(scenario="highway:lane-keeping", condition="sac", seed=0, steps=10)
    assert (race.vehicle, lane.vehicle) == ("highway-kinematic", "highway-bicycle")
    assert RunConfig.from_dict(lane.to_dict()) == lane
    # The SUMO and pendulum tracks' run ids, as before highway-env's cars had names.
    sumo = RunConfig(scenario="curvy_loop", condition="sac", seed=0, steps=10)
    assert sumo.vehicle == "dynamic" and sumo.to_dict()["vehicle"] == "dynamic"
    pendulum = RunConfig(scenario="pendulum", condition="sac", seed=0, steps=10)
    assert "vehicle" not in pendulum.to_dict()


def test_run_prints_a_leaderboard_and_watch_draws_its_policy(tmp_path: Path, capsys) -> None:
    out = tmp_path / "sweep"
    argv = ["run", "--scenario", "highway:lane-keeping", "--conditions", "sac,steer-discrete"]
    argv += ["--seeds", "1", "--steps", "300", "--eval-episodes", "1", "--out", str(out)]
    assert main([*argv, "--workers", "1"]) == 0  # in this process: no worker start-up
    printed = capsys.readouterr().out
    assert "highway:lane-keeping" in printed and "steer-discrete" in printed
    assert f"leaderboard: {out / 'leaderboard.json'}" in printed
    runs = sorted((out / "runs").glob("*steer-discrete*.json"))
    assert len(runs) == 1
    config = json.loads(runs[0].read_text())["config"]
    assert config["vehicle"] == "highway-bicycle" and config["obs"] == "kinematics"

    video = tmp_path / "watch.mp4"
    assert main(["watch", str(runs[0]), "--video", str(video)]) == 0
    frames = _video_frames(video)
    assert frames, "no frame in the video"
    height, width = frames[0].shape[:2]
    assert height % 16 == 0 and width % 16 == 0  # no resize by the video writer
    assert all(frame.std() > 5.0 for frame in frames[:: max(1, len(frames) // 5)])


def test_run_with_the_latent_observation_on_the_batched_trainer(tmp_path: Path, capsys) -> None:
    out = tmp_path / "latent"
    argv = ["run", "--scenario", "highway:racetrack", "--obs", "latent", "--conditions", "sac"]
    argv += ["--seeds", "1", "--steps", "120", "--eval-episodes", "1", "--out", str(out)]
    assert main([*argv, "--workers", "1"]) == 0
    assert f"leaderboard: {out / 'leaderboard.json'}" in capsys.readouterr().out
    (run,) = (out / "runs").glob("*.json")
    config = json.loads(run.read_text())["config"]
    assert config["trainer"] == "batched" and config["encoder"] == "highway"
    assert len(config["encoder_sha256"]) == 64


def test_render_writes_the_latent_view_beside_its_reconstruction(tmp_path: Path, capsys) -> None:
    out, video = tmp_path / "frames", tmp_path / "render.mp4"
    argv = ["render", "--scenario", "highway:racetrack", "--frames", "4"]
    assert main([*argv, "--out", str(out), "--video", str(video)]) == 0
    assert "frame | reconstruction" in capsys.readouterr().out
    pngs = sorted(out.glob("frame_*.png"))
    assert len(pngs) == 4
    first = cv2.imread(str(pngs[0]))
    assert first.shape == (64, 64, 3) and first.std() > 5.0
    assert len(_video_frames(video)) == 4
    assert main([*argv, "--video", str(video), "--encoder", "plain"]) == 2
    assert "--encoder highway" in capsys.readouterr().err


def test_drive_video_records_highway_envs_view_and_its_weights(tmp_path: Path) -> None:
    from hfbench.drives.expert_drive import FrameRecorder
    from hfbench.scenarios.envs.driving_env import DrivingConfig
    from hfbench.scenarios.highway.adapter import HighwayDrivingEnv
    from hfbench.scenarios.highway.top_down_view import TopDownView

    env = HighwayDrivingEnv("highway:lane-keeping", DrivingConfig(obs="kinematics"))
    recorder = FrameRecorder()
    try:
        env.reset(seed=0)
        view = TopDownView(env.highway, env.config.camera.height, env.config.camera.width)
        for _ in range(3):
            recorder(env)
            env.step(np.zeros(2, dtype=np.float32))
        expected = view.frame()
        recorder(env)
        view.close()
    finally:
        env.close()
    assert np.array_equal(recorder.frames[-1], expected)  # not the SUMO camera's frame
    assert recorder.weights == "highway"
    video = tmp_path / "drive.mp4"
    recorder.write(video)
    assert len(_video_frames(video)) == 4
