"""The performance harness: throughput of every part, side by side with references, in one run.

A benchmark, not a test: it asserts nothing about time. Each figure is a rate measured over
a fixed wall-clock window after a warm-up, in one process with one torch thread, so figures
taken in the same run compare. References: Stable-Baselines3's plain SAC on
``InvertedPendulum-v5`` and highway-env's ``lane-keeping-v0`` and ``racetrack-v1`` at their
own defaults, beside the suite's adapter of the two (``hfbench.scenarios.highway``).
"""

from __future__ import annotations

import functools
import importlib.util
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from hfbench.protocol.conditions import ORACLE_DISCRETE, STEER_DISCRETE
from hfbench.studies.rate_window import WARMUP_SECONDS, items_per_second

SPLIT_EVAL_EPISODES = 1  # per run of the latent sweep's split (studies.sweep_split)


@dataclass(frozen=True)
class PerfConfig:
    """How long each measurement runs.

    Attributes:
        seconds: Measurement window per figure [s], > 0.
        train_steps: Env steps per training measurement [steps], > learning starts (100).
        sweep_steps: Env steps per run of the trainers' 10-run throughput sweeps [steps],
            > learning starts (100); 0 leaves the trainer figures out.
    """

    seconds: float = 3.0
    train_steps: int = 1500
    sweep_steps: int = 1000


def rate(step: Callable[[], int], seconds: float) -> float:
    """Calls of ``step`` per second (each call returns how many items it did), after warm-up."""
    return items_per_second(step, seconds, WARMUP_SECONDS)


def driving_env_rate(scenario: str, obs: str, seconds: float, vehicle: str = "dynamic") -> float:
    """Env steps/s of a driving scenario (SUMO's or highway-env's) under its LQR steering
    expert (resets included, the expert's own time not), on the car ``vehicle``
    (``DrivingConfig.vehicle``; highway-env drives its own)."""
    from hfbench.drives.expert_drive import drive_spec, driving_env_of
    from hfbench.scenarios.envs.driving_env import DrivingConfig
    from hfbench.studies.env_stepping import expert_driven_steps_per_second

    env = driving_env_of(drive_spec(scenario), DrivingConfig(obs=obs, vehicle=vehicle))
    try:
        return expert_driven_steps_per_second(env, seconds)
    finally:
        env.close()


def render_rates(seconds: float) -> tuple[float, float]:
    """Camera frames/s at the default resolution on ``curvy_loop``: the full scene (every body
    and the ground drawn, ``RoadRenderer(full_scene=True)``) and the culled default.

    Each is the best of three windows of ``seconds / 3``, the two taken in turn, so that
    both see the same load and their ratio is fair.
    """
    from hfbench.scenarios.envs.driving_spec import load_spec
    from hfbench.scenarios.render.camera import CameraConfig, RoadRenderer

    road = load_spec("curvy_loop").road()
    config = CameraConfig()
    renderers = [RoadRenderer(road, config, full_scene=True), RoadRenderer(road, config)]
    s = [0.0]

    def one(renderer: RoadRenderer) -> int:
        s[0] = (s[0] + 1.0) % road.length
        x, y = road.point_at(s[0])
        renderer.render(float(x), float(y), float(road.heading_at(s[0])), np.zeros((0, 4)))
        return 1

    best = [0.0, 0.0]
    for _ in range(3):
        for k, renderer in enumerate(renderers):
            best[k] = max(best[k], rate(functools.partial(one, renderer), seconds / 3))
    for renderer in renderers:
        renderer.close()
    return best[0], best[1]


def encoder_rate(batch: int, seconds: float) -> float:
    """Images/s of the shipped encoder at a batch size."""
    from hfbench.encoders.autoencoder import load_encoder

    encoder = load_encoder()
    frames = np.random.default_rng(0).integers(0, 256, (batch, 64, 64, 3), dtype=np.uint8)

    def one() -> int:
        encoder.encode(frames)
        return batch

    return rate(one, seconds)


