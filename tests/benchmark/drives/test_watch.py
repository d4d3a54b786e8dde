"""``hfbench watch``: replays reproduce the run's evaluation, videos are what they claim,
bad inputs are one line and exit 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest

from hfbench.cli.entry import main

TINY_DRIVING = [
    "run",
    "--scenario",
    "curvy_loop",
    "--obs",
    "truth",
    "--conditions",
    "sac,steer-discrete",
    "--seeds",
    "1",
    "--steps",
    "300",
    "--feedback-steps",
    "200",
    "--eval-episodes",
    "2",
    "--workers",
    "2",
    "--quiet",
]


@pytest.fixture(scope="module")
def driving_sweep(tmp_path_factory) -> Path:
    """A finished tiny curvy_loop sweep on truth (sac and steer-discrete, 300 steps)."""
    out = tmp_path_factory.mktemp("watch-sweep")
    assert main([*TINY_DRIVING, "--out", str(out)]) == 0
    return out


def _run(folder: Path, condition: str) -> Path:
    (path,) = (folder / "runs").glob(f"*__{condition}__*.json")
    return path


def _frames(path: Path) -> list[np.ndarray]:
    capture = cv2.VideoCapture(str(path))
    frames = []
    while True:
        ok, frame = capture.read()
        if not ok:
            break
        frames.append(frame)
    capture.release()
    return frames


def _watch_json(capsys, *argv: str) -> list[dict]:
    capsys.readouterr()
    assert main(["watch", *argv, "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_replay_reproduces_the_runs_evaluation_and_films_it(driving_sweep, tmp_path, capsys):
    run = _run(driving_sweep, "steer-discrete")
    video = tmp_path / "out.mp4"
    capsys.readouterr()
    assert main(["watch", str(run), "--episodes", "2", "--video", str(video)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].startswith("steer-discrete seed0 episode 1: return ")
    assert lines[-1] == f"video: {video}"
    episodes = _watch_json(capsys, str(run), "--episodes", "2")
    evals = json.loads(run.read_text())["eval_returns"]
    assert [e["episode_return"] for e in episodes] == pytest.approx(evals, abs=1e-5)
    assert [e["eval_return"] for e in episodes] == evals
    for e in episodes:
        assert e["laps"] == 0 and e["ended"] in ("off road", "step limit")
        assert e["mean_abs_lateral"] > 0.0 and e["mean_expert_gap"] is None
    frames = _frames(video)
    assert len(frames) == sum(e["length"] + 1 for e in episodes)  # reset frame + each step
    assert frames[0].shape == (320, 480, 3)
    assert all(f.std() > 20.0 for f in frames)
    assert not np.array_equal(frames[0], frames[1])
    assert not list(tmp_path.glob("*.partial*"))


def test_with_expert_reports_the_gap_also_for_plain_sac(driving_sweep, capsys):
    for condition in ("sac", "steer-discrete"):
        (episode,) = _watch_json(capsys, str(_run(driving_sweep, condition)), "--with-expert")
        assert episode["mean_expert_gap"] > 0.0


def test_compare_films_runs_side_by_side_from_one_spawn(driving_sweep, tmp_path, capsys):
    video = tmp_path / "compare.mp4"
    sac, steer = _run(driving_sweep, "sac"), _run(driving_sweep, "steer-discrete")
    episodes = _watch_json(capsys, str(sac), "--compare", str(steer), "--video", str(video))
    assert [e["label"] for e in episodes] == ["sac seed0", "steer-discrete seed0"]
    frames = _frames(video)
    assert frames[0].shape == (320, 960, 3)
    assert len(frames) == max(e["length"] for e in episodes) + 1
    # The reset frames of both panels show the same spawn (below the text lines).
    left, right = frames[0][50:, :480].astype(int), frames[0][50:, 480:].astype(int)
    assert np.abs(left - right).mean() < 2.0
    assert np.abs(frames[-1][50:, :480].astype(int) - frames[-1][50:, 480:]).mean() > 2.0


def test_pendulum_replay_matches_its_evaluation(tiny_sweep, capsys):
    for run in sorted((tiny_sweep / "runs").glob("*.json")):
        (episode,) = _watch_json(capsys, str(run))
        evals = json.loads(run.read_text())["eval_returns"]
        assert episode["episode_return"] == pytest.approx(evals[0], abs=1e-5)
        assert episode["laps"] is None and episode["mean_abs_lateral"] is None


def test_runs_evaluated_together_in_one_batch_each_replay_their_own(tmp_path, capsys):
    # Three runs in one batch (--workers 1): their evaluation episodes were stepped together,
    # one actor forward for all; each run's replay alone gives its own evaluation.
    out = tmp_path / "one-batch"
    argv = [*TINY_DRIVING[:5], "--conditions", "sac", "--seeds", "3", "--steps", "150"]
    argv += ["--eval-episodes", "2", "--workers", "1", "--quiet", "--out", str(out)]
    assert main(argv) == 0
    runs = sorted((out / "runs").glob("*.json"))
    assert len(runs) == 3
    returns = set()
    for run in runs:
        record = json.loads(run.read_text())
        assert record["config"]["trainer"] == "batched"
        episodes = _watch_json(capsys, str(run), "--episodes", "2")
        # Monitor rounds an evaluation return to 6 decimals; the replay sums unrounded.
        assert [e["episode_return"] for e in episodes] == pytest.approx(
            record["eval_returns"], abs=1e-6
        )
        assert [e["length"] for e in episodes] == record["eval_lengths"]
        returns.add(tuple(record["eval_returns"]))
    assert len(returns) == 3  # three policies, three evaluations


def _one_line_exit_2(capsys, argv: list[str], needle: str) -> None:
    capsys.readouterr()
    assert main(["watch", *argv]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("hfbench: error:") and needle in err
    assert len(err.splitlines()) == 1


def test_bad_inputs_are_one_line_and_exit_2(driving_sweep, tiny_sweep, tmp_path, capsys):
    _one_line_exit_2(capsys, [str(tmp_path / "missing.json")], "no such run file")
    (tmp_path / "bad.json").write_text("{not json")
    _one_line_exit_2(capsys, [str(tmp_path / "bad.json")], "not a valid hfbench run file")

    copy = tmp_path / "copy"
    shutil.copytree(driving_sweep, copy)
    run = _run(copy, "sac")
    record = json.loads(run.read_text())
    (copy / record["policy_file"]).write_bytes(b"PK\x03\x04 not really a zip")
    _one_line_exit_2(capsys, [str(run)], "not a loadable SAC policy")
    (copy / record["policy_file"]).unlink()  # as on a checkout: policies are git-ignored
    _one_line_exit_2(capsys, [str(run)], "policy file not found")
    assert main(["watch", str(run)]) == 2
    err = capsys.readouterr().err
    assert "git-ignored" in err and "hfbench run --scenario curvy_loop" in err
    assert "--conditions sac --seeds 1" in err and "--out retrained/curvy_loop" in err
    record["policy_file"] = None
    run.write_text(json.dumps(record))
    _one_line_exit_2(capsys, [str(run)], "no saved policy")

    steer = str(_run(driving_sweep, "steer-discrete"))
    _one_line_exit_2(capsys, [steer, "--compare", steer], "--video")
    pendulum = str(next((tiny_sweep / "runs").glob("*.json")))
    video = tmp_path / "mixed.mp4"
    _one_line_exit_2(capsys, [steer, "--compare", pendulum, "--video", str(video)], "one scenario")
    assert not video.exists() and not list(tmp_path.glob(".mixed*"))
