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
    # The careful driver slows below the 10 m/s cruise for the hairpin's bend.
    assert 7.0 < result["mean_speed"] < 10.0
    assert len(result["lap_times"]) == 3 and all(t > 0 for t in result["lap_times"])
    assert result["peak_lateral_accel"] <= result["grip_limit"] == pytest.approx(9.81)
    assert (result["scenario"], result["oracle"], result["channel"]) == ("hairpin", "lqr", "steer")


def test_drive_on_the_kinematic_car_keeps_the_old_numbers(capsys) -> None:
    argv = ["drive", "--scenario", "curvy_loop", "--laps", "1", "--json", "--vehicle", "kinematic"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    # Measured with the code before the friction car (aa43752): the same drive, step for step.
    assert result["steps"] == 1217 and result["mean_speed"] == pytest.approx(10.0)
    assert result["mean_abs_lateral"] == pytest.approx(0.03438611063654706, rel=1e-9)
    assert result["grip_limit"] is None and result["lap_times"] == [121.7]


def test_drive_on_a_wet_road_stays_within_its_grip(capsys) -> None:
    argv = ["drive", "--scenario", "urban_grid", "--laps", "1", "--json", "--friction", "0.6"]
    assert main(argv) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["laps_completed"] == 1 and result["off_road_events"] == 0
    assert result["peak_lateral_accel"] <= 0.6 * 9.81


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