def training_rate(scenario: str, condition: str, obs: str, steps: int) -> float:
    """Env steps/s of a FeedbackSAC run (learning starts at step 100, SB3 defaults)."""
    from hfbench.protocol.config import RunConfig
    from hfbench.training.sb3_run import train

    config = RunConfig(
        scenario=scenario,
        condition=condition,
        seed=0,
        steps=steps,
        feedback_steps=steps,
        obs=obs,
        eval_episodes=0,
        trainer="sb3",
    )
    _, _, seconds = train(config)
    return steps / seconds


def sb3_reference_rate(steps: int) -> float:
    """Env steps/s of plain Stable-Baselines3 SAC on ``InvertedPendulum-v5``, SB3 defaults."""
    import gymnasium as gym
    from stable_baselines3 import SAC

    model = SAC("MlpPolicy", gym.make("InvertedPendulum-v5"), seed=0, device="cpu")
    start = time.perf_counter()
    model.learn(total_timesteps=steps)
    return steps / (time.perf_counter() - start)


def highway_env_rate(seconds: float, env_id: str = "lane-keeping-v0") -> float | None:
    """Env steps/s of a highway-env env at its own defaults with random actions
    (``lane-keeping-v0``, ``racetrack-v1``), or None if highway-env is absent."""
    if importlib.util.find_spec("highway_env") is None:
        return None
    import gymnasium as gym
    import highway_env  # noqa: F401  (registers the ids)

    env = gym.make(env_id)
    env.reset(seed=0)
    env.action_space.seed(0)

    def one() -> int:
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
        return 1

    value = rate(one, seconds)
    env.close()
    return value


def _safe(measure: Callable[[], float | None]) -> float | None:
    try:
        return measure()
    except (ImportError, FileNotFoundError) as error:
        print(f"[hfbench perf] skipped: {error}")
        return None


