"""Measures that resolve, beside the paper's (docs/design-notes.md, Measures that resolve).

The paper's metric, the mean return over all training episodes, counts the expert's work inside
the feedback window and saturates where a completed lap ends the episode. The per-run measures
here do neither: the first lap begun after the window, the mean return of episodes that start
in one env-step range common to every run of a protocol, the area under the return-vs-env-step
curve over a common range, and the evaluation episodes' lap time and lateral offset. Every
function is pure and takes one run's per-episode arrays, shape ``(n_episodes,)``; the
leaderboard computes the common ranges over a protocol's runs and the statistics over seeds.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np

SATURATION_SHARE = 0.1
"""An entry whose mean training return is within this share of the lap cap is saturated."""
AUC_INTERPOLATION = (
    "zero-order hold: at each env step the return of the latest episode finished by then "
    "(the learning curve of the figures), integrated exactly over [low, high) and divided by "
    "high - low"
)
LAP_CAP_SOURCE = "largest return of a completed training lap over the protocol's runs"


def first_lap_after_window(
    start_steps: Sequence[int],
    lengths: Sequence[int],
    successes: Sequence[bool],
    feedback_steps: int,
) -> tuple[int, int] | None:
    """The first completed lap of an episode that began after the feedback window.

    Args:
        start_steps: Global env step at which each episode started, shape ``(n_episodes,)``.
        lengths: Episode lengths [env steps], same shape.
        successes: Whether each episode completed its lap, same shape.
        feedback_steps: Length of the feedback window [env steps] (episodes with
            ``start_step >= feedback_steps`` began after it).

    Returns:
        ``(episode, step)``: the episode's 1-based index counting all episodes, and the env
        step at which it ended (``start + length``, the training steps it took to get there);
        None if no such episode completed a lap.
    """
    for i, (start, success) in enumerate(zip(start_steps, successes, strict=True)):
        if success and start >= feedback_steps:
            return i + 1, int(start) + int(lengths[i])
    return None


def final_step(start_steps: Sequence[int], lengths: Sequence[int]) -> int:
    """Env step at which the run's last finished episode ended (0 without episodes)."""
    if len(start_steps) == 0:
        return 0
    return int(start_steps[-1]) + int(lengths[-1])


def common_range(lows: Iterable[int], highs: Iterable[int]) -> tuple[int, int] | None:
    """The env-step range ``[max(lows), min(highs))`` shared by every run.

    Args:
        lows: Per run, where its part of the range may begin [env steps].
        highs: Per run, where it must end [env steps].

    Returns:
        ``(low, high)``, or None when the runs share no step (``high <= low``) or there are
        no runs.
    """
    low_list, high_list = list(lows), list(highs)
    if not low_list or not high_list:
        return None
    low, high = max(low_list), min(high_list)
    return (int(low), int(high)) if high > low else None


def mean_return_starting_in(
    start_steps: Sequence[int], returns: Sequence[float], low: int, high: int
) -> float | None:
    """Mean return of the episodes that started in ``[low, high)`` [env steps].

    Args:
        start_steps: Start step of each episode [env steps], shape ``(n_episodes,)``.
        returns: Each episode's return, same shape.
        low: First step of the range.
        high: First step after the range.

    Returns:
        The mean return, or None without such an episode.
    """
    starts = np.asarray(start_steps, dtype=np.int64)
    inside = (starts >= low) & (starts < high)
    if not inside.any():
        return None
    return float(np.asarray(returns, dtype=float)[inside].mean())


def normalised_auc(
    end_steps: Sequence[int], returns: Sequence[float], low: int, high: int
) -> float | None:
    """Area under the return-vs-env-step curve over ``[low, high)``, divided by its length.

    The curve is the one of the figures: at env step ``t`` the return of the latest episode
    that had ended by ``t`` (a step function, changing at each episode's end). The result
    reads as a mean return, each env step of the range weighing the same.

    Args:
        end_steps: Env step at which each episode ended, shape ``(n_episodes,)``, increasing.
        returns: Each episode's return, same shape.
        low: First step of the range; some episode must have ended by then.
        high: First step after the range, ``> low``.

    Returns:
        The normalised area [return], or None when no episode had ended by ``low``.
    """
    ends = np.asarray(end_steps, dtype=np.int64)
    values = np.asarray(returns, dtype=float)
    if high <= low or ends.size == 0 or ends[0] > low:
        return None
    inside = ends[(ends > low) & (ends < high)]
    edges = np.concatenate(([low], inside, [high]))
    latest = np.searchsorted(ends, edges[:-1], side="right") - 1  # episode in force per piece
    area = float(np.sum(values[latest] * np.diff(edges)))
    return area / (high - low)


def eval_lap_time(
    lengths: Sequence[int] | None, successes: Sequence[bool] | None, dt: float
) -> float | None:
    """Mean lap time of the evaluation episodes that completed their lap [s].

    Args:
        lengths: Evaluation episode lengths [env steps], or None (a run file without them).
        successes: Whether each completed its lap, same shape, or None.
        dt: Control period [s per env step].

    Returns:
        ``dt`` times the mean length of the successful episodes, or None without one.
    """
    if lengths is None or successes is None:
        return None
    laps = [n for n, ok in zip(lengths, successes, strict=True) if ok]
    return float(np.mean(laps)) * dt if laps else None


def mean_or_none(values: Sequence[float] | None) -> float | None:
    """Mean of the values, or None for None or no values (e.g. eval |lateral| [m])."""
    if values is None or len(values) == 0:
        return None
    return float(np.mean(np.asarray(values, dtype=float)))


def lap_cap(returns: Iterable[float], successes: Iterable[bool]) -> float | None:
    """The return of a completed lap: the largest over the episodes that completed one.

    Args:
        returns: Episode returns (of every run of a protocol, concatenated).
        successes: Whether each completed its lap, same length.

    Returns:
        The lap cap [return], or None without a completed lap.
    """
    laps = [r for r, ok in zip(returns, successes, strict=True) if ok]
    return float(max(laps)) if laps else None


def is_saturated(mean: float | None, cap: float | None) -> bool | None:
    """Whether a mean return is within ``SATURATION_SHARE`` of the lap cap.

    Returns:
        ``mean >= (1 - SATURATION_SHARE) · cap``, or None without a mean or a positive cap.
    """
    if mean is None or cap is None or cap <= 0:
        return None
    return bool(mean >= (1.0 - SATURATION_SHARE) * cap)
