"""Curve computations and cross-scenario aggregates on hand-made matrices."""

from __future__ import annotations

import numpy as np
import pytest
from rliable import metrics
from scipy import stats

from hfbench.analysis import aggregate, statistics
from hfbench.analysis.curves import iqm_by_episode, iqm_by_steps, returns_on_step_grid


def test_returns_on_step_grid_holds_the_latest_finished_episode():
    grid = np.array([0, 10, 20, 30])
    values = returns_on_step_grid([[10, 30], [20]], [[1.0, 3.0], [5.0]], grid)
    np.testing.assert_array_equal(values, [[np.nan, 1, 1, 3], [np.nan, np.nan, 5, 5]])


def test_iqm_by_steps_is_nan_until_every_seed_finished_and_brackets_the_iqm():
    grid = np.array([0, 10, 20])
    ends = [[10, 20], [10, 20], [10, 20], [20]]
    returns = [[1.0, 4.0], [2.0, 4.0], [3.0, 4.0], [8.0]]
    iqm, low, high = iqm_by_steps(ends, returns, grid, seed=0, n_resamples=200)
    assert np.isnan(iqm[:2]).all() and np.isnan(low[:2]).all()
    # At step 20 every seed holds 4, 4, 4, 8: the IQM drops one value at each end -> 4.
    assert iqm[2] == pytest.approx(4.0)
    assert low[2] <= iqm[2] <= high[2]


def test_iqm_by_episode_of_one_seed_collapses_the_band():
    episode, iqm, low, high = iqm_by_episode([[5.0, 7.0, 9.0]], seed=0)
    np.testing.assert_array_equal(episode, [1, 2, 3])
    np.testing.assert_array_equal(iqm, [5.0, 7.0, 9.0])
    np.testing.assert_array_equal(low, iqm)
    np.testing.assert_array_equal(high, iqm)


def test_iqm_curve_is_reproducible_and_leaves_global_numpy_alone():
    matrix = np.array([[0.0, 1.0], [2.0, 5.0], [4.0, 2.0], [9.0, 3.0]])  # (n_seeds, n_points)
    np.random.seed(123)
    expected_next = np.random.random()
    np.random.seed(123)
    first = statistics.iqm_curve(matrix, seed=7, n_resamples=200)
    assert np.random.random() == expected_next  # the caller's global stream is untouched
    second = statistics.iqm_curve(matrix, seed=7, n_resamples=200)
    for a, b in zip(first, second, strict=True):
        np.testing.assert_array_equal(a, b)
    # IQM of 4 values drops one at each end: column 0 -> mean(2, 4) = 3; column 1 -> 2.5.
    np.testing.assert_allclose(first[0], [3.0, 2.5])
    assert (first[1] <= first[0]).all() and (first[0] <= first[2]).all()


def test_fast_trimmed_mean_equals_rliable_and_scipy():
    rng = np.random.default_rng(0)
    for n in range(1, 12):
        x = rng.normal(size=(n, 3))
        np.testing.assert_allclose(
            statistics.trimmed_mean_along_first_axis(x), stats.trim_mean(x, 0.25, axis=0)
        )
        flat = x[:, 0]
        assert statistics.trimmed_mean_along_first_axis(flat) == pytest.approx(
            metrics.aggregate_iqm(flat)
        )


def test_normalize_task_maps_the_sweep_range_to_unit_interval():
    out = aggregate.normalize_task({"sac": [10.0, 20.0], "steer": [30.0, 50.0]})
    np.testing.assert_allclose(out["sac"], [0.0, 0.25])
    np.testing.assert_allclose(out["steer"], [0.5, 1.0])
    np.testing.assert_array_equal(aggregate.normalize_task({"a": [3.0, 3.0]})["a"], [1.0, 1.0])


def test_score_matrices_keep_shared_conditions_and_the_common_seed_count():
    tasks = {
        ("loop", "p1"): {"sac": [0.0, 10.0, 5.0], "steer": [10.0, 10.0], "head": [2.0]},
        ("hairpin", "p2"): {"sac": [0.0, 4.0], "steer": [4.0, 2.0]},
    }
    matrices = aggregate.score_matrices(tasks)
    assert list(matrices) == ["sac", "steer"]  # head ran on one scenario only
    # sac has 3 seeds on loop, 2 on hairpin -> 2 runs; columns in task order.
    np.testing.assert_allclose(matrices["sac"], [[0.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(matrices["steer"], [[1.0, 1.0], [1.0, 0.5]])


def test_aggregate_hand_computed_iqm_and_optimality_gap():
    scores = np.array([[0.0, 1.0], [0.5, 1.0], [1.0, 0.5], [0.25, 0.75]])  # (4 runs, 2 tasks)
    (stats_,) = aggregate.aggregate({"steer": scores}, seed=0, n_resamples=200)
    # 8 values sorted: 0, .25, .5, .5, .75, 1, 1, 1 -> IQM drops two each end: mean(.5 .5 .75 1)
    assert stats_.iqm == pytest.approx(0.6875)
    assert stats_.optimality_gap == pytest.approx(1.0 - scores.mean())
    assert stats_.iqm_ci_low <= stats_.iqm <= stats_.iqm_ci_high
    assert stats_.optimality_gap_ci_low <= stats_.optimality_gap <= stats_.optimality_gap_ci_high
    assert (stats_.n_runs, stats_.n_scenarios) == (4, 2)
    again = aggregate.aggregate({"steer": scores}, seed=0, n_resamples=200)
    assert again[0] == stats_


def test_performance_profiles_count_runs_above_each_threshold():
    scores = np.array([[0.0, 1.0], [0.5, 0.2]])  # values 0, 1, .5, .2
    taus = np.array([0.0, 0.3, 0.9, 1.0])
    profiles, cis = aggregate.performance_profiles({"a": scores}, taus, seed=0, n_resamples=100)
    np.testing.assert_allclose(profiles["a"], [0.75, 0.5, 0.25, 0.0])
    assert cis["a"].shape == (2, 4)
    assert (cis["a"][0] <= profiles["a"]).all() and (profiles["a"] <= cis["a"][1]).all()
