"""Files a results folder holds are read only where they are regular files inside it: a
link out of the folder (to someone's key, say), a named pipe (which would block the
command) or an oversized file is refused in one line, exit 2, and nothing is read from it."""

from __future__ import annotations

import contextlib
import json
import os
import pickle
import shutil
import threading
from pathlib import Path

import numpy as np
import pytest
import torch

from hfbench.cli.entry import main
from hfbench.records import untrusted_files
from hfbench.records.untrusted_files import UntrustedFileError, read_text
from tests.security.test_pickle_payloads import BATCHED, Payload, batch_checkpoint

SECRET = '{"private": "the content of a file outside the results folder"}'


@pytest.fixture
def sweep(tiny_sweep: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "shared-results"
    shutil.copytree(tiny_sweep, copy)
    return copy


def _main_within(argv: list[str], seconds: float = 60.0) -> int:
    """``main(argv)``, failing the test where it has not returned within ``seconds``."""
    result: list[int] = []
    worker = threading.Thread(target=lambda: result.append(main(argv)), daemon=True)
    worker.start()
    worker.join(seconds)
    assert result, f"hfbench {' '.join(argv)} blocked for {seconds} s"
    return result[0]


def _one_error(capsys, needle: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hfbench: error:") and needle in err[0], err


def test_a_run_file_linking_outside_the_folder_is_not_read(sweep, tmp_path, capsys):
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    # A valid run file outside: were it read, it would count as a seed of the folder.
    first = sorted((sweep / "runs").glob("*.json"))[0]
    (outside / "run.json").write_text(first.read_text().replace('"seed": 0', '"seed": 7'))
    (sweep / "runs" / "planted.json").symlink_to(outside / "run.json")
    capsys.readouterr()
    assert main(["leaderboard", str(sweep), "--format", "json"]) == 2
    _one_error(capsys, "links outside the folder")
    assert main(["leaderboard", str(sweep), "--format", "json", "--skip-invalid"]) == 0
    captured = capsys.readouterr()
    assert "links outside the folder" in captured.err
    assert all(entry["seeds"] == [0] for entry in json.loads(captured.out)["entries"])


def test_a_link_to_a_secret_is_named_but_its_content_never_shown(sweep, tmp_path, capsys):
    secret = tmp_path / "secret.json"
    secret.write_text(SECRET)
    (sweep / "runs" / "planted.json").symlink_to(secret)
    assert main(["report", str(sweep)]) == 2
    captured = capsys.readouterr()
    assert "links outside the folder" in captured.err
    assert "private" not in captured.err + captured.out
    assert not (sweep / "report.md").exists() or "private" not in (sweep / "report.md").read_text()


def test_a_link_inside_the_folder_is_read(sweep, capsys):
    first = sorted((sweep / "runs").glob("*.json"))[0]
    (sweep / "copies").mkdir()
    shutil.move(first, sweep / "copies" / first.name)
    first.symlink_to(Path("..") / "copies" / first.name)
    assert main(["leaderboard", str(sweep), "--format", "json"]) == 0


def test_a_named_pipe_does_not_block_the_reader(sweep, capsys):
    os.mkfifo(sweep / "runs" / "pipe.json")
    assert _main_within(["leaderboard", str(sweep)]) == 2
    _one_error(capsys, "not a regular file")


def test_an_oversized_run_file_is_refused_before_it_is_read(sweep, capsys):
    huge = sweep / "runs" / "huge.json"
    with huge.open("wb") as f:  # sparse: no disk used, and never read
        f.truncate(untrusted_files.MAX_DOCUMENT_BYTES + 1)
    assert main(["leaderboard", str(sweep)]) == 2
    _one_error(capsys, f"more than the {untrusted_files.MAX_DOCUMENT_BYTES}")


def test_read_text_refuses_links_out_pipes_and_large_files(tmp_path):
    root = tmp_path / "root"
    root.mkdir()
    (tmp_path / "out.json").write_text("{}")
    (root / "in.json").write_text("{}")
    (root / "link.json").symlink_to(tmp_path / "out.json")
    os.mkfifo(root / "pipe.json")
    assert read_text(root / "in.json", root) == "{}"
    with pytest.raises(UntrustedFileError, match="links outside"):
        read_text(root / "link.json", root)
    with pytest.raises(UntrustedFileError, match="not a regular file"):
        read_text(root / "pipe.json", root)
    with pytest.raises(UntrustedFileError, match="more than the 1 "):
        read_text(root / "in.json", root, max_bytes=1)
    with pytest.raises(FileNotFoundError):
        read_text(root / "missing.json", root)


def test_a_policy_linking_outside_the_folder_is_not_loaded(sweep, tmp_path, capsys):
    run = sorted((sweep / "runs").glob("*.json"))[0]
    policy = sweep / json.loads(run.read_text())["policy_file"]
    moved = tmp_path / "outside.zip"
    shutil.move(policy, moved)
    policy.symlink_to(moved)
    capsys.readouterr()
    assert main(["watch", str(run), "--episodes", "1"]) == 2
    _one_error(capsys, "links outside the folder")


def test_a_checkpoint_that_is_a_pipe_or_links_out_is_refused(tmp_path, capsys):
    out = tmp_path / "shared-results"
    checkpoint = batch_checkpoint(BATCHED, out)
    checkpoint.parent.mkdir(parents=True)
    os.mkfifo(checkpoint)
    assert _main_within([*BATCHED, "--out", str(out)]) == 2
    _one_error(capsys, "not a regular file")
    assert not (out / "runs").exists()  # nothing trained
    checkpoint.unlink()
    elsewhere = tmp_path / "elsewhere.pt"
    torch.save({"version": 2}, elsewhere)
    checkpoint.symlink_to(elsewhere)
    assert main([*BATCHED, "--out", str(out)]) == 2
    _one_error(capsys, "links outside the folder")
    assert not (out / "runs").exists()


def test_session_buffers_round_trip_as_plain_arrays(tmp_path):
    from stable_baselines3 import SAC

    from hfbench.scenarios.common.errors import UserError
    from hfbench.training import session_checkpoint

    model = SAC("MlpPolicy", "Pendulum-v1", buffer_size=50, learning_starts=10, seed=0)
    model.learn(60)  # wraps the 50-step buffer
    path = tmp_path / session_checkpoint.BUFFER_FILE
    session_checkpoint.save_buffer(path, model.replay_buffer)
    fresh = SAC("MlpPolicy", "Pendulum-v1", buffer_size=50, seed=1)
    session_checkpoint.load_buffer(path, tmp_path, fresh.replay_buffer)
    assert (fresh.replay_buffer.pos, fresh.replay_buffer.full) == (10, True)
    for name in session_checkpoint.BUFFER_ARRAYS:
        saved, restored = getattr(model.replay_buffer, name), getattr(fresh.replay_buffer, name)
        assert np.array_equal(restored, saved)
    small = SAC("MlpPolicy", "Pendulum-v1", buffer_size=40, seed=1)
    with pytest.raises(UserError, match="observations is float32"):
        session_checkpoint.load_buffer(path, tmp_path, small.replay_buffer)


def test_a_session_checkpoint_runs_no_pickle(tmp_path):
    """SB3's ``load_replay_buffer`` unpickles; the session checkpoint keeps arrays, refuses
    object arrays in them, and refuses an older checkpoint's pickled buffer unread."""
    from stable_baselines3 import SAC

    from hfbench.scenarios.common.errors import UserError
    from hfbench.training import session_checkpoint

    marker = tmp_path / "pwned-buffer"
    folder = tmp_path / "checkpoints" / "run.session"
    folder.mkdir(parents=True)
    with (folder / session_checkpoint.BUFFER_FILE).open("wb") as f:
        np.savez(f, pos=np.int64(0), full=np.bool_(False),
                 observations=np.array([Payload(marker)], dtype=object))  # fmt: skip
    model = SAC("MlpPolicy", "Pendulum-v1", buffer_size=50, seed=0)
    with pytest.raises(UserError, match="not a replay buffer of hfbench"):
        session_checkpoint.load_buffer(folder / session_checkpoint.BUFFER_FILE, folder,
                                       model.replay_buffer)  # fmt: skip
    assert not marker.exists()

    legacy = folder / session_checkpoint.LEGACY_BUFFER_FILE
    legacy.write_bytes(pickle.dumps(Payload(marker)))
    with contextlib.suppress(Exception):  # the payload is live: SB3's own loader runs it
        model.load_replay_buffer(legacy)
    assert marker.exists()
    marker.unlink()
    with pytest.raises(UserError, match="pickled replay buffer"):
        session_checkpoint.exists(folder)
    assert not marker.exists()


def test_planted_links_where_hfbench_writes_are_replaced_not_written_through(sweep, tmp_path):
    """A shared folder may hold links where ``plot`` and ``report`` write (a figure's name,
    ``report.md``, a temp name an older hfbench used): each is replaced by the new file,
    and what it pointed at is left as it was."""
    assert main(["plot", str(sweep)]) == 0
    figures = sorted((sweep / "plots").glob("*.*"))
    assert figures
    victim = tmp_path / "victim.txt"
    victim.write_text("untouched")
    names = [*figures, sweep / "report.md", sweep / "report.html", sweep / "report.md.partial",
             sweep / "report.html.partial"]  # fmt: skip
    for name in names:
        name.unlink(missing_ok=True)
        name.symlink_to(victim)
    assert main(["plot", str(sweep)]) == 0
    assert main(["report", str(sweep), "--html"]) == 0
    assert victim.read_text() == "untouched"
    for name in [*figures, sweep / "report.md", sweep / "report.html"]:
        assert not name.is_symlink() and name.stat().st_size > 0, name
