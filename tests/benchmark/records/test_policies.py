"""Saved agents: each run's final policy in SB3's format, named after its run file."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest
from stable_baselines3 import SAC

from hfbench.cli.entry import main
from hfbench.records.run_files import validate
from tests.conftest import TINY_PENDULUM


def test_every_run_saves_a_loadable_policy_named_after_its_file(tiny_sweep: Path) -> None:
    runs = sorted((tiny_sweep / "runs").glob("*.json"))
    assert len(runs) == 3
    for run in runs:
        document = json.loads(run.read_text())
        assert document["policy_file"] == f"policies/{run.stem}.zip"
        model = SAC.load(tiny_sweep / document["policy_file"], device="cpu")
        assert type(model) is SAC and not hasattr(model, "expert")  # a plain SAC zip
        obs = np.zeros(model.observation_space.shape, dtype=np.float32)
        action, _ = model.predict(obs, deterministic=True)
        assert action.shape == model.action_space.shape
    assert sorted(p.stem for p in (tiny_sweep / "policies").iterdir()) == [r.stem for r in runs]


def test_saved_policy_is_the_trained_one(tiny_sweep: Path) -> None:
    # Two conditions' policies differ (different training data); equal seeds would not.
    a, b = sorted((tiny_sweep / "policies").glob("*.zip"))[:2]
    pa, pb = SAC.load(a, device="cpu").policy, SAC.load(b, device="cpu").policy
    wa = next(pa.actor.parameters()).detach().numpy()
    wb = next(pb.actor.parameters()).detach().numpy()
    assert wa.shape == wb.shape and not np.array_equal(wa, wb)


def test_no_save_policy_records_null_and_writes_no_zip(tmp_path: Path) -> None:
    argv = [*TINY_PENDULUM, "--conditions", "sac", "--no-save-policy", "--out", str(tmp_path)]
    assert main(argv) == 0
    (run,) = (tmp_path / "runs").glob("*.json")
    assert json.loads(run.read_text())["policy_file"] is None
    assert not (tmp_path / "policies").exists()


def test_old_run_files_without_policy_file_still_validate(tiny_sweep: Path) -> None:
    run = next((tiny_sweep / "runs").glob("*.json"))
    document = json.loads(run.read_text())
    del document["policy_file"]
    validate(document, "run")
    document["policy_file"] = "/abs/elsewhere.zip"
    with pytest.raises(jsonschema.ValidationError):
        validate(document, "run")
