"""``hfbench drive`` in process: the expert alone on a real SUMO road."""

from __future__ import annotations

import json

import pytest

from hfbench.cli.entry import main


def test_drive_hairpin_three_laps_json(capsys) -> None:
    argv = ["drive", "--scenario", "hairpin", "--oracle", "lqr", "--laps", "3", "--json"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["laps_completed"] == 3 and result["laps_requested"] == 3
    assert result["off_road_events"] == 0 and result["collisions"] == 0
    assert 0.0 < result["mean_abs_lateral"] < 0.3
    assert result["mean_speed"] == pytest.approx(10.0, abs=0.2)
    assert (result["scenario"], result["oracle"], result["channel"]) == ("hairpin", "lqr", "steer")


def test_drive_prints_a_summary(capsys) -> None:
    argv = ["drive", "--scenario", "s_bends", "--channel", "head", "--encoding", "discrete"]
    assert main([*argv, "--oracle", "pure_pursuit", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "laps completed        1 of 1" in out
    assert "off-road events       0" in out
    assert "mean |lateral offset|" in out and "mean speed" in out


def test_drive_is_deterministic(capsys) -> None:
    argv = ["drive", "--scenario", "hairpin", "--channel", "head", "--json", "--seed", "5"]
    main(argv)
    first = capsys.readouterr().out
    main(argv)
    assert capsys.readouterr().out == first


def test_unknown_scenario_is_one_line_and_exit_2(capsys) -> None:
    assert main(["drive", "--scenario", "no_such_road"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no_such_road" in err and "curvy_loop" in err


def test_bad_flag_values_exit_2(capsys) -> None:
    for argv in (["--channel", "joystick"], ["--laps", "0"], ["--oracle", "mpc"]):
        with pytest.raises(SystemExit) as exc:
            main(["drive", "--scenario", "hairpin", *argv])
        assert exc.value.code == 2
    assert capsys.readouterr().err.count("\n") == 3
