"""The highway-env cross-check of the report: findings side by side, directions named."""

from __future__ import annotations

from hfbench.report import markdown
from hfbench.report.cross_check import HEADING, Finding, cross_check_section, direction


def _entry(scenario: str, protocol: str, condition: str, value: float, low: float, high: float):
    return {
        "scenario": scenario,
        "protocol_id": protocol,
        "condition": condition,
        "obs": "truth",
        "improvement_pct": value,
        "train_return": {"improvement_ci_low": low, "improvement_ci_high": high},
    }


def _encoding(scenario: str, protocol: str, channel: str, value: float, low: float, high: float):
    return {
        "scenario": scenario,
        "protocol_id": protocol,
        "channel": channel,
        "difference_pct": value,
        "difference_ci_low": low,
        "difference_ci_high": high,
    }


def test_direction_names_the_sign_and_which_finding_is_shown() -> None:
    up, up_shown = Finding(5.0, -1.0, 11.0), Finding(5.0, 1.0, 9.0)
    down_shown = Finding(-5.0, -9.0, -1.0)
    assert direction(up, up_shown) == "same, highway-env's shown"
    assert direction(up_shown, up) == "same, SUMO's shown"
    assert direction(up_shown, down_shown) == "opposite, both shown"
    assert direction(up, Finding(3.0, -2.0, 8.0)) == "same, neither shown"
    assert direction(up, Finding(None, None, None)) is None
    assert direction(Finding(0.0, -1.0, 1.0), up) is None


def test_the_section_sets_each_highway_finding_beside_each_sumo_protocols() -> None:
    document = {
        "entries": [
            _entry("curvy_loop", "a" * 16, "sac", 0.0, 0.0, 0.0),
            _entry("curvy_loop", "a" * 16, "steer-discrete", 40.0, 10.0, 70.0),
            _entry("hairpin", "b" * 16, "steer-discrete", -10.0, -30.0, 10.0),
            _entry("highway:racetrack", "c" * 16, "steer-discrete", 25.0, 5.0, 45.0),
            _entry("highway:racetrack", "c" * 16, "head-discrete", 25.0, 5.0, 45.0),
            _entry("pendulum", "d" * 16, "oracle-discrete", 500.0, 400.0, 600.0),
        ],
        "encodings": [
            _encoding("curvy_loop", "a" * 16, "steer", -20.0, -40.0, -1.0),
            _encoding("highway:racetrack", "c" * 16, "steer", 15.0, 2.0, 28.0),
        ],
    }
    labels = markdown._labels(markdown._by_protocol(document))
    text = "\n".join(cross_check_section(document, labels))
    assert text.startswith(HEADING)
    rows = [line for line in text.splitlines() if line.startswith("| steer")]
    assert rows == [
        "| steer-discrete over sac | highway:racetrack | +25.0 % [+5.0, +45.0] | curvy_loop "
        "| +40.0 % [+10.0, +70.0] | same, both shown |",
        "| steer: discrete − continuous | highway:racetrack | +15.0 % [+2.0, +28.0] | curvy_loop "
        "| -20.0 % [-40.0, -1.0] | opposite, both shown |",
        "| steer-discrete over sac | highway:racetrack | +25.0 % [+5.0, +45.0] | hairpin "
        "| -10.0 % [-30.0, +10.0] | opposite, highway-env's shown |",
    ]
    assert "head-discrete" not in text and "pendulum" not in text  # no SUMO counterpart
    assert "Of 3 pairs with a direction, 1 point the same way (1 shown on both tracks) and 2 " in (
        text
    )


def test_no_section_without_a_highway_protocol_beside_a_sumo_one() -> None:
    sumo_only = {"entries": [_entry("curvy_loop", "a" * 16, "steer-discrete", 4.0, 1.0, 7.0)]}
    assert cross_check_section(sumo_only, {}) == []
    highway_only = {
        "entries": [_entry("highway:racetrack", "c" * 16, "steer-discrete", 4.0, 1.0, 7.0)]
    }
    assert cross_check_section(highway_only, {}) == []
