"""What a SUMO world in a process of its own costs per env step (``hfbench perf``'s
``env_truth_traffic_worker_steps_per_s``).

A batch's second and later traffic envs run their SUMO worlds in child processes
(``hfbench.scenarios.sumo.traffic_process``): every step sends the ego's pose over a pipe and
waits for the background vehicles. ``step_rates`` drives ``highway_traffic`` (truth
observation) under the LQR steering expert once with its world in this process and once
with it in a child (another env holds this process's libsumo), in alternating rounds so
that both see the same load, and times the env's steps and resets alone.
"""

from __future__ import annotations

ROUNDS = 3  # alternating rounds; each placement's best counts
SCENARIO = "highway_traffic"


def _steps_per_second(holder_first: bool, seconds: float) -> float:
    """Env steps/s over ``seconds`` of env time, the world in a child when ``holder_first``."""
    from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv
    from hfbench.studies.env_stepping import expert_driven_steps_per_second

    config = DrivingConfig(obs="truth")
    holder = None
    if holder_first:  # takes libsumo, so the measured env's world gets a process
        holder = DrivingEnv(SCENARIO, config)
        holder.reset(seed=1)
    env = DrivingEnv(SCENARIO, config)
    try:
        return expert_driven_steps_per_second(env, seconds)
    finally:
        env.close()
        if holder is not None:
            holder.close()


def step_rates(seconds: float) -> tuple[float, float]:
    """``(in this process, in a child)`` env steps/s of ``highway_traffic``, each the best
    of ``ROUNDS`` windows of ``seconds / ROUNDS`` of env time, taken in turn.

    Args:
        seconds: Env time measured per placement [s], > 0.
    """
    best = [0.0, 0.0]
    for _ in range(ROUNDS):
        for k, in_child in enumerate((False, True)):
            best[k] = max(best[k], _steps_per_second(in_child, seconds / ROUNDS))
    return best[0], best[1]
