"""Faults end in one line and a documented exit code, and leave nothing half-written that
looks complete: an unusable checkpoint is set aside and its batch starts again, a full disk
during a checkpoint write fails each run in one line (exit 1)."""

from __future__ import annotations

import contextlib
import io
import os
from pathlib import Path

import numpy as np
import pytest
import torch

from hfbench.cli.entry import main
from tests.security.test_pickle_payloads import Payload, batch_checkpoint

ONE_RUN = [
    "run",
    "--scenario",
    "pendulum",
    "--conditions",
    "sac",
    "--seeds",
    "1",
    "--steps",
    "150",
    "--feedback-steps",
    "100",
    "--eval-episodes",
    "1",
    "--checkpoint-every",
    "100",
    "--quiet",
    "--trainer",
    "batched",
]


def _resumes_afresh(capsys, out: Path, checkpoint: Path, needle: str) -> None:
    capsys.readouterr()
    assert main([*ONE_RUN, "--out", str(out)]) == 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    assert str(checkpoint) in err[0] and needle in err[0]
    assert "set aside as " + checkpoint.name + ".unusable" in err[0]
    assert (checkpoint.parent / (checkpoint.name + ".unusable")).is_file()
    assert not checkpoint.exists() and len(list((out / "runs").glob("*.json"))) == 1


def test_a_truncated_checkpoint_is_set_aside_and_the_rerun_finishes(tmp_path, capsys):
    out = tmp_path / "results"
    checkpoint = batch_checkpoint(ONE_RUN, out)
    checkpoint.parent.mkdir(parents=True)
    whole = io.BytesIO()
    torch.save({"version": 2, "step": 100, "executed": torch.zeros(1, 100)}, whole)
    checkpoint.write_bytes(whole.getvalue()[: len(whole.getvalue()) // 2])
    _resumes_afresh(capsys, out, checkpoint, "does not load")


def test_a_checkpoint_of_another_batch_is_set_aside(tmp_path, capsys):
    out = tmp_path / "results"
    checkpoint = batch_checkpoint(ONE_RUN, out)
    checkpoint.parent.mkdir(parents=True)
    torch.save({"version": 2, "batch_id": "0123456789abcdef", "step": 100}, checkpoint)
    _resumes_afresh(capsys, out, checkpoint, "is not a checkpoint of this batch")


def test_a_checkpoint_with_wrong_fields_is_set_aside(tmp_path, capsys):
    from hfbench.training.batched.trainer import CHECKPOINT_VERSION

    out = tmp_path / "results"
    checkpoint = batch_checkpoint(ONE_RUN, out)
    checkpoint.parent.mkdir(parents=True)
    batch = checkpoint.stem
    torch.save({"version": CHECKPOINT_VERSION, "batch_id": batch, "step": 10**12}, checkpoint)
    _resumes_afresh(capsys, out, checkpoint, "is not in 0..150")


def test_a_full_disk_during_a_checkpoint_write_is_one_line_per_run_exit_1(
    tmp_path, capsys, monkeypatch
):
    import hfbench.training.batched.trainer as trainer

    @contextlib.contextmanager
    def full_disk(path: Path, mode: str = "wb"):
        with open("/dev/full", mode) as f:  # every write: ENOSPC, from the kernel
            yield f
            f.flush()

    monkeypatch.setattr(trainer, "atomic_open", full_disk)  # one batch: it runs here
    argv = [*ONE_RUN, "--conditions", "sac,oracle-discrete", "--workers", "1"]
    argv += ["--out", str(tmp_path / "out")]
    capsys.readouterr()
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    runs = [line for line in err if "No space left on device" in line]
    assert len(runs) == 2 and all(
        line.startswith("hfbench: error: run pendulum__") for line in runs
    )
    assert all(".pt: No space left on device" in line for line in runs)
    assert len(err) == 3 and "2 of 2 runs failed" in err[-1], err
    assert not list((tmp_path / "out").rglob("*.json"))


def _one_line(capfd, argv: list[str], needle: str, code: int = 2) -> list[str]:
    capfd.readouterr()
    try:
        status = main(argv)
    except SystemExit as stop:  # argparse's own refusal
        status = stop.code
    assert status == code
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hfbench: error:") and needle in err[0], err
    return err


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        (["--steps", str(10**12)], "more than hfbench trains"),
        (["--episodes", str(10**11)], "more than hfbench trains"),
        (["--seeds", str(10**11)], "more runs than a sweep takes"),
        (["--record-transitions", "--trainer", "batched"], "--record-transitions needs"),
    ],
)
def test_impossible_sizes_are_refused_before_anything_is_written(tmp_path, capfd, extra, needle):
    out = tmp_path / "new" / "out"
    _one_line(capfd, ["run", "--scenario", "pendulum", *extra, "--out", str(out)], needle)
    assert not (tmp_path / "new").exists()  # no empty --out folder either


@pytest.mark.parametrize(
    "argv",
    [
        ["perf", "--seconds", "-1"],
        ["perf", "--seconds", "nan"],
        ["perf", "--train-steps", "0"],
        ["run", "--net", "x.net.xml", "--route", ""],
        ["run", "--net", "x.net.xml", "--route", ",,"],
    ],
    ids=" ".join,
)
def test_nonsense_arguments_are_one_line(tmp_path, capfd, argv):
    _one_line(capfd, [*argv, *(["--out", str(tmp_path / "o")] if argv[0] == "run" else [])], "")
    assert not (tmp_path / "o").exists()


