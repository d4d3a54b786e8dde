"""The measures that resolve, on hand-computed inputs (docs/design-notes.md, Measures that
resolve): each measure alone, then through the leaderboard (ranges per protocol, one-seed
entries without an interval, old run files without the evaluation fields, saturation)."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from hfbench.analysis import leaderboard, measures
from hfbench.protocol.config import RunConfig
from hfbench.records.run_files import validate
from hfbench.records.run_record import EpisodeLog, RunRecord, RunSummary
from hfbench.scenarios.vehicle.kinematic_bicycle import DT

# Five episodes of one run; the window is 200 env steps.
STARTS = [0, 100, 250, 400, 600]
LENGTHS = [100, 150, 150, 200, 300]
SUCCESSES = [True, False, True, False, True]
RETURNS = [50.0, 10.0, 80.0, 20.0, 90.0]


# --- each measure alone ---------------------------------------------------------------


def test_first_lap_after_window_skips_laps_begun_inside_it() -> None:
    # Episode 1 completes a lap but began at step 0 < 200; episode 3 began at 250.
    assert measures.first_lap_after_window(STARTS, LENGTHS, SUCCESSES, 200) == (3, 400)
    assert measures.first_lap_after_window(STARTS, LENGTHS, SUCCESSES, 0) == (1, 100)
    assert measures.first_lap_after_window(STARTS, LENGTHS, SUCCESSES, 250) == (3, 400)
    assert measures.first_lap_after_window(STARTS, LENGTHS, SUCCESSES, 251) == (5, 900)
    assert measures.first_lap_after_window(STARTS, LENGTHS, [False] * 5, 0) is None


def test_final_step_and_common_range() -> None:
    assert measures.final_step(STARTS, LENGTHS) == 900
    assert measures.final_step([], []) == 0
    assert measures.common_range([200, 200, 200], [900, 640, 1000]) == (200, 640)
    assert measures.common_range([200, 300], [900, 300]) is None  # no shared step
    assert measures.common_range([], []) is None


def test_mean_return_of_episodes_starting_in_a_range() -> None:
    # Starts in [200, 600): 250 and 400 -> (80 + 20) / 2; the range's end is open, so the
    # episode starting at 600 counts for [200, 601): (80 + 20 + 90) / 3.
    assert measures.mean_return_starting_in(STARTS, RETURNS, 200, 600) == 50.0
    assert measures.mean_return_starting_in(STARTS, RETURNS, 200, 601) == pytest.approx(190 / 3)
    assert measures.mean_return_starting_in(STARTS, RETURNS, 250, 251) == 80.0
    assert measures.mean_return_starting_in(STARTS, RETURNS, 650, 900) is None


def test_normalised_auc_integrates_the_latest_finished_episodes_return() -> None:
    ends = [100, 300, 600]
    returns = [10.0, 20.0, 40.0]
    # [150, 300): 10 for 150 steps; [300, 500): 20 for 200 steps.
    assert measures.normalised_auc(ends, returns, 150, 500) == pytest.approx(5500 / 350)
    # [100, 700): 10 for 200, 20 for 300, 40 for 100 steps.
    assert measures.normalised_auc(ends, returns, 100, 700) == pytest.approx(12000 / 600)
    # A constant curve reads as its value.
    assert measures.normalised_auc([10, 20], [7.0, 7.0], 10, 90) == 7.0
    # Before the first episode ends there is no curve.
    assert measures.normalised_auc(ends, returns, 99, 500) is None


def test_eval_lap_time_of_successful_episodes() -> None:
    # Laps of 400 and 380 steps at dt = 0.1 s: 39 s; the crash (120 steps) is not a lap.
    assert measures.eval_lap_time([400, 120, 380], [True, False, True], 0.1) == pytest.approx(39)
    assert measures.eval_lap_time([120], [False], 0.1) is None
    assert measures.eval_lap_time(None, None, 0.1) is None  # a run file without the fields


def test_mean_or_none() -> None:
    assert measures.mean_or_none([0.25, 0.75]) == 0.5
    assert measures.mean_or_none([]) is None
    assert measures.mean_or_none(None) is None


def test_lap_cap_and_saturation() -> None:
    assert measures.lap_cap(RETURNS, SUCCESSES) == 90.0
    assert measures.lap_cap(RETURNS, [False] * 5) is None
    # Within 10 % of the cap: 900 of 1000 is saturated, 899 is not.
    assert measures.is_saturated(900.0, 1000.0) is True
    assert measures.is_saturated(899.0, 1000.0) is False
    assert measures.is_saturated(None, 1000.0) is None
    assert measures.is_saturated(500.0, None) is None


# --- through the leaderboard ----------------------------------------------------------


def _run(
    condition: str,
    seed: int,
    returns: list[float],
    lengths: list[int],
    successes: list[bool],
    evaluation: tuple[list[int], list[bool], list[float]] | None = None,
    channel_params: tuple[tuple[str, float], ...] = (),
) -> RunRecord:
    """A driving run record with these training episodes (back to back from step 0)."""
    config = RunConfig(
        scenario="curvy_loop",
        condition=condition,
        seed=seed,
        steps=2000,
        feedback_steps=200,
        channel_params=channel_params,
    )
    starts = [sum(lengths[:i]) for i in range(len(lengths))]
    log = EpisodeLog(
        returns=returns,
        lengths=lengths,
        start_steps=starts,
        expert_steps=[0] * len(returns),
        successes=successes,
    )
    versions = dict.fromkeys(("hfbench", "stable-baselines3", "torch", "gymnasium", "mujoco"), "0")
    record = RunRecord(
        run_id=config.run_id(),
        protocol_id=config.protocol_id(),
        scenario=config.scenario,
        condition=condition,
        seed=seed,
        config=config,
        versions=versions,
        machine={"cpu": "test", "cores": 1, "python": "3.11"},
        git_commit=None,
        episodes=log,
        summary=RunSummary(
            train_mean_return=sum(returns) / len(returns),
            post_window_mean_return=None,
            episodes=len(returns),
            eval_mean_return=None,
            expert_steps=0,
            policy_steps=sum(lengths),
            expert_policy_gap=None,
        ),
        eval_returns=[],
        wall_seconds=1.0,
        steps_per_second=None,
    )
    if evaluation is not None:
        lens, oks, lateral = evaluation
        record = replace(
            record, eval_lengths=lens, eval_successes=oks, eval_mean_abs_lateral=lateral
        )
    return RunRecord.from_dict(record.to_dict())  # through the schema, as a run file


@pytest.fixture(scope="module")
def board() -> dict:
    """Two sac seeds, one steer-discrete seed (a one-seed entry); window 200 steps."""
    runs = [
        # sac seed 0: final step 1000; laps in episodes 2 (start 100) and 3 (start 400).
        _run(
            "sac",
            0,
            [10.0, 100.0, 100.0],
            [100, 300, 600],
            [False, True, True],
            ([400, 380], [True, True], [0.5, 0.3]),
        ),
        # sac seed 1: final step 800 (the smallest: the common range is [200, 800)).
        _run(
            "sac",
            1,
            [20.0, 30.0, 100.0],
            [200, 200, 400],
            [False, False, True],
            ([400, 100], [True, False], [0.2, 0.6]),
        ),
        # steer-discrete seed 0, an old run file without the evaluation fields; its first
        # lap (episode 1) began inside the window, its next lap is episode 3.
        _run(
            "steer-discrete",
            0,
            [95.0, 5.0, 98.0, 40.0],
            [150, 100, 400, 250],
            [True, False, True, False],
        ),
    ]
    document = leaderboard.build(runs)
    validate(document, "leaderboard")
    return {e["condition"]: e for e in document["entries"]} | {"document": document}


def test_first_lap_after_window_in_episodes_and_steps(board: dict) -> None:
    sac, discrete = (
        board["sac"]["first_lap_after_window"],
        board["steer-discrete"]["first_lap_after_window"],
    )
    # sac has no expert, so no window: its first laps are episode 2 (ends 400) and 3 (800).
    assert sac["per_seed_episode"] == [2, 3] and sac["per_seed_step"] == [400, 800]
    assert sac["median_episode"] == 2.5 and sac["median_step"] == 600.0 and sac["never"] == 0
    # steer-discrete: episode 1 began at 0 < 200; episode 3 began at 250 and ended at 650.
    assert discrete["per_seed_episode"] == [3] and discrete["per_seed_step"] == [650]


def test_step_matched_return_over_the_protocols_common_range(board: dict) -> None:
    matched = board["sac"]["step_matched_return"]
    assert matched["range"] == {"low": 200, "high": 800}
    # seed 0 starts in [200, 800): 400 -> 100; seed 1: 200, 400 -> (30 + 100) / 2.
    assert matched["per_seed"] == [100.0, 65.0]
    assert matched["mean"] == 82.5
    discrete = board["steer-discrete"]["step_matched_return"]
    assert discrete["range"] == {"low": 200, "high": 800}
    # Its episodes start at 0, 150, 250, 650: those at 250 (98) and 650 (40) are in range.
    assert discrete["per_seed"] == [69.0]
    assert discrete["difference"] == pytest.approx(69.0 - 82.5)
    assert discrete["ci_low"] is None and discrete["mde"] is None  # one seed


def test_auc_over_the_common_range(board: dict) -> None:
    auc = board["sac"]["auc_return"]
    # First episodes end at 100, 200, 150: the range is [200, 800).
    assert auc["range"] == {"low": 200, "high": 800}
    # seed 0: ends 100, 400, 1000 -> 10 on [200, 400), 100 on [400, 800): (2000 + 40000) / 600.
    # seed 1: ends 200, 400, 800 -> 20 on [200, 400), 30 on [400, 800): (4000 + 12000) / 600.
    assert auc["per_seed"] == pytest.approx([42000 / 600, 16000 / 600])


def test_eval_figures_and_old_run_files(board: dict) -> None:
    sac = board["sac"]
    # seed 0: laps of 400 and 380 steps; seed 1: one lap of 400 steps.
    assert sac["eval_lap_time"]["per_seed"] == pytest.approx([390 * DT, 400 * DT])
    assert sac["eval_abs_lateral"]["per_seed"] == pytest.approx([0.4, 0.4])
    assert sac["eval_success_rate"]["per_seed"] == [1.0, 0.5]
    old = board["steer-discrete"]
    assert old["eval_lap_time"]["per_seed"] == [None] and old["eval_lap_time"]["mean"] is None
    assert old["eval_abs_lateral"]["mean"] is None


def test_a_one_seed_entry_has_no_interval(board: dict) -> None:
    entry = board["steer-discrete"]
    t = entry["train_return"]
    for key in ("iqm_ci_low", "mean_ci_low", "improvement_ci_low", "difference_ci_low", "mde"):
        assert t[key] is None, key
    assert entry["step_matched_return"]["ci_low"] is None
    cells = leaderboard.rows(board["document"]) + leaderboard.measure_rows(board["document"])
    mean = f"{t['mean']:.1f}"
    assert not any(f"{mean} [{mean}, {mean}]" in cell for row in cells for cell in row)
    row = next(r for r in leaderboard.rows(board["document"]) if r[1] == "steer-discrete")
    assert row[leaderboard.COLUMNS.index("IQM [95% CI]")] == mean


def test_saturation_flag_against_the_lap_cap(board: dict) -> None:
    # The lap cap is the largest return of a completed lap over the protocol: 100.
    assert board["sac"]["lap_cap"] == 100.0
    # steer-discrete's mean 59.5 is far below 90; sac's (46.7 and 50) too.
    assert board["steer-discrete"]["saturated"] is False
    runs = [
        _run("sac", 0, [100.0, 95.0], [400, 400], [True, True]),
        _run("sac", 1, [100.0, 60.0], [400, 400], [True, False]),
    ]
    entries = leaderboard.build(runs)["entries"]
    assert entries[0]["lap_cap"] == 100.0
    assert entries[0]["saturated"] is False  # mean over seeds (97.5 + 80) / 2 = 88.75 < 90
    saturated = leaderboard.build([runs[0]])["entries"][0]
    assert saturated["saturated"] is True  # 97.5 >= 90
    row = leaderboard.rows(leaderboard.build([runs[0]]))[0]
    assert row[leaderboard.COLUMNS.index("saturated")] == "yes"


def test_the_document_is_json(board: dict) -> None:
    text = json.dumps(board["document"], allow_nan=False)
    assert json.loads(text) == board["document"]
