"""The truth-scaling comparison on committed run files (real run files, copied)."""

import json
import shutil
from pathlib import Path

import pytest

from hfbench.studies import truth_scaling

RESULTS = Path(__file__).parents[3] / "results"
RUNS = RESULTS / "runs"
PILOT = RESULTS / "truth-scaling"
TRUTH_SAC = [
    "curvy_loop__sac__seed0__eee6b6055623beee.json",
    "curvy_loop__sac__seed1__615e44ef9e536ee3.json",
]


def _sweep(folder: Path, names: list[str]) -> Path:
    (folder / "runs").mkdir(parents=True)
    for name in names:
        shutil.copy(RUNS / name, folder / "runs" / name)
    return folder


def test_committed_pilot_recomputes() -> None:
    result = json.loads((RESULTS / "truth_scaling.json").read_text())
    for car in ("kinematic", "dynamic"):
        fresh = truth_scaling.compare(PILOT / f"{car}-truth", PILOT / f"{car}-truth_scaled")
        assert json.loads(json.dumps(fresh)) == result["studies"][car]


def test_a_folder_of_another_observation_is_refused(tmp_path: Path) -> None:
    a, b = _sweep(tmp_path / "a", TRUTH_SAC), _sweep(tmp_path / "b", TRUTH_SAC)
    with pytest.raises(ValueError, match="not only truth_scaled"):
        truth_scaling.compare(a, b)


def test_train_measures_are_the_run_files(tmp_path: Path) -> None:
    run = json.loads((RUNS / TRUTH_SAC[0]).read_text())
    values = truth_scaling.run_measures(run)
    returns = run["episodes"]["returns"]
    assert values["train_mean_return"] == pytest.approx(sum(returns) / len(returns))
    assert values["train_laps"] == sum(run["episodes"]["successes"])


def test_sweeps_that_differ_beyond_the_observation_are_refused() -> None:
    with pytest.raises(ValueError, match="differ beyond the observation"):
        truth_scaling.compare(PILOT / "kinematic-truth", PILOT / "dynamic-truth_scaled")


def test_main_writes_the_result(tmp_path: Path) -> None:
    a, b = PILOT / "kinematic-truth", PILOT / "kinematic-truth_scaled"
    out = tmp_path / "out.json"
    assert truth_scaling.main([str(out), f"pilot={a},{b}"]) == 0
    assert "sac" in json.loads(out.read_text())["studies"]["pilot"]["conditions"]
