"""The trainers-under-load figures of ``hfbench perf``: real child processes, short windows."""

import os
import subprocess
import sys

import pytest

from hfbench.studies import load_timing


def test_ideal_load_ratio_is_fair_share_of_cores() -> None:
    assert load_timing.ideal_load_ratio(2) == pytest.approx(2 / 3)
    assert load_timing.ideal_load_ratio(1) == pytest.approx(1 / 2)


def test_sb3_processes_measure_a_positive_rate() -> None:
    assert load_timing._rate("sb3", 0.3, "PASSIVE") > 0


@pytest.mark.parametrize("trainer", ["batched", "batched_one_batch"])
def test_batched_children_measure_a_positive_rate(trainer: str) -> None:
    import torch

    threads = torch.get_num_threads()
    try:
        assert load_timing.CHILDREN[trainer](0.3) > 0
    finally:
        torch.set_num_threads(threads)


def test_package_sets_passive_wait_policy_unless_the_user_chose() -> None:
    code = "import hfbench, os; print(os.environ['OMP_WAIT_POLICY'])"
    env = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "PASSIVE"
    env["OMP_WAIT_POLICY"] = "ACTIVE"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.stdout.strip() == "ACTIVE"


def test_children_start_by_the_modules_own_name() -> None:
    # Under ``python -m`` the parent's __name__ is "__main__": the children need the real one.
    assert load_timing.__name__ == load_timing.MODULE