def measure_all(config: PerfConfig, log: Callable[[str], None] = print) -> dict[str, Any]:
    """Every figure of the harness; ratios against the references at the end."""
    from hfbench.records.provenance import machine, package_versions
    from hfbench.studies.traffic_step_timing import step_rates as traffic_step_rates

    torch.set_num_threads(1)
    t = config.seconds
    figures: dict[str, float | None] = {}
    renders = functools.cache(lambda: render_rates(t))  # both measured side by side, once
    traffic = functools.cache(lambda: traffic_step_rates(t))  # SUMO here, then in a child
    plan: list[tuple[str, Callable[[], float | None]]] = [
        ("env_truth_steps_per_s", lambda: driving_env_rate("curvy_loop", "truth", t)),
        (
            "env_truth_kinematic_steps_per_s",
            lambda: driving_env_rate("curvy_loop", "truth", t, vehicle="kinematic"),
        ),
        ("env_truth_traffic_steps_per_s", lambda: driving_env_rate("highway_traffic", "truth", t)),
        ("env_truth_traffic_in_process_steps_per_s", lambda: traffic()[0]),
        ("env_truth_traffic_worker_steps_per_s", lambda: traffic()[1]),
        ("env_camera_steps_per_s", lambda: driving_env_rate("curvy_loop", "camera", t)),
        (
            "env_camera_traffic_steps_per_s",
            lambda: driving_env_rate("highway_traffic", "camera", t),
        ),
        ("env_latent_steps_per_s", lambda: driving_env_rate("curvy_loop", "latent", t)),
        (
            "env_latent_traffic_steps_per_s",
            lambda: driving_env_rate("highway_traffic", "latent", t),
        ),
        (
            "env_highway_racetrack_kinematics_steps_per_s",
            lambda: driving_env_rate("highway:racetrack", "kinematics", t),
        ),
        (
            "env_highway_lane_keeping_kinematics_steps_per_s",
            lambda: driving_env_rate("highway:lane-keeping", "kinematics", t),
        ),
        ("render_frames_per_s", lambda: renders()[0]),
        ("render_culled_frames_per_s", lambda: renders()[1]),
        ("encoder_images_per_s_batch1", lambda: encoder_rate(1, t)),
        ("encoder_images_per_s_batch256", lambda: encoder_rate(256, t)),
        (
            "train_pendulum_feedback_steps_per_s",
            lambda: training_rate("pendulum", ORACLE_DISCRETE.name, "truth", config.train_steps),
        ),
        (
            "train_curvy_loop_truth_feedback_steps_per_s",
            lambda: training_rate("curvy_loop", STEER_DISCRETE.name, "truth", config.train_steps),
        ),
        (
            "train_curvy_loop_latent_feedback_steps_per_s",
            lambda: training_rate("curvy_loop", STEER_DISCRETE.name, "latent", config.train_steps),
        ),
        ("reference_sb3_sac_pendulum_steps_per_s", lambda: sb3_reference_rate(config.train_steps)),
        ("reference_highway_env_lane_keeping_steps_per_s", lambda: highway_env_rate(t)),
        (
            "reference_highway_env_racetrack_steps_per_s",
            lambda: highway_env_rate(t, "racetrack-v1"),
        ),
    ]
    for name, measure in plan:
        figures[name] = _safe(measure)
        value = figures[name]
        log(f"{name:48s} {'—' if value is None else f'{value:,.0f}'}")
    if config.sweep_steps > 0:
        from hfbench.studies.trainer_perf import SWEEPS, trainer_figures

        figures.update(trainer_figures(config.sweep_steps, config.seconds, log))
        from hfbench.studies.sweep_split import split_bounds, sweep_split
        from hfbench.training.batched.sac import resolve_precision

        precision = resolve_precision("auto", torch.device("cpu"))
        split = sweep_split(config.sweep_steps, SPLIT_EVAL_EPISODES, precision)
        split.update(split_bounds(split, precision, config.seconds))
        for name, value in split.items():
            log(f"{name:48s} {value:,.3f}")
        figures.update(split)
        from hfbench.studies.load_timing import load_figures

        figures.update(load_figures(config.seconds, log))
    ratios = {}
    sb3 = figures["reference_sb3_sac_pendulum_steps_per_s"]
    highway = figures["reference_highway_env_lane_keeping_steps_per_s"]
    for name, value in figures.items():
        if value is None or name.startswith("reference"):
            continue
        reference = (
            sb3 if name.startswith("train_") else highway if name.startswith("env_") else None
        )
        if reference:
            ratios[f"{name}_vs_reference"] = value / reference
    dynamic, kinematic = (
        figures["env_truth_steps_per_s"],
        figures["env_truth_kinematic_steps_per_s"],
    )
    if dynamic and kinematic:
        ratios["env_truth_dynamic_vs_kinematic"] = dynamic / kinematic
    adapter, default = (
        figures["env_highway_racetrack_kinematics_steps_per_s"],
        figures["reference_highway_env_racetrack_steps_per_s"],
    )
    if adapter and default:
        ratios["env_highway_racetrack_vs_racetrack_v1_defaults"] = adapter / default
    here, child = (
        figures["env_truth_traffic_in_process_steps_per_s"],
        figures["env_truth_traffic_worker_steps_per_s"],
    )
    if here and child:
        ratios["env_truth_traffic_worker_vs_in_process"] = child / here
    full, culled = figures["render_frames_per_s"], figures["render_culled_frames_per_s"]
    if full and culled:
        ratios["render_culled_vs_full_scene"] = culled / full
    if config.sweep_steps > 0:
        for scenario, obs in SWEEPS:
            stem = f"sweep_{scenario}_{obs}"
            batched, reference = (
                figures[f"{stem}_batched_steps_per_s"],
                figures[f"{stem}_sb3_steps_per_s"],
            )
            if batched and reference:
                ratios[f"{stem}_batched_vs_sb3"] = batched / reference
            one_batch = figures.get(f"{stem}_batched_one_batch_steps_per_s")
            if batched and one_batch:
                ratios[f"{stem}_batched_vs_one_batch"] = batched / one_batch
    if config.sweep_steps > 0:
        from hfbench.studies.load_timing import IDEAL_LOAD_RATIO

        # Two cores shared fairly by three runnable threads: the bound beside each load ratio.
        ratios["load_ratio_ideal"] = IDEAL_LOAD_RATIO
    for name, value in ratios.items():
        log(f"{name:64s} {value:.2f}x")
    return {
        "schema_version": 1,
        "config": {
            "seconds": config.seconds,
            "train_steps": config.train_steps,
            "sweep_steps": config.sweep_steps,
            "torch_threads": 1,
        },
        "machine": machine(),
        "versions": package_versions(),
        "figures": figures,
        "ratios": ratios,
    }
