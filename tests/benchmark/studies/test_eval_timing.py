"""The evaluation timing study on a tiny batch: both ways timed, their evaluations equal."""

from __future__ import annotations

from hfbench.studies import eval_timing


def test_a_tiny_case_times_both_ways_and_finds_them_identical():
    configs = eval_timing.case_configs("pendulum", ("sac",), seeds=2, steps=110, episodes=2)
    figures = eval_timing.measure_case(configs)
    assert figures["runs"] == 2 and figures["identical"] is True
    assert [len(x) for x in figures["eval_lengths"]] == [2, 2]
    assert figures["eval_env_steps"] == sum(map(sum, figures["eval_lengths"]))
    for way in ("per_run", "batched"):
        assert len(figures["rounds_seconds"][way]) == eval_timing.REPEATS
        assert figures["seconds"][way] == min(figures["rounds_seconds"][way]) > 0
    assert figures["speedup"] == figures["seconds"]["per_run"] / figures["seconds"]["batched"]
