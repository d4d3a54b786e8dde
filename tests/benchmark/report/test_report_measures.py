"""The report's measures that resolve and its comparisons with their minimum detectable effects,
from hand-made run records (docs/design-notes.md, Measures that resolve)."""

from __future__ import annotations

from hfbench.analysis import leaderboard
from hfbench.report import markdown
from tests.benchmark.analysis.test_measures import _run


def _document() -> dict:
    runs = [
        _run("sac", 0, [10.0, 100.0, 100.0], [100, 300, 600], [False, True, True]),
        _run("sac", 1, [20.0, 30.0, 100.0], [200, 200, 400], [False, False, True]),
        # One seed that never completes a lap after the window (its lap began at step 0).
        _run("steer-discrete", 0, [95.0, 5.0, 40.0], [150, 100, 650], [True, False, False]),
        # Two seeds at the lap cap: saturated.
        _run("steer-continuous", 0, [100.0, 98.0], [400, 400], [True, True]),
        _run("steer-continuous", 1, [99.0, 97.0], [400, 400], [True, True]),
    ]
    return leaderboard.build(runs)


def test_measures_table_counts_the_seeds_that_never_lapped_and_flags_saturation() -> None:
    text = markdown.measures_table(_document())
    rows = {line.split(" | ")[1]: line for line in text.splitlines() if line.startswith("| ")}
    assert "— (1 of 1 never)" in rows["steer-discrete"]
    assert rows["steer-continuous"].endswith("| **yes** |")
    assert rows["sac"].endswith("| no |")
    assert "step-matched episodes start in 200–800 env steps" in text
    assert "Saturated here: curvy_loop steer-continuous." in text


def test_comparisons_state_the_mde_and_give_one_seed_no_interval() -> None:
    text = markdown.comparisons_table(_document())
    rows = {line.split(" | ")[1]: line for line in text.splitlines() if line.startswith("| ")}
    continuous = rows["steer-continuous − sac"].split(" | ")
    assert "[" in continuous[3] and "%" in continuous[4]  # an interval and an MDE
    one_seed = rows["steer-discrete − sac"].split(" | ")
    assert "[" not in one_seed[3] and one_seed[4] == "—"  # one seed: neither
    assert "steer-discrete − steer-continuous" in rows


def test_an_old_leaderboard_without_the_measures_says_so() -> None:
    document = _document()
    for entry in document["entries"]:
        del entry["step_matched_return"]
    assert "without the measures that resolve" in markdown.measures_table(document)
    assert "steer-continuous − sac" not in markdown.comparisons_table(document)
