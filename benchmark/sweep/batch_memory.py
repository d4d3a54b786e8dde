"""Peak memory of one batch of the batched trainer at a sweep's full budget, without training
it to the end (``hfbench run ... --measure-memory FILE``).

``measure`` builds every run of a sweep (e.g. ``hfbench run --scenario curvy_loop --preset
paper``: 50 latent runs, 90 episodes) as **one** batch, trains it past the warm-up, then
writes to every page of the replay buffers and of the executed-action log, both sized for
the whole budget, so that the process holds what it holds at the last step. It then saves a
checkpoint, closes the batch and resumes a new one from the checkpoint (the two other
moments a long run allocates), and reads the process's peak resident set (``VmHWM``).
"""

from __future__ import annotations

import gc
import tempfile
import time
from pathlib import Path
from typing import Any

from hfbench.protocol.config import RunConfig

LIMIT_MIB = 4096  # bound for a 50-run latent batch at the paper budget (design-notes, Memory)
MIB = 2**20


def resident_mib() -> tuple[float, float]:
    """``(VmRSS, VmHWM)`` of this process [MiB] from ``/proc/self/status``."""
    fields: dict[str, float] = {}
    with open("/proc/self/status") as f:
        for line in f:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                fields[key] = int(value.split()[0]) / 1024  # kB
    return fields["VmRSS"], fields["VmHWM"]


def _touch_budget(trainer: Any) -> int:
    """Write every page of the budget-sized arrays; returns their bytes."""
    import torch

    buffers = trainer.agents.replay_buffer.tensors()
    with torch.no_grad():
        for buffer in buffers:
            buffer.add_(0)  # an int: camera frames are uint8
    trainer.executed += 0.0
    return sum(b.numel() * b.element_size() for b in buffers) + trainer.executed.nbytes


def _refuse_traffic(configs: list[RunConfig]) -> None:
    """Refuse a traffic batch: all but one of its SUMO worlds live in processes of their own
    (``hfbench.scenarios.sumo.traffic_process``), which this process's peak does not see.

    Raises:
        UserError: A run's scenario has background traffic.
    """
    from hfbench.scenarios.common.errors import UserError
    from hfbench.scenarios.envs.driving_spec import catalogue_names, load_spec

    catalogue = set(catalogue_names())
    for c in configs:
        if c.net is None and c.scenario in catalogue and load_spec(c.scenario).traffic:
            raise UserError(
                "--measure-memory reads one process's peak, and a traffic batch runs its SUMO "
                "worlds in processes of their own: measure a scenario without traffic"
            )


def measure(configs: list[RunConfig], train_steps: int, log: Any = print) -> dict[str, Any]:
    """Build the sweep's runs as one batch and measure its peak memory.

    Args:
        configs: The sweep's runs (``hfbench run ... --measure-memory FILE``), batchable
            together.
        train_steps: Env steps trained before the measurement, > the warm-up (learning
            starts), so that the update's tensors exist.
        log: Where each phase's figures are printed.

    Returns:
        The JSON document: the runs, the budget, the buffer bytes and RSS per phase [MiB].
    """
    from hfbench.sweep.batched_units import check_batchable
    from hfbench.training.batched.trainer import BatchTrainer

    check_batchable(configs)
    _refuse_traffic(configs)
    phases: dict[str, float] = {}

    def phase(name: str) -> None:
        rss, peak = resident_mib()
        phases[name] = rss
        log(f"{name:32s} RSS {rss:8.0f} MiB   peak {peak:8.0f} MiB")

    phase("imports")
    start = time.perf_counter()
    trainer = BatchTrainer(configs, precision=configs[0].precision, threads=1)
    phase("batch built")
    for _ in range(train_steps):
        trainer.train_step()
    phase(f"{train_steps} steps trained")
    budget_bytes = _touch_budget(trainer)
    phase("budget-sized arrays written")
    with tempfile.TemporaryDirectory(prefix="hfbench-memory-") as folder:
        checkpoint = Path(folder) / "batch.pt"
        trainer.save_checkpoint(checkpoint)
        phase("checkpoint saved")
        checkpoint_bytes = checkpoint.stat().st_size
        trainer.close()
        del trainer
        gc.collect()
        phase("batch closed")
        # As a rerun of the command does: a new batch, then the checkpoint's state.
        trainer = BatchTrainer(configs, precision=configs[0].precision, threads=1)
        trainer.load_checkpoint(checkpoint)
        phase("new batch resumed from it")
    trainer.close()
    _, peak = resident_mib()
    first = configs[0]
    return {
        "what": (
            "Peak resident memory (VmHWM) of one batched-trainer process holding every run of "
            "the sweep as one batch, with its replay buffers and executed-action log written "
            "to their full budget size, after a checkpoint save and a resume"
        ),
        "runs": len(configs),
        "conditions": sorted({c.condition for c in configs}),
        "seeds": sorted({c.seed for c in configs}),
        "scenario": first.scenario,
        "obs": first.obs,
        "encoder": first.encoder,
        "steps_per_run": first.steps,
        "episodes_per_run": first.episodes,
        "precision": first.precision,
        "train_steps": train_steps,
        "budget_arrays_mib": budget_bytes / MIB,
        "checkpoint_mib": checkpoint_bytes / MIB,
        "rss_mib": phases,
        "peak_rss_mib": peak,
        "limit_mib": LIMIT_MIB,
        "under_limit": peak < LIMIT_MIB,
        "seconds": time.perf_counter() - start,
    }
