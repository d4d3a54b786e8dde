"""When the expert acts: the paper's alternating schedule over a feedback window."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class FeedbackSchedule:
    """Expert acts on env steps t (0-based) with t < ``window`` and t % ``period`` < ``acts``.

    Paper, section 4: for the first 5000 steps the expert acts on even steps, the policy on
    odd ones (``period=2, acts=1``); after the window plain SAC continues. ``acts`` > 1 gives
    the expert a share above one half (``period=3, acts=2``: 2 of every 3 steps).

    Attributes:
        window: Length of the feedback window [env steps], >= 0; 0 = never.
        period: Length of the repeating pattern [env steps], >= 1.
        acts: Steps of each pattern the expert takes (the first ``acts``), 1 <= acts <= period.
    """

    window: int = 5000
    period: int = 2
    acts: int = 1

    def __post_init__(self) -> None:
        if self.window < 0 or self.period < 1 or not 1 <= self.acts <= self.period:
            raise ValueError(
                "need window >= 0, period >= 1 and 1 <= acts <= period, "
                f"got {self.window}, {self.period}, {self.acts}"
            )

    @property
    def share(self) -> float:
        """The expert's share of the window's steps, in (0, 1]."""
        return self.acts / self.period

    def expert_acts(self, step: int) -> bool:
        """Whether the expert acts at env step ``step`` (0-based, counted over the run)."""
        return step < self.window and step % self.period < self.acts

    def expert_steps(self, total_steps: int) -> int:
        """How many of the first ``total_steps`` steps are the expert's."""
        n = max(0, min(total_steps, self.window))
        full, rest = divmod(n, self.period)
        return full * self.acts + min(rest, self.acts)
