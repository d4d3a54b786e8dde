"""When the expert acts: the paper's alternating schedule over a feedback window."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FeedbackSchedule:
    """Expert acts on env steps t (0-based) with t < ``window`` and t % ``period`` == 0.

    Paper, section 4: for the first 5000 steps the expert acts on even steps, the policy on
    odd ones; after the window plain SAC continues.

    Attributes:
        window: Length of the feedback window [env steps], >= 0; 0 = never.
        period: The expert acts every ``period``-th step of the window, >= 1.
    """

    window: int = 5000
    period: int = 2

    def __post_init__(self) -> None:
        if self.window < 0 or self.period < 1:
            raise ValueError(f"need window >= 0 and period >= 1, got {self.window}, {self.period}")

    def expert_acts(self, step: int) -> bool:
        """Whether the expert acts at env step ``step`` (0-based, counted over the run)."""
        return step < self.window and step % self.period == 0

    def expert_steps(self, total_steps: int) -> int:
        """How many of the first ``total_steps`` steps are the expert's."""
        n = min(total_steps, self.window)
        return 0 if n <= 0 else (n - 1) // self.period + 1
