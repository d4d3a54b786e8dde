"""Faults end in one line and a documented exit code, and leave nothing half-written that
looks complete: an unusable checkpoint is set aside and its batch starts again, a full disk
during a checkpoint write fails each run in one line (exit 1)."""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

import torch

from hfbench.cli.entry import main
from tests.security.test_pickle_payloads import batch_checkpoint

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
    argv = [*ONE_RUN, "--conditions", "sac,oracle-discrete", "--out", str(tmp_path / "out")]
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
