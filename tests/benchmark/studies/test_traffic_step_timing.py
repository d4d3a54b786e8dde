"""The traffic step timing of ``hfbench perf``: both placements of the SUMO world measured."""

from hfbench.studies.traffic_step_timing import step_rates


def test_both_placements_give_a_rate_and_leave_no_world_open():
    here, child = step_rates(0.3)
    assert here > 0 and child > 0
    assert step_rates(0.03)[0] > 0  # libsumo is free again: the next env's world is here
