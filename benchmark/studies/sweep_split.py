"""Where the time of the ``curvy_loop`` latent 10-run sweep goes (``hfbench perf``'s
``sweep_split_*`` figures).

The sweep of ``studies.trainer_perf`` (the five driving conditions × 2 seeds, latent mode,
the batched trainer, one batch in this process) runs with a timer around each part, each
counted exclusively, the outermost part winning (the env steps of the evaluation count as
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
import tempfile
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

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
    """The latent 10-run sweep, timed by part, with each part's share of the wall time.

    Args:
        steps: Env steps per run [steps], > learning starts (100).
        eval_episodes: Evaluation episodes per run after training, >= 0.
        precision: The batched update's precision, ``"fp32"`` or ``"bf16"``.

    Returns:
        ``sweep_split_<part>_seconds`` and ``_share`` for every part and ``other``,
        ``sweep_split_steps_per_s`` (env steps of training over the wall time),
        ``sweep_split_update_gflop_per_s``, ``sweep_split_frames_per_s`` (frames drawn over
        the render time).
    """
    from hfbench.studies.trainer_perf import sweep_configs, update_flops
    from hfbench.sweep.orchestrator import run_sweep
    from hfbench.sweep.work_units import SweepOptions

    configs = [
        replace(c, eval_episodes=eval_episodes)
        for c in sweep_configs("curvy_loop", "latent", "batched", precision, steps)
    ]
    with tempfile.TemporaryDirectory(prefix="hfbench-split-") as folder, phase_timers() as clock:
        start = time.perf_counter()
        result = run_sweep(configs, Path(folder), SweepOptions(save_policy=False))
        wall = time.perf_counter() - start
    if result.failed or len(result.completed) != len(configs):
        raise RuntimeError("the latent sweep of the split did not finish")
    figures: dict[str, float] = {}
    timed = 0.0
    for phase in PHASES:
        figures[f"sweep_split_{phase}_seconds"] = clock.seconds[phase]
        figures[f"sweep_split_{phase}_share"] = clock.seconds[phase] / wall
        timed += clock.seconds[phase]
    figures["sweep_split_other_seconds"] = max(wall - timed, 0.0)
    figures["sweep_split_other_share"] = max(wall - timed, 0.0) / wall
    figures["sweep_split_wall_seconds"] = wall
    figures["sweep_split_steps_per_s"] = sum(c.steps for c in configs) / wall
    figures["sweep_split_agent_updates_per_s"] = clock.agent_updates / max(
        clock.seconds["update"], 1e-9
    )
    figures["sweep_split_frames_per_s"] = clock.calls["render"] / max(clock.seconds["render"], 1e-9)
    figures["sweep_split_update_flops_per_agent"] = float(
        update_flops(clock.obs_dim, clock.act_dim, configs[0].sac)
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
        matmul's, every core), ``sweep_split_render_share_of_floor`` (the frames' rate over
        pybullet's empty-scene rate: 1 would be a frame at the cost of drawing nothing), and
        the two bounds.
    """
    from hfbench.scenarios.render.camera import CameraConfig
    from hfbench.studies.perf import rate
    from hfbench.studies.render_timing import EmptyScene
    from hfbench.studies.trainer_perf import matmul_peak

    peak = matmul_peak(precision, seconds)
    scene = EmptyScene(CameraConfig())

    def frame() -> int:
        scene.render(0.0, 0.0, 0.0)
        return 1

    try:
        floor = rate(frame, seconds)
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
