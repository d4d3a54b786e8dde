"""The trainers' figures in ``hfbench perf``: sweep throughput of both, and the batched
update's FLOP rate against the machine's matmul peak.

- **Sweep throughput**: the same 10 runs (pendulum: ``sac`` and ``oracle-discrete`` × 5
  seeds; driving: the 5 driving conditions × 2 seeds) swept by ``--trainer sb3`` with one
  worker process per core, then by ``--trainer batched`` (its default: one batch per core,
  as sb3 has one run per core; then ``--workers 1``, one batch on every core), into a
  temporary folder: env steps summed over runs per second of wall time, process starts,
  evaluation-free. Both are measured back to back, so the ratio holds under the same load.
- **Update FLOP rate**: SAC's gradient step at SB3's defaults, counted as
  ``4 A + 12 C`` FLOPs per agent (``update_flops``), times the agents' updates per second of
  ``BatchedSAC.update``, against a large square matmul at the same precision and threads:
  on every core (what ``--workers 1`` gives its one batch) and on one thread (what each of
  the default's batches gets).
"""

from __future__ import annotations

import itertools
import os
import tempfile
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import torch

from hfbench.protocol.conditions import ORACLE_DISCRETE, SAC, conditions_of
from hfbench.protocol.config import RunConfig, SACConfig
from hfbench.studies.rate_window import calls_per_second

SWEEP_RUNS = 10
PEAK_SIZE = 2048  # [elements] side of the square matmul that measures the peak
UPDATE_AGENTS = 10


def mlp_flops(sizes: Sequence[int], batch: int) -> int:
    """FLOPs of one forward pass of a dense MLP (multiply-adds count 2).

    Args:
        sizes: Layer widths from input to output, e.g. ``(obs_dim, 256, 256, 2 act_dim)``.
        batch: Rows of the minibatch, >= 1.
    """
    return 2 * batch * sum(a * b for a, b in itertools.pairwise(sizes))


def update_flops(obs_dim: int, act_dim: int, sac: SACConfig) -> int:
    """FLOPs of one SAC gradient step of one agent (``SAC.train``, one gradient step).

    With ``A`` the actor's forward pass and ``C`` one critic's on the minibatch: forward,
    the actor at the observations and next observations (2 A), the two target critics, the
    two critics at the stored actions and again at the policy's actions (6 C); backward, the
    critic loss through both critics' weights and inputs (4 C), the actor loss through both
    critics' inputs (2 C) and the actor's weights and inputs (2 A): ``4 A + 12 C``. Element
    operations (activations, losses, Adam) are not counted.
    """
    hidden = list(sac.net_arch)
    actor = mlp_flops([obs_dim, *hidden, 2 * act_dim], sac.batch_size)
    critic = mlp_flops([obs_dim + act_dim, *hidden, 1], sac.batch_size)
    return 4 * actor + 12 * critic


INTERLEAVED_ROUNDS = 5  # update and matmul windows, alternating: the host's drift hits both


def _matmul_call(precision: str) -> Callable[[], object]:
    dtype = torch.bfloat16 if precision == "bf16" else torch.float32
    a = torch.randn(PEAK_SIZE, PEAK_SIZE).to(dtype)
    b = torch.randn(PEAK_SIZE, PEAK_SIZE).to(dtype)
    for _ in range(2):
        a @ b
    return lambda: a @ b


def update_call(precision: str, agents: int) -> Callable[[], object]:
    """``BatchedSAC.update`` of ``agents`` pendulum-sized agents at SB3's defaults, ``precision``
    ``"fp32"`` or ``"bf16"``, on a buffer of random transitions, warmed by three calls."""
    from hfbench.training.batched.sac import AgentSpaces, BatchedSAC

    spaces = AgentSpaces(4, np.array([-3.0]), np.array([3.0]))
    batched = BatchedSAC(spaces, list(range(agents)), SACConfig(), 2048, precision=precision)
    batched.replay_buffer.fill_random(0)
    for _ in range(3):
        batched.update()
    return batched.update


def matmul_peak(precision: str, seconds: float) -> float:
    """FLOP/s of a ``PEAK_SIZE``-square matmul in fp32 or bf16 on this CPU (its threads)."""
    return 2 * PEAK_SIZE**3 * calls_per_second(_matmul_call(precision), seconds)


def update_rate(precision: str, seconds: float, agents: int = UPDATE_AGENTS) -> float:
    """Agent-updates/s of ``BatchedSAC.update`` for pendulum-sized agents at SB3's defaults,
    on minibatches of a buffer of random transitions."""
    return agents * calls_per_second(update_call(precision, agents), seconds)


