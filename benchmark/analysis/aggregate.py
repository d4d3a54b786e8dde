"""Aggregates over scenarios, as rliable defines them: per condition, the IQM and the optimality
gap of normalised scores over every run of every driving scenario, with stratified bootstrap
CIs, and performance profiles (the fraction of runs above each score threshold).

Returns of different scenarios have different scales (a longer track pays more per lap), so
each scenario's per-seed scores are normalised first: ``0`` is the lowest per-seed score of any
condition on that scenario (within one protocol), ``1`` the highest. A condition's optimality
gap is then its mean shortfall from the best seed the sweep produced on each scenario. The
normalisation is relative to the sweep: adding a condition can move the others' values.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Hashable, Mapping, Sequence
from typing import Any, TypeVar

import numpy as np
from rliable import metrics

from hfbench.analysis import statistics

NORMALISATION = "min-max per scenario: 0 = lowest per-seed score of the sweep, 1 = highest"
OPTIMALITY_GAMMA = 1.0  # normalised scores at or above this count as optimal (rliable's gamma)

Task = TypeVar("Task", bound=Hashable)


def normalize_task(
    scores_by_condition: Mapping[str, Sequence[float] | np.ndarray],
) -> dict[str, np.ndarray]:
    """Min-max normalise the per-seed scores of every condition on one task.

    Args:
        scores_by_condition: Per condition, per-seed scores, shape ``(n_seeds_c,)``.

    Returns:
        Per condition, ``(x - low) / (high - low)`` with ``low`` and ``high`` the smallest and
        largest score over all conditions, shape ``(n_seeds_c,)``, in ``[0, 1]``; all ones when
        every score is equal.
    """
    arrays = {c: np.asarray(s, dtype=float).ravel() for c, s in scores_by_condition.items()}
    values = np.concatenate(list(arrays.values())) if arrays else np.zeros(0)
    if values.size == 0:
        return arrays
    low, high = float(values.min()), float(values.max())
    if high == low:
        return {c: np.ones_like(a) for c, a in arrays.items()}
    return {c: (a - low) / (high - low) for c, a in arrays.items()}


def score_matrices(
    tasks: Mapping[Task, Mapping[str, Sequence[float] | np.ndarray]],
) -> dict[str, np.ndarray]:
    """Normalised score matrices per condition over the tasks every condition ran on.

    Args:
        tasks: Per task (e.g. ``(scenario, protocol)``), per condition, per-seed scores in
            seed order, shape ``(n_seeds_tc,)``.

    Returns:
        Per condition present on every task, shape ``(n_runs_c, n_tasks)`` in the order of
        ``tasks``, with ``n_runs_c`` the condition's smallest seed count over the tasks (the
        first ``n_runs_c`` seeds of each task; rliable needs a rectangular matrix).
    """
    normalised = [normalize_task(by_condition) for by_condition in tasks.values()]
    if not normalised:
        return {}
    shared = [c for c in normalised[0] if all(c in task for task in normalised)]
    out = {}
    for condition in shared:
        n_runs = min(task[condition].size for task in normalised)
        if n_runs == 0:
            continue
        out[condition] = np.stack([task[condition][:n_runs] for task in normalised], axis=1)
    return out


def iqm_and_gap(scores: np.ndarray) -> np.ndarray:
    """rliable's aggregate IQM and optimality gap of a score matrix.

    Args:
        scores: Normalised scores, shape ``(n_runs, n_tasks)``.

    Returns:
        ``[iqm, optimality_gap]``, shape ``(2,)``.
    """
    iqm = statistics.trimmed_mean_along_first_axis(scores.ravel())
    return np.array([iqm, metrics.aggregate_optimality_gap(scores, OPTIMALITY_GAMMA)])


@dataclasses.dataclass(frozen=True)
class AggregateStats:
    """One condition's aggregate over the driving scenarios of a sweep."""

    condition: str
    """The condition."""
    n_runs: int
    """Runs per scenario in the matrix (the smallest seed count over the scenarios)."""
    n_scenarios: int
    """Scenarios (tasks) in the matrix."""
    iqm: float
    """IQM of the normalised scores over all runs and scenarios, in [0, 1]."""
    iqm_ci_low: float
    """Lower end of the 95 % stratified bootstrap CI of the IQM."""
    iqm_ci_high: float
    """Upper end of the 95 % stratified bootstrap CI of the IQM."""
    optimality_gap: float
    """Mean shortfall of the normalised scores from 1 (``OPTIMALITY_GAMMA``), in [0, 1]."""
    optimality_gap_ci_low: float
    """Lower end of the 95 % stratified bootstrap CI of the optimality gap."""
    optimality_gap_ci_high: float
    """Upper end of the 95 % stratified bootstrap CI of the optimality gap."""

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe dict: Python numbers, non-finite values as None."""
        return statistics.json_safe_fields(self)


def aggregate(
    matrices: Mapping[str, np.ndarray],
    seed: statistics.SeedLike,
    n_resamples: int = 2000,
) -> list[AggregateStats]:
    """IQM and optimality gap per condition with stratified bootstrap CIs (rliable).

    Args:
        matrices: Per condition, normalised scores of shape ``(n_runs, n_tasks)``
            (see :func:`score_matrices`).
        seed: Seed (or generator) of the bootstrap; each condition gets the same seed.
        n_resamples: Bootstrap resamples.

    Returns:
        One :class:`AggregateStats` per condition, in the order of ``matrices``. With one run
        per task the CIs collapse onto the point.
    """
    out = []
    for condition, scores in matrices.items():
        point = iqm_and_gap(scores)
        if scores.shape[0] < 2:
            low, high = point, point
        else:
            _, intervals = statistics.interval_estimates(
                {condition: scores}, iqm_and_gap, seed, n_resamples=n_resamples
            )
            low, high = intervals[condition]
        out.append(
            AggregateStats(
                condition=condition,
                n_runs=int(scores.shape[0]),
                n_scenarios=int(scores.shape[1]),
                iqm=float(point[0]),
                iqm_ci_low=float(low[0]),
                iqm_ci_high=float(high[0]),
                optimality_gap=float(point[1]),
                optimality_gap_ci_low=float(low[1]),
                optimality_gap_ci_high=float(high[1]),
            )
        )
    return out


def performance_profiles(
    matrices: Mapping[str, np.ndarray],
    taus: np.ndarray,
    seed: statistics.SeedLike,
    n_resamples: int = 500,
) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Score distributions (rliable's performance profiles) with 95 % bootstrap CIs.

    Args:
        matrices: Per condition, normalised scores of shape ``(n_runs, n_tasks)``.
        taus: Score thresholds, shape ``(n_tau,)``.
        seed: Seed (or generator) of the bootstrap.
        n_resamples: Bootstrap resamples.

    Returns:
        ``(profiles, cis)``: per condition the fraction of runs with a score above each
        threshold, shape ``(n_tau,)``, and its CI, shape ``(2, n_tau)``.
    """
    from rliable import library as rly  # arch and pandas: seconds to import, so only here

    thresholds = np.asarray(taus, dtype=float)

    def score_distribution(scores: np.ndarray, tau_list: np.ndarray) -> np.ndarray:
        # rliable's ``score_distributions`` (fraction of runs above each tau), vectorised over
        # tau: rliable's own np.vectorize calls np.mean once per tau and resample.
        return (scores.reshape(-1, 1) > np.asarray(tau_list)[None, :]).mean(axis=0)

    with statistics.seeded_global_numpy(seed):
        profiles, cis = rly.create_performance_profile(
            dict(matrices), thresholds, custom_profile_func=score_distribution, reps=n_resamples
        )
    return dict(profiles), {c: np.asarray(v) for c, v in cis.items()}
