"""The latent sweep's split by part: every part timed, the shares add up to the wall time,
and the timers leave the classes as they found them."""

from __future__ import annotations

import pytest

from hfbench.scenarios.render.camera import RoadRenderer
from hfbench.studies import sweep_split
from hfbench.training.batched.sac import BatchedSAC


def test_the_timers_are_taken_off_when_the_split_ends() -> None:
    update, render = BatchedSAC.update, RoadRenderer.render
    with sweep_split.phase_timers() as clock:
        assert BatchedSAC.update is not update
    assert (BatchedSAC.update, RoadRenderer.render) == (update, render)
    assert clock.seconds == dict.fromkeys(sweep_split.PHASES, 0.0)


def test_an_outer_part_holds_the_time_of_the_parts_it_calls() -> None:
    clock = sweep_split.PhaseClock()
    inner = clock.timed("env", lambda: None)
    outer = clock.timed("evaluation", lambda: inner())
    outer()
    assert clock.calls["evaluation"] == 1 and clock.calls["env"] == 0


def test_a_small_latent_sweep_splits_into_its_parts() -> None:
    figures = sweep_split.sweep_split(steps=110, eval_episodes=1, precision="fp32")
    for part in ("update", "render", "encode", "env", "act", "evaluation"):
        assert figures[f"sweep_split_{part}_seconds"] > 0, part
    shares = [figures[f"sweep_split_{p}_share"] for p in (*sweep_split.PHASES, "other")]
    assert sum(shares) == pytest.approx(1.0)
    bounds = sweep_split.split_bounds(figures, "fp32", 0.2)
    assert 0 < bounds["sweep_split_update_share_of_matmul_peak"] < 1
    assert 0 < bounds["sweep_split_render_share_of_floor"] < 1
