"""The factorial's decision rule on real run files: the kinematic car's published latent
sweep, the prior the design notes size the study from."""

from __future__ import annotations

import dataclasses
import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from hfbench.records.run_record import load_records
from hfbench.scenarios.common.errors import UserError
from hfbench.studies.factorial_plan import chunk_seconds, main, plan, pooled_cv

RESULTS = Path(__file__).resolve().parents[3] / "results"


@pytest.fixture(scope="module")
def kinematic_latent() -> list:
    runs = [r for r in load_records([RESULTS]) if r.scenario == "curvy_loop"]
    return [r for r in runs if r.config.obs == "latent" and r.config.vehicle == "kinematic"]


def test_pooled_cv_by_hand():
    d, c = [1.0, 3.0], [4.0, 6.0, 8.0]
    expected = math.sqrt((np.var(d, ddof=1) + np.var(c, ddof=1)) / 2) / 6.0
    assert pooled_cv(d, c) == pytest.approx(expected)
    with pytest.raises(UserError, match="two seeds"):
        pooled_cv([1.0], c)


def test_the_prior_gives_the_design_notes_seeds(kinematic_latent):
    result = plan(kinematic_latent, chunk_seeds=10)
    assert result["pilot_seeds"] == dict.fromkeys(result["pilot_seeds"], 10)
    assert round(result["channels"]["steer"]["pooled_cv"], 3) == 0.105
    assert round(result["channels"]["head"]["pooled_cv"], 3) == 0.078
    assert result["channels"]["steer"]["seeds_for_target"] == 9
    assert result["channels"]["head"]["seeds_for_target"] == 6
    assert result["seeds"] == 10  # at least MIN_SEEDS
    assert result["design_hours"]["expert arm to n seeds"] == 0.0
    assert not result["sac_saturated"] and result["budget_hours"] == 8.0
    assert result["decision"] == "latent factorial: expert, typical and novice"


def test_a_small_budget_moves_the_factorial_to_truth(kinematic_latent):
    result = plan(kinematic_latent, chunk_seeds=10, budget_hours=2.0)
    assert result["decision"].startswith("the factorial in truth_scaled")
    middle = plan(kinematic_latent, chunk_seeds=10, budget_hours=4.0)
    assert middle["decision"] == "latent factorial: expert and typical"


def test_a_chunk_holds_the_machine_for_its_slowest_run(kinematic_latent):
    # A run's wall_seconds is its own; its batch, and the chunk's other batches beside it,
    # train on until the chunk's slowest run ends: the mean would undercount.
    chunks = chunk_seconds(kinematic_latent, 2)
    assert sorted(chunks) == [0, 1, 2, 3, 4]
    for j, seconds in chunks.items():
        assert seconds == max(r.wall_seconds for r in kinematic_latent if r.seed // 2 == j)
    whole = plan(kinematic_latent, chunk_seeds=10)
    assert whole["machine_seconds"] == max(r.wall_seconds for r in kinematic_latent)
    quickest = min(kinematic_latent, key=lambda r: r.wall_seconds)
    slowed = [
        dataclasses.replace(r, wall_seconds=2 * whole["machine_seconds"]) if r is quickest else r
        for r in kinematic_latent
    ]
    assert plan(slowed, chunk_seeds=10)["machine_seconds"] == 2 * whole["machine_seconds"]
    with pytest.raises(UserError, match="at least 1"):
        chunk_seconds(kinematic_latent, 0)


def test_a_saturated_sac_halves_the_budget(kinematic_latent):
    capped = []
    for run in kinematic_latent:
        if run.condition == "sac":  # sac's metric raised to the lap cap's level
            summary = dataclasses.replace(run.summary, train_mean_return=1350.0)
            run = dataclasses.replace(run, summary=summary)
        capped.append(run)
    result = plan(capped, chunk_seeds=10)
    assert result["sac_saturated"] and result["budget_hours"] == 4.0


def test_a_folder_of_two_protocols_or_missing_conditions_exits_2(tmp_path, capsys):
    (tmp_path / "runs").mkdir()
    for path in sorted((RESULTS / "runs").glob("hairpin__*seed0__*.json")):
        shutil.copy(path, tmp_path / "runs")
    for path in sorted((RESULTS / "runs").glob("pendulum__sac__seed0__*.json"))[:1]:
        shutil.copy(path, tmp_path / "runs")
    assert main([str(tmp_path)]) == 2
    assert "groups; give it one" in capsys.readouterr().err
    for path in (tmp_path / "runs").glob("pendulum__*"):
        path.unlink()
    assert main([str(tmp_path)]) == 2  # one seed each
    assert "two seeds" in capsys.readouterr().err
    out = tmp_path / "plan.json"
    for seed in (1, 2):
        for path in sorted((RESULTS / "runs").glob(f"hairpin__*seed{seed}__*.json")):
            shutil.copy(path, tmp_path / "runs")
    assert main([str(tmp_path), str(out), "--chunk-seeds", "3"]) == 0
    assert json.loads(out.read_text())["pilot_seeds"]["sac"] == 3


def test_a_protocol_is_picked_out_of_a_published_folder(kinematic_latent, tmp_path, capsys):
    protocol = kinematic_latent[0].protocol_id
    out = tmp_path / "plan.json"
    assert main([str(RESULTS), str(out), "--chunk-seeds", "10", "--protocol", protocol]) == 0
    assert json.loads(out.read_text())["protocol_id"] == protocol
    assert main([str(RESULTS), str(out), "--protocol", "0000000000000000"]) == 2
    assert "no run of protocol" in capsys.readouterr().err
    assert main([str(RESULTS)]) == 2
    assert "--protocol" in capsys.readouterr().err
