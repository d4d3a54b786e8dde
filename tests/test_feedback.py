"""The paper's schedule: the expert on even steps of the first 5000."""

import pytest

from hfbench.feedback import FeedbackSchedule


def test_paper_schedule_alternates_within_window():
    s = FeedbackSchedule()
    assert [s.expert_acts(t) for t in range(6)] == [True, False, True, False, True, False]
    assert s.expert_acts(4998) and not s.expert_acts(4999)
    assert not s.expert_acts(5000) and not s.expert_acts(5002)
    assert s.expert_steps(100_000) == 2500


@pytest.mark.parametrize(("window", "period", "total"), [(10, 3, 100), (7, 2, 5), (0, 1, 9)])
def test_expert_step_count_matches_schedule(window, period, total):
    s = FeedbackSchedule(window, period)
    assert s.expert_steps(total) == sum(s.expert_acts(t) for t in range(total))


def test_rejects_bad_values():
    with pytest.raises(ValueError):
        FeedbackSchedule(window=-1)
    with pytest.raises(ValueError):
        FeedbackSchedule(period=0)
