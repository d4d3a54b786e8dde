"""Where the time of the ``curvy_loop`` latent 10-run sweep goes (``hfbench perf``'s
``sweep_split_*`` figures).

The sweep of ``studies.trainer_perf`` (the five driving conditions × 2 seeds, latent mode,
the batched trainer) runs as the default splits it, one batch per core; the first batch
trains in this process (what each worker runs) with a timer around each part, each counted
exclusively, the outermost part winning (the env steps of the evaluation count as
evaluation):

- ``update``: ``BatchedSAC.update`` (every agent's gradient step);
- ``act``: ``BatchedSAC.act`` (the policies' forward pass for the next actions);
- ``render``: ``RoadRenderer.render`` (pybullet draws a camera frame);
- ``encode``: ``ConvAutoencoder.encode`` (the encoder's forward pass over a batch of frames);
- ``env``: ``DrivingEnv.step`` and ``reset`` (car, road, reward; no frame in a batch, whose
  frames are drawn outside the env);
- ``replay``: ``BatchedReplayBuffer.add``;
- ``evaluation``: ``evaluate_batch`` (its episodes, every part of them);
- ``other``: the wall time left (the trainer's loop, run files, process set-up).

Beside the parts, the machine's bound for two: the update's FLOP rate against a square
matmul's at the same precision and threads, and the frames' rate against pybullet's frame
of an empty scene at the same camera (``studies.render_timing``'s floor).
"""

from __future__ import annotations

import contextlib
import functools
import os
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from typing import Any

SPLIT_STEPS = 1000  # env steps a run of the published split
PHASES = ("update", "act", "render", "encode", "env", "replay", "evaluation")


@dataclass
class PhaseClock:
    """Exclusive seconds and calls per part; only the outermost timed call counts."""

    seconds: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PHASES, 0.0))
    calls: dict[str, int] = field(default_factory=lambda: dict.fromkeys(PHASES, 0))
    agent_updates: int = 0
    obs_dim: int = 0
    act_dim: int = 0
    active: bool = False

    def timed(self, phase: str, method: Callable[..., Any]) -> Callable[..., Any]:
        """``method`` with its calls counted under ``phase`` (where no part is running)."""

        @functools.wraps(method)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            if self.active:
                return method(*args, **kwargs)
            self.active = True
            start = time.perf_counter()
            try:
                return method(*args, **kwargs)
            finally:
                self.seconds[phase] += time.perf_counter() - start
                self.calls[phase] += 1
                self.active = False

        return wrapper


@contextlib.contextmanager
def phase_timers() -> Iterator[PhaseClock]:
    """Times the parts of this process's training (see the module docstring) until exit."""
    from hfbench.encoders.autoencoder import ConvAutoencoder
    from hfbench.scenarios.envs.driving_env import DrivingEnv
    from hfbench.scenarios.render.camera import RoadRenderer
    from hfbench.training.batched import evaluation
    from hfbench.training.batched.replay_buffer import BatchedReplayBuffer
    from hfbench.training.batched.sac import BatchedSAC

    clock = PhaseClock()
    update = BatchedSAC.update

    def counted_update(self: BatchedSAC, *args: Any, **kwargs: Any) -> Any:
        clock.agent_updates += self.n
        clock.obs_dim, clock.act_dim = self.spaces.obs_dim, self.spaces.act_dim
        return update(self, *args, **kwargs)

    targets: list[tuple[Any, str, str, Callable[..., Any]]] = [
        (BatchedSAC, "update", "update", counted_update),
        (BatchedSAC, "act", "act", BatchedSAC.act),
        (RoadRenderer, "render", "render", RoadRenderer.render),
        (ConvAutoencoder, "encode", "encode", ConvAutoencoder.encode),
        (DrivingEnv, "step", "env", DrivingEnv.step),
        (DrivingEnv, "reset", "env", DrivingEnv.reset),
        (BatchedReplayBuffer, "add", "replay", BatchedReplayBuffer.add),
        (evaluation, "evaluate_batch", "evaluation", evaluation.evaluate_batch),
    ]
    originals = [(owner, name, getattr(owner, name)) for owner, name, _, _ in targets]
    try:
        for owner, name, phase, method in targets:
            setattr(owner, name, clock.timed(phase, method))
        yield clock
    finally:
        for owner, name, method in originals:
            setattr(owner, name, method)


