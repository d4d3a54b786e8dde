"""The trainers under load, in ``hfbench perf``: how much each slows beside a CPU-bound process.

Each trainer's gradient steps are measured as a sweep runs them, in child processes started
for the measurement (OpenMP reads its wait policy once, when torch loads):

- **batched**: as its default runs a sweep, one process per core, each timing
  ``BatchedSAC.update`` of its share of ``UPDATE_AGENTS`` pendulum-sized agents on one thread
  (``sweep.orchestrator.default_batches``), their rates summed;
- **batched_one_batch**: ``--workers 1``, one process with all the agents on every core;
- **sb3**: one process per core, each timing Stable-Baselines3 SAC's ``train`` on one torch
  thread (``SACConfig.torch_threads``), their rates summed.

Each trainer's processes are started once and measured in ``ROUNDS`` pairs of windows, alone
then beside one busy process (a pure-Python loop, one core's worth of work), at OpenMP's
``PASSIVE`` wait policy (what ``import hfbench`` sets) and at ``ACTIVE`` (libgomp spins its
waiting threads: the default before). All of a trainer's processes count over one window of
the shared monotonic clock, so none runs its window beside a sibling still starting up or
already done (which would lend it a core the measurement pretends is shared). A trainer's
*load ratio* is its rate beside the busy process over its rate alone (the median over the
rounds); fair sharing of ``n`` cores among ``n + 1`` runnable threads gives ``n / (n + 1)``
(2/3 on two cores, ``ideal_load_ratio``), the bound printed
beside it. ``load_{policy}_batched_vs_sb3`` at 1 or above means the batched trainer loses no
more to the neighbour than SB3 does.
"""

from __future__ import annotations

import contextlib
import json
import os
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from typing import Any, NoReturn

from hfbench.studies.rate_window import counted, items_per_second_between

CHILD_FLAG = "--child"
MODULE = "hfbench.studies.load_timing"  # not __name__: "__main__" under python -m
BUSY_CODE = "while True:\n    pass\n"
WAIT_POLICIES = ("PASSIVE", "ACTIVE")
SB3_LEARNING_STARTS = 300  # [steps] random transitions in SB3's buffer before timing
READY = "ready"  # a measuring process's first line, once its trainer is built
LEAD_SECONDS = 0.5  # [s] from sending a window's start to the start: a warm-up for all
ROUNDS = 3  # pairs of windows (alone, loaded) per trainer and wait policy


def ideal_load_ratio(cores: int) -> float:
    """A trainer's rate beside one busy process over its rate alone when ``cores`` cores are
    shared fairly by ``cores + 1`` runnable threads, in (0, 1)."""
    return cores / (cores + 1)


IDEAL_LOAD_RATIO = ideal_load_ratio(os.cpu_count() or 1)


