"""Pickle payloads in a results folder run no code: a crafted policy zip (in SB3's
cloudpickled ``data`` or in its weights) and a crafted batch checkpoint are refused in one
line, exit 2, and the payload's file is never created."""

from __future__ import annotations

import base64
import contextlib
import io
import json
import shutil
import zipfile
from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

from hfbench.cli.entry import main
from hfbench.records.policies import SETTINGS_MEMBER, load_policy
from hfbench.scenarios.common.errors import UserError


class Payload:
    """Unpickling it creates ``marker`` (harmless stand-in for arbitrary code)."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self):
        return (open, (str(self.marker), "w"))


def _members(path: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as archive:
        return {name: archive.read(name) for name in archive.namelist()}


def _write_zip(path: Path, members: dict[str, bytes]) -> None:
    with zipfile.ZipFile(path, "w") as archive:
        for name, data in members.items():
            archive.writestr(name, data)


@pytest.fixture
def sweep(tiny_sweep: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "shared-results"
    shutil.copytree(tiny_sweep, copy)
    return copy


def _run_and_policy(sweep: Path) -> tuple[Path, Path]:
    run = sorted((sweep / "runs").glob("*.json"))[0]
    return run, sweep / json.loads(run.read_text())["policy_file"]


def _refused(capsys, argv: list[str], marker: Path, needle: str) -> None:
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hfbench: error:") and needle in err[0], err
    assert not marker.exists(), "the payload ran"


def test_a_payload_in_sb3_data_runs_with_sb3_load_but_not_with_watch(sweep, tmp_path, capsys):
    run, policy = _run_and_policy(sweep)
    marker = tmp_path / "pwned-data"
    members = _members(policy)
    data = json.loads(members["data"])
    blob = base64.b64encode(torch.serialization.pickle.dumps(Payload(marker))).decode()
    data["policy_class"] = {":type:": "<class 'abc.ABCMeta'>", ":serialized:": blob}
    members["data"] = json.dumps(data).encode()
    _write_zip(policy, members)

    with contextlib.suppress(Exception):  # the payload is live: SB3's own loader runs it
        SAC.load(policy, device="cpu")
    assert marker.exists()
    marker.unlink()

    _refused(capsys, ["watch", str(run)], marker, "would run code when unpickled (io.open)")


def test_a_payload_in_the_weights_is_refused_by_weights_only(sweep, tmp_path, capsys):
    run, policy = _run_and_policy(sweep)
    marker = tmp_path / "pwned-weights"
    members = _members(policy)
    state = torch.load(io.BytesIO(members["policy.pth"]), weights_only=True)
    state["actor.mu.weight"] = Payload(marker)
    buffer = io.BytesIO()
    torch.save(state, buffer)
    members["policy.pth"] = buffer.getvalue()
    _write_zip(policy, members)
    _refused(capsys, ["watch", str(run)], marker, "not a loadable SAC policy")


def test_a_zip_without_plain_settings_is_refused(sweep, tmp_path, capsys):
    run, policy = _run_and_policy(sweep)
    members = _members(policy)
    del members[SETTINGS_MEMBER]  # a plain SB3 zip: its spaces exist only as pickles
    _write_zip(policy, members)
    _refused(capsys, ["watch", str(run)], tmp_path / "none", f"it has no {SETTINGS_MEMBER}")


@pytest.mark.parametrize(
    ("change", "needle"),
    [
        ({"observation_space": {"type": "Box", "shape": [1 << 20, 1 << 20]}}, "shape"),
        ({"policy_kwargs": {"net_arch": [1 << 30]}}, "net_arch"),
        ({"policy_kwargs": {"features_extractor_class": "os.system"}}, "policy_kwargs"),
        ({"policy": "builtins.eval"}, "not an SAC"),
        ({"action_space": {"type": "Box", "shape": [1], "dtype": "float32", "low": "nan"}}, ""),
    ],
)
def test_crafted_plain_settings_are_bounded_and_checked(sweep, change, needle):
    _, policy = _run_and_policy(sweep)
    members = _members(policy)
    settings = {**json.loads(members[SETTINGS_MEMBER]), **change}
    members[SETTINGS_MEMBER] = json.dumps(settings).encode()
    _write_zip(policy, members)
    with pytest.raises(UserError, match=needle):
        load_policy(policy)


def test_the_suites_loader_acts_as_sb3_load(tiny_sweep):
    for path in sorted((tiny_sweep / "policies").glob("*.zip")):
        trusted, rebuilt = SAC.load(path, device="cpu"), load_policy(path)
        assert rebuilt.observation_space == trusted.observation_space
        assert rebuilt.action_space == trusted.action_space
        observations = np.random.default_rng(0).normal(size=(8, *trusted.observation_space.shape))
        for obs in observations:
            a, _ = trusted.predict(obs, deterministic=True)
            b, _ = rebuilt.predict(obs, deterministic=True)
            assert np.array_equal(a, b)


BATCHED = [
    "run",
    "--scenario",
    "pendulum",
    "--conditions",
    "sac,oracle-discrete",
    "--seeds",
    "1",
    "--steps",
    "200",
    "--feedback-steps",
    "150",
    "--eval-episodes",
    "1",
    "--checkpoint-every",
    "100",
    "--quiet",
    "--trainer",
    "batched",
    "--workers",
    "1",  # one batch, whose checkpoint batch_checkpoint plants
]


def batch_checkpoint(argv: list[str], out: Path) -> Path:
    """Where the single batch of the sweep ``argv`` (one worker) checkpoints in ``out``."""
    from hfbench.cli.cmd_run import build_configs
    from hfbench.cli.entry import build_parser
    from hfbench.sweep.batched_units import batch_units
    from hfbench.sweep.work_units import SweepOptions

    configs = build_configs(build_parser().parse_args([*argv, "--out", str(out)]))
    (unit,) = batch_units(configs, out, 1, SweepOptions())
    return unit.checkpoint


def test_a_payload_in_a_checkpoint_is_refused_before_anything_loads(tmp_path, capsys):
    out, marker = tmp_path / "shared-results", tmp_path / "pwned-checkpoint"
    checkpoint = batch_checkpoint(BATCHED, out)
    checkpoint.parent.mkdir(parents=True)
    torch.save({"version": 2, "step": 0, "hook": Payload(marker)}, checkpoint)
    with contextlib.suppress(Exception):  # the payload is live: a trusting load runs it
        torch.load(checkpoint, weights_only=False)
    assert marker.exists()
    marker.unlink()

    _refused(capsys, [*BATCHED, "--out", str(out)], marker, "would run code when loaded (io.open)")
    assert checkpoint.exists() and not (out / "runs").exists()  # kept for a look, no training
