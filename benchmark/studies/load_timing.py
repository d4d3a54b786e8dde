"""The trainers under load, in ``hfbench perf``: how much each slows beside a CPU-bound process.

Each trainer's gradient steps are measured as a sweep runs them, in child processes started
for the measurement (OpenMP reads its wait policy once, when torch loads):

- **batched**: as its default runs a sweep, one process per core, each timing
  ``BatchedSAC.update`` of its share of ``UPDATE_AGENTS`` pendulum-sized agents on one thread
  (``sweep.orchestrator.default_batches``), their rates summed;
- **batched_one_batch**: ``--workers 1``, one process with all the agents on every core;
- **sb3**: one process per core, each timing Stable-Baselines3 SAC's ``train`` on one torch
  thread (``SACConfig.torch_threads``), their rates summed.

Both run alone, then beside one busy process (a pure-Python loop, one core's worth of work),
at OpenMP's ``PASSIVE`` wait policy (what ``import hfbench`` sets) and at ``ACTIVE`` (libgomp
spins its waiting threads: the default before). A trainer's *load ratio* is its rate beside
the busy process over its rate alone; fair sharing of ``n`` cores among ``n + 1`` runnable
threads gives ``n / (n + 1)`` (2/3 on two cores, ``ideal_load_ratio``), the bound printed
beside it. ``load_{policy}_batched_vs_sb3`` at 1 or above means the batched trainer loses no
more to the neighbour than SB3 does.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any

CHILD_FLAG = "--child"
MODULE = "hfbench.studies.load_timing"  # not __name__: "__main__" under python -m
BUSY_CODE = "while True:\n    pass\n"
WAIT_POLICIES = ("PASSIVE", "ACTIVE")
SB3_LEARNING_STARTS = 300  # [steps] random transitions in SB3's buffer before timing


def ideal_load_ratio(cores: int) -> float:
    """A trainer's rate beside one busy process over its rate alone when ``cores`` cores are
    shared fairly by ``cores + 1`` runnable threads, in (0, 1)."""
    return cores / (cores + 1)


IDEAL_LOAD_RATIO = ideal_load_ratio(os.cpu_count() or 1)


def _batched_child(seconds: float) -> float:
    """Agent-updates/s of one of the default's batches: one thread, its share of the agents."""
    import torch

    from hfbench.studies.trainer_perf import UPDATE_AGENTS, update_rate

    torch.set_num_threads(1)
    return update_rate("fp32", seconds, max(1, UPDATE_AGENTS // (os.cpu_count() or 1)))


def _one_batch_child(seconds: float) -> float:
    """Agent-updates/s of all the agents as one batch on every core (``--workers 1``)."""
    import torch

    from hfbench.studies.trainer_perf import update_rate

    torch.set_num_threads(os.cpu_count() or 1)
    return update_rate("fp32", seconds)


def _sb3_child(seconds: float) -> float:
    """Gradient steps/s of Stable-Baselines3 SAC on one torch thread (pendulum, SB3 defaults)."""
    import torch
    from stable_baselines3 import SAC

    from hfbench.scenarios.envs.pendulum import make_pendulum_env

    torch.set_num_threads(1)
    model = SAC("MlpPolicy", make_pendulum_env(), learning_starts=SB3_LEARNING_STARTS, seed=0)
    model.learn(SB3_LEARNING_STARTS + 1)
    model.train(gradient_steps=20, batch_size=model.batch_size)
    count, start = 0, time.perf_counter()
    while (now := time.perf_counter()) - start < seconds:
        model.train(gradient_steps=10, batch_size=model.batch_size)
        count += 10
    return count / (now - start)


CHILDREN: dict[str, Callable[[float], float]] = {
    "batched": _batched_child,
    "batched_one_batch": _one_batch_child,
    "sb3": _sb3_child,
}


def _start(trainer: str, seconds: float, policy: str) -> subprocess.Popen[str]:
    env = {**os.environ, "OMP_WAIT_POLICY": policy}
    command = [sys.executable, "-m", MODULE, CHILD_FLAG, trainer, str(seconds)]
    return subprocess.Popen(command, env=env, stdout=subprocess.PIPE, text=True)


def _rate(trainer: str, seconds: float, policy: str) -> float:
    """The trainer's rate as a sweep runs it, summed over its processes: one per core (sb3, and
    the batched trainer's default), one for ``batched_one_batch``."""
    processes = 1 if trainer == "batched_one_batch" else (os.cpu_count() or 1)
    children = [_start(trainer, seconds, policy) for _ in range(processes)]
    total = 0.0
    for child in children:
        out, _ = child.communicate()
        if child.returncode != 0:
            raise RuntimeError(f"the {trainer} load measurement exited {child.returncode}")
        total += float(json.loads(out.strip().splitlines()[-1])["rate"])
    return total


def load_figures(seconds: float, log: Callable[[str], None] = print) -> dict[str, float]:
    """Each trainer's rate alone and beside a busy process, at both wait policies, and ratios.

    Args:
        seconds: Measurement window of each child [s], > 0.
        log: Where each figure is printed as it lands.

    Returns:
        ``load_{policy}_{trainer}_{alone|loaded}_per_s`` (batched: agent-updates/s; sb3:
        gradient steps/s summed over its processes), ``load_{policy}_{trainer}_ratio`` (loaded
        over alone, in (0, 1] give or take noise) and ``load_{policy}_batched_vs_sb3``.
    """
    figures: dict[str, float] = {}

    def keep(name: str, value: float) -> None:
        figures[name] = value
        log(f"{name:48s} {value:,.3f}")

    for policy in WAIT_POLICIES:
        stem = f"load_{policy.lower()}"
        for trainer in CHILDREN:
            keep(f"{stem}_{trainer}_alone_per_s", _rate(trainer, seconds, policy))
            busy = subprocess.Popen([sys.executable, "-c", BUSY_CODE])
            try:
                time.sleep(0.2)
                keep(f"{stem}_{trainer}_loaded_per_s", _rate(trainer, seconds, policy))
            finally:
                busy.kill()
                busy.wait()
            alone = figures[f"{stem}_{trainer}_alone_per_s"]
            keep(f"{stem}_{trainer}_ratio", figures[f"{stem}_{trainer}_loaded_per_s"] / alone)
        keep(
            f"{stem}_batched_vs_sb3",
            figures[f"{stem}_batched_ratio"] / figures[f"{stem}_sb3_ratio"],
        )
    return figures


def measure(seconds: float = 3.0) -> dict[str, Any]:
    """The load figures with the machine they were measured on."""
    from hfbench.records.provenance import provenance
    from hfbench.studies.trainer_perf import UPDATE_AGENTS

    return {
        "what": "Each trainer's gradient-step rate alone and beside one busy process "
        f"(pure-Python loop), {seconds} s windows in child processes, OpenMP wait policy "
        "PASSIVE and ACTIVE; fp32, "
        f"{UPDATE_AGENTS} pendulum-sized agents in all; batched: one process per core, one "
        "thread and its share of the agents each, summed; batched_one_batch: one process "
        "on every core; sb3: one process per core, one thread each, summed",
        "ideal_load_ratio": IDEAL_LOAD_RATIO,
        "figures": load_figures(seconds),
        **provenance(),
    }


def main(argv: list[str]) -> int:
    """Measure and write FILE (default: print)."""
    from hfbench.studies.study_output import write_result

    return write_result(measure(), argv)


if __name__ == "__main__":
    if len(sys.argv) == 4 and sys.argv[1] == CHILD_FLAG:
        rate = CHILDREN[sys.argv[2]](float(sys.argv[3]))
        print(json.dumps({"rate": rate}))
    else:
        sys.exit(main(sys.argv[1:]))