def update_figures(precision: str, seconds: float) -> dict[str, float]:
    """The batched update's achieved FLOP/s, the matmul peak and their ratio: the best of
    ``INTERLEAVED_ROUNDS`` alternating windows of each, ``seconds`` in all per side (this
    host's speed drifts by a third within minutes; alternating windows see the same drift).
    """
    flops = update_flops(4, 1, SACConfig())
    update, matmul = update_call(precision, UPDATE_AGENTS), _matmul_call(precision)
    window = seconds / INTERLEAVED_ROUNDS
    updates, products = [], []
    for _ in range(INTERLEAVED_ROUNDS):
        updates.append(UPDATE_AGENTS * calls_per_second(update, window))
        products.append(2 * PEAK_SIZE**3 * calls_per_second(matmul, window))
    achieved, peak = max(updates) * flops, max(products)
    return {
        f"update_{precision}_agent_updates_per_s": achieved / flops,
        f"update_{precision}_gflop_per_s": achieved / 1e9,
        f"matmul_peak_{precision}_gflop_per_s": peak / 1e9,
        f"update_{precision}_share_of_matmul_peak": achieved / peak,
    }


def sweep_configs(
    scenario: str, obs: str, trainer: str, precision: str, steps: int, vehicle: str = "dynamic"
) -> list:
    """The 10 runs of one throughput sweep (``vehicle``: the driving car, ``RunConfig``'s)."""
    if scenario == "pendulum":
        conditions = [SAC.name, ORACLE_DISCRETE.name]
    else:
        conditions = [c.name for c in conditions_of("driving")]
    seeds = SWEEP_RUNS // len(conditions)
    return [
        RunConfig(
            scenario=scenario,
            condition=condition,
            seed=seed,
            steps=steps,
            feedback_steps=min(steps, 5000),
            obs=obs,
            eval_episodes=0,
            trainer=trainer,
            precision=precision,
            vehicle=vehicle,
        )
        for condition in conditions
        for seed in range(seeds)
    ]


def sweep_rate(
    scenario: str,
    obs: str,
    trainer: str,
    precision: str,
    steps: int,
    workers: int | None = None,
    vehicle: str = "dynamic",
) -> float:
    """Env steps/s summed over the 10 runs of one sweep (wall time, process starts included).

    Args:
        workers: ``--workers``; None is the runner's default (one process per core: sb3 a
            run each, batched a batch each).
        vehicle: The driving car (``RunConfig.vehicle``).
    """
    from hfbench.sweep.orchestrator import run_sweep
    from hfbench.sweep.work_units import SweepOptions

    configs = sweep_configs(scenario, obs, trainer, precision, steps, vehicle)
    with tempfile.TemporaryDirectory(prefix="hfbench-perf-") as folder:
        start = time.perf_counter()
        result = run_sweep(configs, Path(folder), SweepOptions(workers=workers, save_policy=False))
        seconds = time.perf_counter() - start
    if result.failed or len(result.completed) != len(configs):
        raise RuntimeError(f"the {trainer} sweep of {scenario} {obs} did not finish")
    return sum(c.steps for c in configs) / seconds


SWEEPS = (("pendulum", "truth"), ("curvy_loop", "truth"), ("curvy_loop", "latent"))


def trainer_figures(steps: int, seconds: float, log: Callable[[str], None]) -> dict[str, float]:
    """Every trainer figure: the three sweeps on both trainers, then the update's FLOP rate
    and the matmul peak at fp32 and (where the CPU has native bf16) bf16, on every core and
    on one thread.

    Args:
        steps: Env steps per run of each throughput sweep, > learning starts (100).
        seconds: Measurement window of the update and matmul figures [s].
        log: Where each figure is printed as it lands.
    """
    from hfbench.records.provenance import cpu_has_native_bf16
    from hfbench.training.batched.sac import resolve_precision

    precision = resolve_precision("auto", torch.device("cpu"))
    figures: dict[str, float] = {}

    def keep(name: str, value: float) -> None:
        figures[name] = value
        log(f"{name:48s} {value:,.2f}")

    cores = os.cpu_count() or 1
    for scenario, obs in SWEEPS:
        for trainer in ("sb3", "batched"):
            value = sweep_rate(scenario, obs, trainer, precision, steps)
            keep(f"sweep_{scenario}_{obs}_{trainer}_steps_per_s", value)
        if cores > 1:  # the layout the default replaced: one batch on every core
            value = sweep_rate(scenario, obs, "batched", precision, steps, workers=1)
            keep(f"sweep_{scenario}_{obs}_batched_one_batch_steps_per_s", value)
    # bf16 without native support is emulated, hundreds of times slower: not a figure.
    precisions = ("fp32", "bf16") if cpu_has_native_bf16() else ("fp32",)
    # On every core (what ``--workers 1`` gives its one batch), then on one thread (what each
    # of the default's batches gets, ``batched_units.batch_units``).
    threads = torch.get_num_threads()
    try:
        settings = [(cores, "")] + ([(1, "_one_thread")] if cores > 1 else [])
        for count, suffix in settings:
            torch.set_num_threads(count)
            for p in precisions:
                for name, value in update_figures(p, seconds).items():
                    keep(name + suffix, value)
    finally:
        torch.set_num_threads(threads)
    figures["batched_precision_auto_is_bf16"] = float(precision == "bf16")
    return figures