def sweep_split(steps: int, eval_episodes: int, precision: str) -> dict[str, float]:
    """One batch of the latent 10-run sweep as the default runs it, timed by part, with each
    part's share of the wall time.

    The default splits the 10 runs into one batch per core (``orchestrator.default_batches``),
    each a process on ``cores // batches`` threads; this trains the first such batch here
    (``batched_units.train_batch``, what each worker runs) with the other cores idle.

    Args:
        steps: Env steps per run [steps], > learning starts (100).
        eval_episodes: Evaluation episodes per run after training, >= 0.
        precision: The batched update's precision, ``"fp32"`` or ``"bf16"``.

    Returns:
        ``sweep_split_<part>_seconds`` and ``_share`` for every part and ``other``;
        ``sweep_split_runs`` and ``sweep_split_threads`` (the batch's), ``_wall_seconds``,
        ``_steps_per_s`` (the batch's env steps of training over its wall time),
        ``_agent_updates_per_s`` and ``_frames_per_s`` (over the update's and the render's
        time), ``_update_flops_per_agent``.
    """
    import torch

    from hfbench.studies.trainer_perf import sweep_configs, update_flops
    from hfbench.sweep.batched_units import split_batches, train_batch
    from hfbench.sweep.orchestrator import default_batches
    from hfbench.sweep.work_units import RunOutput, SweepOptions

    configs = [
        replace(c, eval_episodes=eval_episodes)
        for c in sweep_configs("curvy_loop", "latent", "batched", precision, steps)
    ]
    batches = split_batches(configs, default_batches(SweepOptions()))
    batch = batches[0]
    threads = max(1, (os.cpu_count() or 1) // len(batches))
    saved_threads = torch.get_num_threads()
    try:
        scratch = tempfile.TemporaryDirectory(prefix="hfbench-split-")
        with scratch as folder, phase_timers() as clock:
            start = time.perf_counter()
            outcomes = train_batch(
                [c.to_dict() for c in batch], folder, "cpu", threads, None, False, None
            )
            wall = time.perf_counter() - start
    finally:
        torch.set_num_threads(saved_threads)
    if not all(isinstance(o, RunOutput) for o in outcomes):
        raise RuntimeError("a run of the latent sweep's split did not finish")
    figures: dict[str, float] = {
        "sweep_split_runs": float(len(batch)),
        "sweep_split_threads": float(threads),
    }
    timed = 0.0
    for phase in PHASES:
        figures[f"sweep_split_{phase}_seconds"] = clock.seconds[phase]
        figures[f"sweep_split_{phase}_share"] = clock.seconds[phase] / wall
        timed += clock.seconds[phase]
    figures["sweep_split_other_seconds"] = max(wall - timed, 0.0)
    figures["sweep_split_other_share"] = max(wall - timed, 0.0) / wall
    figures["sweep_split_wall_seconds"] = wall
    figures["sweep_split_steps_per_s"] = sum(c.steps for c in batch) / wall
    figures["sweep_split_agent_updates_per_s"] = clock.agent_updates / max(
        clock.seconds["update"], 1e-9
    )
    figures["sweep_split_frames_per_s"] = clock.calls["render"] / max(clock.seconds["render"], 1e-9)
    figures["sweep_split_update_flops_per_agent"] = float(
        update_flops(clock.obs_dim, clock.act_dim, batch[0].sac)
    )
    return figures


def split_bounds(figures: dict[str, float], precision: str, seconds: float) -> dict[str, float]:
    """Each bounded part's fraction of the machine's bound, measured now.

    Args:
        figures: ``sweep_split``'s figures.
        precision: The precision the update ran at.
        seconds: Measurement window of the matmul and the empty-scene frame [s], > 0.

    Returns:
        ``sweep_split_update_share_of_matmul_peak`` (the update's FLOP/s over a square
        matmul's on the batch's threads), ``sweep_split_render_share_of_floor`` (the frames'
        rate over pybullet's empty-scene rate: 1 would be a frame at the cost of drawing
        nothing), and the two bounds.
    """
    import torch

    from hfbench.scenarios.render.camera import CameraConfig
    from hfbench.studies.rate_window import WARMUP_SECONDS, counted, items_per_second
    from hfbench.studies.render_timing import EmptyScene
    from hfbench.studies.trainer_perf import matmul_peak

    saved_threads = torch.get_num_threads()
    torch.set_num_threads(int(figures["sweep_split_threads"]))
    try:
        peak = matmul_peak(precision, seconds)
    finally:
        torch.set_num_threads(saved_threads)
    scene = EmptyScene(CameraConfig())
    try:
        floor = items_per_second(
            counted(lambda: scene.render(0.0, 0.0, 0.0)), seconds, WARMUP_SECONDS
        )
    finally:
        scene.close()
    achieved = (
        figures["sweep_split_agent_updates_per_s"] * figures["sweep_split_update_flops_per_agent"]
    )
    return {
        "sweep_split_update_gflop_per_s": achieved / 1e9,
        f"matmul_peak_{precision}_gflop_per_s_split": peak / 1e9,
        "sweep_split_update_share_of_matmul_peak": achieved / peak,
        "render_empty_scene_frames_per_s": floor,
        "sweep_split_render_share_of_floor": figures["sweep_split_frames_per_s"] / floor,
    }


def main(argv: list[str] | None = None) -> int:
    """``python -m hfbench.studies.sweep_split [FILE]``: the split at ``SPLIT_STEPS`` steps a
    run and one evaluation episode, at ``--precision auto``'s precision, with its bounds."""
    import sys

    import torch

    from hfbench.records.provenance import provenance
    from hfbench.studies.study_output import write_result
    from hfbench.training.batched.sac import resolve_precision

    precision = resolve_precision("auto", torch.device("cpu"))
    figures = sweep_split(SPLIT_STEPS, 1, precision)
    figures.update(split_bounds(figures, precision, 2.0))
    result = {
        "what": (
            f"curvy_loop latent 10-run sweep (5 driving conditions x 2 seeds, {SPLIT_STEPS} env "
            "steps a run, one evaluation episode each, the batched trainer): the first of its "
            "default batches (one per core) trained alone in this process on its share of the "
            "threads, timed by part (studies/sweep_split.py); bounds: a square matmul at the "
            "same precision and threads, pybullet's empty-scene frame"
        ),
        "precision": precision,
        "figures": figures,
        **provenance(),
    }
    return write_result(result, sys.argv[1:] if argv is None else argv)


if __name__ == "__main__":
    raise SystemExit(main())
