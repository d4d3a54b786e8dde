"""Learning-curve computations behind the figures: pure functions on per-seed arrays.

Nothing here draws or reads files; ``plots.py`` turns these arrays into figures. Shapes are
given per seed as ``(n_episodes_s,)`` (seeds finish different numbers of episodes within one
step budget) and as matrices ``(n_seeds, n_points)`` once aligned.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hfbench.analysis import statistics


def returns_by_episode(
    returns_per_seed: Sequence[Sequence[float] | np.ndarray],
) -> tuple[np.ndarray, np.ndarray]:
    """The returns of the episode indices every seed reached, as a matrix.

    Args:
        returns_per_seed: Per seed, the returns of its episodes in order, shapes
            ``(n_episodes_s,)``; at least one seed.

    Returns:
        ``(episode, matrix)``: the 1-based episode index, shape ``(n_common,)``, and the
        returns, shape ``(n_seeds, n_common)`` with ``n_common = min_s n_episodes_s``.
    """
    if len(returns_per_seed) == 0:
        raise ValueError("need at least one seed")
    n_common = min(len(r) for r in returns_per_seed)
    matrix = np.array([np.asarray(r, dtype=float)[:n_common] for r in returns_per_seed])
    return np.arange(1, n_common + 1), matrix.reshape(len(returns_per_seed), n_common)


def window_end_episode(start_steps: Sequence[int], feedback_steps: int) -> int | None:
    """1-based index of the last episode that started inside the feedback window.

    Args:
        start_steps: Global env step at which each episode started, shape ``(n_episodes,)``.
        feedback_steps: Length of the feedback window [env steps].

    Returns:
        The episode index, or None without a window (``feedback_steps == 0``) or episodes.
    """
    inside = int(np.sum(np.asarray(start_steps) < feedback_steps))
    return inside if feedback_steps > 0 and inside > 0 else None


def end_steps(start_steps: Sequence[int], lengths: Sequence[int]) -> np.ndarray:
    """Global env step at which each episode ended.

    Args:
        start_steps: Start step of each episode [env steps], shape ``(n_episodes,)``.
        lengths: Length of each episode [env steps], same shape.

    Returns:
        ``start_steps + lengths``, shape ``(n_episodes,)``.
    """
    return np.asarray(start_steps, dtype=int) + np.asarray(lengths, dtype=int)


def returns_on_step_grid(
    end_steps_per_seed: Sequence[Sequence[int] | np.ndarray],
    returns_per_seed: Sequence[Sequence[float] | np.ndarray],
    grid: np.ndarray,
) -> np.ndarray:
    """The return of each seed's latest finished episode at each step of a grid.

    Episode counts differ between conditions (a pendulum episode that balances lasts 1000
    steps, one that falls a handful), so this aligns conditions by env steps of the budget.

    Args:
        end_steps_per_seed: Per seed, the env step at which each episode ended, shapes
            ``(n_episodes_s,)``, increasing.
        returns_per_seed: Per seed, the returns of those episodes, same shapes.
        grid: Env steps to evaluate at, shape ``(n_grid,)``.

    Returns:
        Shape ``(n_seeds, n_grid)``; NaN where the seed had not yet finished an episode.
    """
    values = np.full((len(returns_per_seed), grid.size), np.nan)
    for i, (ends, returns) in enumerate(zip(end_steps_per_seed, returns_per_seed, strict=True)):
        if len(ends) == 0:
            continue
        last = np.searchsorted(np.asarray(ends), grid, side="right") - 1  # latest finished
        done = last >= 0
        values[i, done] = np.asarray(returns, dtype=float)[last[done]]
    return values


def aggregate_by_steps(
    end_steps_per_seed: Sequence[Sequence[int] | np.ndarray],
    returns_per_seed: Sequence[Sequence[float] | np.ndarray],
    grid: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and spread over seeds of the return of the latest finished episode, on a step grid.

    Args:
        end_steps_per_seed: Per seed, the env step at which each episode ended, shapes
            ``(n_episodes_s,)``, increasing.
        returns_per_seed: Per seed, the returns of those episodes, same shapes.
        grid: Env steps to evaluate at, shape ``(n_grid,)``.

    Returns:
        ``(mean, std)``, shape ``(n_grid,)`` each, NaN where some seed had not yet finished an
        episode (std with ``ddof=1``; 0 for a single seed).
    """
    values = returns_on_step_grid(end_steps_per_seed, returns_per_seed, grid)
    complete = ~np.isnan(values).any(axis=0)
    mean = np.full(grid.size, np.nan)
    std = np.full(grid.size, np.nan)
    mean[complete] = values[:, complete].mean(axis=0)
    if values.shape[0] > 1:
        std[complete] = values[:, complete].std(axis=0, ddof=1)
    else:
        std[complete] = 0.0
    return mean, std


def iqm_by_steps(
    end_steps_per_seed: Sequence[Sequence[int] | np.ndarray],
    returns_per_seed: Sequence[Sequence[float] | np.ndarray],
    grid: np.ndarray,
    seed: statistics.SeedLike,
    n_resamples: int = 500,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """IQM over seeds of the latest finished episode's return on a step grid, with its 95 %
    stratified bootstrap CI (rliable's sample-efficiency curve for one task).

    Args:
        end_steps_per_seed: Per seed, the env step at which each episode ended, shapes
            ``(n_episodes_s,)``, increasing.
        returns_per_seed: Per seed, the returns of those episodes, same shapes.
        grid: Env steps to evaluate at, shape ``(n_grid,)``.
        seed: Seed (or generator) of the bootstrap.
        n_resamples: Bootstrap resamples.

    Returns:
        ``(iqm, low, high)``, shape ``(n_grid,)`` each, NaN where some seed had not yet
        finished an episode.
    """
    values = returns_on_step_grid(end_steps_per_seed, returns_per_seed, grid)
    return statistics.iqm_curve(values, seed, n_resamples=n_resamples)


def iqm_by_episode(
    returns_per_seed: Sequence[Sequence[float] | np.ndarray],
    seed: statistics.SeedLike,
    n_resamples: int = 500,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """IQM over seeds of the return per episode index (common prefix) with its 95 % CI.

    Args:
        returns_per_seed: Per seed, the returns of its episodes in order, shapes
            ``(n_episodes_s,)``; at least one seed.
        seed: Seed (or generator) of the bootstrap.
        n_resamples: Bootstrap resamples.

    Returns:
        ``(episode, iqm, low, high)``, shape ``(n_common,)`` each.
    """
    episode, matrix = returns_by_episode(returns_per_seed)
    return (episode, *statistics.iqm_curve(matrix, seed, n_resamples=n_resamples))
