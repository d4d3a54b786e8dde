"""Does each simulated-human level still balance the pendulum? With the expert acting alone.

``python -m hfbench.studies.pendulum_levels [FILE]`` writes the figures behind
docs/design-notes.md, "Simulated humans as imperfect as people" (the pendulum): for each
shipped level, and for the literature's values the levels could not keep, the fraction of
episodes (seeds 0-9, the trainer's reset and expert-noise seeds) in which the level's
pendulum expert, acting on every step, keeps the pole up to the 1000-step limit, and the
episode lengths. The ``plain-LQR`` rows put the published LQR (not the predictive one)
behind the hand, to show why the expert predicts over its own delay. Each row also has the
hand's output std at constant commands 0 and 1 (``steady_std``; a 50-bin width is 0.12).
"""

from __future__ import annotations

import sys
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np

from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR
from hfbench.oracles.experts.expert import Expert, OracleExpert
from hfbench.oracles.experts.pendulum_expert import make_pendulum_expert
from hfbench.oracles.human_model.levels import LEVELS, load_level
from hfbench.oracles.human_model.pendulum_hand import PendulumHand, PendulumHandConfig
from hfbench.protocol.seeds import expert_rng
from hfbench.records.provenance import provenance
from hfbench.scenarios.envs.pendulum import PENDULUM_MAX_STEPS, make_pendulum_env
from hfbench.scenarios.envs.unwrapped import mujoco_env
from hfbench.studies.study_output import write_result

SEEDS = tuple(range(10))
STEADY_COMMANDS = (0.0, 1.0)  # constant commands whose output std a row records


@dataclass(frozen=True)
class Balance:
    """How often an expert keeps the pole up, acting on every step.

    Attributes:
        balanced_fraction: Episodes that reach the step limit without the pole falling, in
            [0, 1].
        lengths: Each episode's length [steps], seed order.
    """

    balanced_fraction: float
    lengths: tuple[int, ...]


class _PlainLQRByHand:
    """The published LQR, unaware of the hand's delay and lag, behind the hand."""

    def __init__(self, env: Any, config: PendulumHandConfig) -> None:
        self.lqr = PendulumLQR(env)
        self.hand = PendulumHand(config, mujoco_env(env).dt, self.lqr.low[0], self.lqr.high[0])

    def reset(self, rng: np.random.Generator) -> None:
        self.hand.reset(rng)

    def observe(self, env: Any) -> None:
        self.act(env)

    def act(self, env: Any) -> np.ndarray:
        return np.array([self.hand(float(self.lqr(env)[0]))])


def balance(
    expert_of: Any, seeds: tuple[int, ...] = SEEDS, steps: int = PENDULUM_MAX_STEPS
) -> Balance:
    """Episodes of ``expert_of(env)`` acting alone on every step, one per seed.

    Args:
        expert_of: Builds the expert for the env.
        seeds: Reset seeds; the expert's generator is the trainer's for that seed.
        steps: Episode step limit, 1..1000.
    """
    env = make_pendulum_env(max_episode_steps=steps)
    expert: Expert = expert_of(env)
    lengths, balanced = [], 0
    for seed in seeds:
        env.reset(seed=seed)
        expert.reset(expert_rng(seed))
        length, fell, truncated = 0, False, False
        while not (fell or truncated):
            action = np.asarray(expert.act(env), dtype=np.float32)
            _, _, fell, truncated, _ = env.step(action)
            length += 1
        lengths.append(length)
        balanced += not fell
    env.close()
    return Balance(balanced / len(seeds), tuple(lengths))


def steady_std(config: PendulumHandConfig, command: float, dt: float = 0.04) -> float:
    """Std of the hand's output for a constant command (action units): 20 episodes of 500
    steps, the first 50 of each (delay and lag filling) dropped, generators seeded 0-19."""
    hand = PendulumHand(config, dt, -3.0, 3.0)
    outputs = []
    for episode in range(20):
        hand.reset(np.random.default_rng(episode))
        outputs.append([hand(command) for _ in range(500)][50:])
    return float(np.std(outputs))


def _row(config: PendulumHandConfig, plain: bool = False) -> dict[str, Any]:
    if plain:
        result = balance(lambda env: _PlainLQRByHand(env, config))
    elif config.is_ideal:
        result = balance(lambda env: OracleExpert(PendulumLQR(env)))
    else:
        result = balance(lambda env: make_pendulum_expert(env, config))
    noise = {f"{u:g}": steady_std(config, u) for u in STEADY_COMMANDS}
    return {"hand": asdict(config), **asdict(result), "steady_std": noise}


def measure() -> dict[str, Any]:
    """Each level's balance, and the literature values the levels could not keep."""
    typical = load_level("typical").pendulum
    levels = {name: _row(load_level(name).pendulum) for name in LEVELS}
    literature = {
        "typical, delay 0.2 s": _row(replace(typical, delay=0.2)),
        "typical, delay 0.25 s": _row(replace(typical, delay=0.25)),
        "novice, delay 0.16 s": _row(replace(load_level("novice").pendulum, delay=0.16)),
        "typical, corrections every 0.08 s": _row(replace(typical, hold=0.08)),
        "plain-LQR, delay 0.08 s": _row(PendulumHandConfig(delay=0.08), plain=True),
        "plain-LQR, delay 0.04 s, lag 0.1 s": _row(
            PendulumHandConfig(delay=0.04, lag=0.1), plain=True
        ),
        "plain-LQR, corrections every 0.12 s": _row(PendulumHandConfig(hold=0.12), plain=True),
    }
    return {
        "what": "fraction of pendulum episodes (seeds 0-9, 1000-step limit) the level's "
        "expert balances, acting on every step",
        "seeds": list(SEEDS),
        "step_limit": PENDULUM_MAX_STEPS,
        "levels": levels,
        "literature_values": literature,
        "provenance": provenance(),
    }


def main(argv: list[str]) -> int:
    """Measure and write the result (``argv[0]``) or print it."""
    return write_result(measure(), argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
