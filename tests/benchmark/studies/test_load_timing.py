"""The trainers-under-load figures of ``hfbench perf``: real child processes, short windows."""

import os
import subprocess
import sys
import time

import pytest

from hfbench.studies import load_timing
from hfbench.studies.rate_window import items_per_second_between


def test_ideal_load_ratio_is_fair_share_of_cores() -> None:
    assert load_timing.ideal_load_ratio(2) == pytest.approx(2 / 3)
    assert load_timing.ideal_load_ratio(1) == pytest.approx(1 / 2)


def test_sb3_processes_measure_a_positive_rate_in_every_window() -> None:
    processes = load_timing.TrainerProcesses("sb3", "PASSIVE")
    try:
        assert len(processes.children) == (os.cpu_count() or 1)
        assert processes.rate(0.3) > 0 and processes.rate(0.3) > 0  # kept across windows
    finally:
        processes.close()
    assert all(child.returncode == 0 for child in processes.children)


@pytest.mark.parametrize("trainer", ["batched", "batched_one_batch"])
def test_batched_work_does_agent_updates(trainer: str) -> None:
    import torch

    threads = torch.get_num_threads()
    try:
        assert load_timing.WORK[trainer]()() > 0
    finally:
        torch.set_num_threads(threads)


def test_a_shared_window_counts_no_call_before_its_start() -> None:
    ends: list[float] = []

    def step() -> int:
        time.sleep(0.01)
        ends.append(time.monotonic())
        return 1

    start = time.monotonic() + 0.1
    rate = items_per_second_between(step, start, 0.2)
    counted = [t for t in ends if t >= start]
    assert len(ends) > len(counted) >= 10  # the warm-up's calls ran and were not counted
    assert rate == pytest.approx(len(counted) / 0.2, rel=0.25)


def test_a_measuring_process_that_dies_is_named() -> None:
    processes = load_timing.TrainerProcesses("batched", "PASSIVE")
    try:
        for child in processes.children:
            child.kill()
            child.wait()
        with pytest.raises(RuntimeError, match="batched load measurement stopped"):
            processes.rate(0.1)
    finally:
        processes.close()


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
