"""The paper's schedule: the expert on even steps of the first 5000."""

import pytest

from hfbench.protocol.feedback import FeedbackSchedule


def test_paper_schedule_alternates_within_window():
    s = FeedbackSchedule()
    assert [s.expert_acts(t) for t in range(6)] == [True, False, True, False, True, False]
    assert s.expert_acts(4998) and not s.expert_acts(4999)
    assert not s.expert_acts(5000) and not s.expert_acts(5002)
    assert s.expert_steps(100_000) == 2500


@pytest.mark.parametrize(
    ("window", "period", "acts", "total"),
    [(10, 3, 1, 100), (7, 2, 1, 5), (0, 1, 1, 9), (10, 3, 2, 100), (11, 3, 2, 8), (9, 4, 4, 20)],
)
def test_expert_step_count_matches_schedule(window, period, acts, total):
    s = FeedbackSchedule(window, period, acts)
    assert s.expert_steps(total) == sum(s.expert_acts(t) for t in range(total))


def test_two_of_three_steps():
    s = FeedbackSchedule(window=6, period=3, acts=2)
    assert [s.expert_acts(t) for t in range(8)] == [True, True, False] * 2 + [False, False]
    assert s.share == pytest.approx(2 / 3)


def test_rejects_bad_values():
    with pytest.raises(ValueError):
        FeedbackSchedule(window=-1)
    with pytest.raises(ValueError):
        FeedbackSchedule(period=0)
    with pytest.raises(ValueError):
        FeedbackSchedule(period=2, acts=3)