def _batched_work() -> Callable[[], int]:
    """One of the default's batches: one thread, its share of the agents; agent-updates."""
    import torch

    from hfbench.studies.trainer_perf import UPDATE_AGENTS, update_call

    torch.set_num_threads(1)
    agents = max(1, UPDATE_AGENTS // (os.cpu_count() or 1))
    return counted(update_call("fp32", agents), agents)


def _one_batch_work() -> Callable[[], int]:
    """All the agents as one batch on every core (``--workers 1``); agent-updates."""
    import torch

    from hfbench.studies.trainer_perf import UPDATE_AGENTS, update_call

    torch.set_num_threads(os.cpu_count() or 1)
    return counted(update_call("fp32", UPDATE_AGENTS), UPDATE_AGENTS)


def _sb3_work() -> Callable[[], int]:
    """Stable-Baselines3 SAC on one torch thread (pendulum, SB3 defaults); gradient steps."""
    import torch
    from stable_baselines3 import SAC

    from hfbench.scenarios.envs.pendulum import make_pendulum_env

    torch.set_num_threads(1)
    model = SAC("MlpPolicy", make_pendulum_env(), learning_starts=SB3_LEARNING_STARTS, seed=0)
    model.learn(SB3_LEARNING_STARTS + 1)
    model.train(gradient_steps=20, batch_size=model.batch_size)
    return counted(lambda: model.train(gradient_steps=10, batch_size=model.batch_size), 10)


WORK: dict[str, Callable[[], Callable[[], int]]] = {
    "batched": _batched_work,
    "batched_one_batch": _one_batch_work,
    "sb3": _sb3_work,
}


def _child(trainer: str) -> None:
    """A measuring process: build the trainer's work, say it is ready, then for each line
    ``START SECONDS`` on stdin print the rate over that window (``rate_window``); EOF ends it."""
    step = WORK[trainer]()
    print(READY, flush=True)
    for line in sys.stdin:
        start, seconds = (float(x) for x in line.split())
        print(json.dumps({"rate": items_per_second_between(step, start, seconds)}), flush=True)


class TrainerProcesses:
    """The processes of one trainer as a sweep runs it (one per core for sb3 and the batched
    default, one for ``batched_one_batch``), kept across windows and measured together.

    Args:
        trainer: A key of ``WORK``.
        policy: ``OMP_WAIT_POLICY`` of the processes (OpenMP reads it once, when torch loads).
    """

    def __init__(self, trainer: str, policy: str) -> None:
        processes = 1 if trainer == "batched_one_batch" else (os.cpu_count() or 1)
        env = {**os.environ, "OMP_WAIT_POLICY": policy}
        command = [sys.executable, "-m", MODULE, CHILD_FLAG, trainer]
        self.trainer = trainer
        self.children = [
            subprocess.Popen(
                command, env=env, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True
            )
            for _ in range(processes)
        ]
        for child in self.children:
            self._line(child, READY)

    def _line(self, child: subprocess.Popen[str], expected: str | None = None) -> str:
        assert child.stdout is not None
        line = child.stdout.readline().strip()
        if not line or (expected is not None and line != expected):
            self._stopped(child)
        return line

    def _stopped(self, child: subprocess.Popen[str]) -> NoReturn:
        child.kill()
        raise RuntimeError(f"the {self.trainer} load measurement stopped (exit {child.wait()})")

    def rate(self, seconds: float) -> float:
        """Their rate summed over one window of ``seconds`` [s] that all of them share."""
        start = time.monotonic() + LEAD_SECONDS
        for child in self.children:
            assert child.stdin is not None
            try:
                child.stdin.write(f"{start!r} {seconds!r}\n")
                child.stdin.flush()
            except BrokenPipeError:
                self._stopped(child)
        return sum(float(json.loads(self._line(c))["rate"]) for c in self.children)

    def close(self) -> None:
        """End the processes (EOF on their stdin) and wait for them."""
        for child in self.children:
            assert child.stdin is not None
            with contextlib.suppress(BrokenPipeError):
                child.stdin.close()
        for child in self.children:
            child.wait()


def load_figures(seconds: float, log: Callable[[str], None] = print) -> dict[str, float]:
    """Each trainer's rate alone and beside a busy process, at both wait policies, and ratios.

    The trainer's processes are measured in ``ROUNDS`` pairs of windows, alone then loaded,
    one after the other, so both windows of a pair see the host at the same speed (it drifts
    by a third within minutes); all its processes count over the same window.

    Args:
        seconds: Each window [s], > 0.
        log: Where each figure is printed as it lands.

    Returns:
        ``load_{policy}_{trainer}_{alone|loaded}_per_s`` (batched: agent-updates/s; sb3:
        gradient steps/s summed over its processes; medians over the rounds),
        ``load_{policy}_{trainer}_ratio`` (the median over the rounds of loaded over alone,
        in (0, 1] give or take noise) and ``load_{policy}_batched_vs_sb3``.
    """
    figures: dict[str, float] = {}

    def keep(name: str, value: float) -> None:
        figures[name] = value
        log(f"{name:48s} {value:,.3f}")

    for policy in WAIT_POLICIES:
        stem = f"load_{policy.lower()}"
        for trainer in WORK:
            processes = TrainerProcesses(trainer, policy)
            alone, loaded = [], []
            try:
                for _ in range(ROUNDS):
                    alone.append(processes.rate(seconds))
                    busy = subprocess.Popen([sys.executable, "-c", BUSY_CODE])
                    try:
                        loaded.append(processes.rate(seconds))
                    finally:
                        busy.kill()
                        busy.wait()
            finally:
                processes.close()
            keep(f"{stem}_{trainer}_alone_per_s", statistics.median(alone))
            keep(f"{stem}_{trainer}_loaded_per_s", statistics.median(loaded))
            ratios = [b / a for a, b in zip(alone, loaded, strict=True)]
            keep(f"{stem}_{trainer}_ratio", statistics.median(ratios))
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
        f"(pure-Python loop), {ROUNDS} pairs of {seconds} s windows shared by a trainer's "
        "child processes, medians, OpenMP wait policy "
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
    if len(sys.argv) == 3 and sys.argv[1] == CHILD_FLAG:
        _child(sys.argv[2])
    else:
        sys.exit(main(sys.argv[1:]))