def test_encoder_train_to_an_unwritable_place_is_refused_before_training(tmp_path, capfd):
    (tmp_path / "a-file").write_text("in the way")
    name = str(tmp_path / "a-file" / "weights.pt")
    _one_line(capfd, ["encoder", "train", "--frames", "8", "--epochs", "1", "--name", name], "")


@pytest.fixture
def recorded(tiny_sweep: Path, tmp_path: Path, monkeypatch) -> Path:
    """The tiny sweep with a transitions file beside its first run, Minari's root in tmp."""
    import shutil

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "minari"))
    folder = tmp_path / "results"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    (folder / "transitions").mkdir()
    return folder


def _transitions(folder: Path) -> Path:
    run = sorted((folder / "runs").glob("*.json"))[0]
    return folder / "transitions" / (run.stem + ".npz")


def test_export_refuses_an_id_without_version(recorded, capfd):
    np.savez(_transitions(recorded), rewards=np.zeros(3))
    _one_line(capfd, ["export", str(recorded), "--minari", "hfbench/curvy"], "name-vN")


@pytest.mark.parametrize("kind", ["object array", "truncated", "missing arrays"])
def test_export_refuses_a_bad_transitions_file(recorded, tmp_path, capfd, kind):
    npz = _transitions(recorded)
    marker = tmp_path / "pwned-npz"
    if kind == "object array":
        np.savez(npz, observations=np.array([Payload(marker)], dtype=object))
    elif kind == "truncated":
        np.savez(npz, rewards=np.zeros(1000))
        npz.write_bytes(npz.read_bytes()[:300])
    else:
        np.savez(npz, rewards=np.zeros(3))
    _one_line(capfd, ["export", str(recorded), "--minari", "hfbench/x-v0"], npz.name)
    assert not marker.exists() and not (tmp_path / "minari" / "hfbench").exists()


@pytest.mark.parametrize("content", [b"", b"PK\x05\x06" + bytes(18)], ids=["0 bytes", "empty zip"])
def test_watch_on_an_empty_policy_zip_is_one_line(tiny_sweep, tmp_path, capfd, content):
    import json
    import shutil

    folder = tmp_path / "results"
    shutil.copytree(tiny_sweep, folder)
    run = sorted((folder / "runs").glob("*.json"))[0]
    (folder / json.loads(run.read_text())["policy_file"]).write_bytes(content)
    _one_line(capfd, ["watch", str(run)], "not a loadable SAC policy")


def test_watch_video_into_a_folder_leaves_no_partial_file(tiny_sweep, tmp_path, capfd):
    run = sorted((tiny_sweep / "runs").glob("*.json"))[0]
    videos = tmp_path / "videos"
    videos.mkdir()
    _one_line(capfd, ["watch", str(run), "--video", str(videos)], "is a folder")
    assert list(tmp_path.rglob("*partial*")) == []


def _real_transitions(folder: Path, episodes: int = 3, steps: int = 4) -> None:
    """Transitions of the first run's env, stepped for real: ``episodes`` short episodes."""
    import json

    from hfbench.protocol.builders import make_env
    from hfbench.protocol.config import RunConfig
    from hfbench.records.transitions import StepRecord, TransitionLog, write_transitions

    npz = _transitions(folder)
    config = RunConfig.from_dict(
        json.loads((folder / "runs" / (npz.stem + ".json")).read_text())["config"]
    )
    env = make_env(config)
    try:
        log = TransitionLog(env.observation_space, env.action_space)
        for episode in range(episodes):
            observation, _ = env.reset(seed=episode)
            log.start_episode(observation)
            for step in range(steps):
                action = env.action_space.sample()
                observation, reward, terminated, truncated, _ = env.step(action)
                truncated = truncated or step == steps - 1
                log.add(
                    StepRecord(action, float(reward), observation, terminated, truncated, False)
                )
                if terminated or truncated:
                    break
    finally:
        env.close()
    write_transitions(npz, log)


def test_export_on_a_full_disk_leaves_no_dataset_and_the_retry_succeeds(
    recorded, tmp_path, capfd, monkeypatch
):
    import errno

    import minari
    import pyarrow.dataset

    _real_transitions(recorded)
    dataset = tmp_path / "minari" / "hfbench" / "full-v0"
    write = pyarrow.dataset.write_dataset  # what Minari's arrow storage writes each episode with
    seen: list[Path] = []

    def disk_full_after_one_episode(data, base_dir, *args, **kwargs):
        if seen:  # the first episode is on disk: the disk fills up during the second
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(base_dir))
        write(data, base_dir, *args, **kwargs)
        seen.extend(p for p in dataset.rglob("*") if p.is_file())

    monkeypatch.setattr(pyarrow.dataset, "write_dataset", disk_full_after_one_episode)
    argv = ["export", str(recorded), "--minari", "hfbench/full-v0"]
    (line,) = _one_line(capfd, argv, "No space left on device")
    assert str(dataset / "data") in line
    assert any(p.suffix == ".json" for p in seen) and any(p.parent.name == "data" for p in seen)
    assert not dataset.exists()  # the half-written dataset is gone

    monkeypatch.setattr(pyarrow.dataset, "write_dataset", write)
    capfd.readouterr()
    assert main(argv) == 0
    assert "exists already" not in capfd.readouterr().err
    assert minari.load_dataset("hfbench/full-v0").total_episodes == 3
