"""A simulated-human level's runs on the leaderboard: compared with the sac runs they share
all but the channel's constants with, and named by their level."""

from __future__ import annotations

import dataclasses

from hfbench.analysis import leaderboard
from hfbench.oracles.human_model.levels import load_level
from hfbench.records.run_files import validate
from hfbench.records.run_record import RunRecord
from tests.benchmark.analysis.test_measures import _run as driving_run


def _run(condition: str, seed: int, mean: float, params: tuple = ()) -> RunRecord:
    """A driving run of three 100-step episodes returning ``mean + seed`` each."""
    returns = [mean + seed] * 3
    return driving_run(condition, seed, returns, [100] * 3, [False] * 3, channel_params=params)


def test_a_level_borrows_the_sac_of_its_protocol_and_is_named() -> None:
    typical = load_level("typical").params("steer")
    assert typical  # the level sets constants, so its runs have a protocol of their own
    runs = [_run("sac", s, 10.0) for s in (0, 1)]
    runs += [_run("steer-discrete", s, 20.0) for s in (0, 1)]
    runs += [_run("steer-discrete", s, 15.0, typical) for s in (0, 1)]
    document = leaderboard.build(runs)
    validate(document, "leaderboard")
    sac = next(e for e in document["entries"] if e["condition"] == "sac")
    levels = {e["human_level"]: e for e in document["entries"] if e["condition"] != "sac"}
    assert set(levels) == {"expert", "typical"}
    assert sac["human_level"] is None and sac["vehicle"] == "dynamic"
    assert levels["typical"]["protocol_id"] != sac["protocol_id"]
    for entry in levels.values():
        assert entry["baseline_protocol_id"] == sac["protocol_id"]
    # (15.5 - 10.5) / 10.5 and (20.5 - 10.5) / 10.5
    assert abs(levels["typical"]["improvement_pct"] - 100 * 5 / 10.5) < 1e-9
    assert abs(levels["expert"]["improvement_pct"] - 100 * 10 / 10.5) < 1e-9


def test_a_profile_that_is_no_shipped_level_is_custom() -> None:
    runs = [_run("sac", 0, 10.0), _run("steer-discrete", 0, 20.0, (("delay", 0.5),))]
    entry = next(e for e in leaderboard.build(runs)["entries"] if e["condition"] != "sac")
    assert entry["human_level"] == "custom"
    assert entry["baseline_protocol_id"] is not None


def test_without_sac_there_is_no_baseline() -> None:
    entry = leaderboard.build([_run("steer-discrete", 0, 20.0)])["entries"][0]
    assert entry["baseline_protocol_id"] is None and entry["improvement_pct"] is None


def test_a_pendulum_oracle_at_a_shipped_level_is_named_by_it() -> None:
    # The pendulum's oracle conditions take their constants from the levels' "pendulum" table.
    config = _run("sac", 0, 10.0).config
    typical = load_level("typical").params("pendulum")
    for condition in ("oracle-discrete", "oracle-continuous"):
        run = dataclasses.replace(
            config, scenario="pendulum", condition=condition, channel_params=typical
        )
        assert leaderboard.human_level(run) == "typical"
        assert leaderboard.human_level(dataclasses.replace(run, channel_params=())) == "expert"
