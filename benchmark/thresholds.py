"""Reward thresholds: measured from a distribution over seeds, checked by regression tests.

``results/thresholds.toml`` holds, per (scenario, condition, obs, budget), the minimum mean
episode return (the paper's metric, averaged over the test's seeds) and the orderings the
study is about. Each minimum is ``mean - 3 * std / sqrt(k)`` of the per-seed returns of
``MEASURE_SEEDS`` seeds, where k is the number of seeds the test averages: the test fails
when the average of its k seeds falls more than three standard errors below the measured
mean. Beside each threshold the file keeps the uniform-random policy's return; a threshold
at or below it could not catch a broken learner, and the measurement refuses it.

Re-measure with ``python -m hfbench.thresholds`` (about 30 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import datetime
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hfbench.conditions import (
    BASELINE,
    HEAD_DISCRETE,
    ORACLE_CONTINUOUS,
    ORACLE_DISCRETE,
    STEER_DISCRETE,
    conditions_of,
)
from hfbench.config import RunConfig
from hfbench.progress import LogReporter
from hfbench.records import load_records
from hfbench.run_setup import make_env
from hfbench.runner import run_sweep
from hfbench.sweep import SweepOptions

THRESHOLDS_FILE = Path(__file__).resolve().parent.parent / "results" / "thresholds.toml"
MEASURE_SEEDS = 10
RANDOM_EPISODES = 20
STANDARD_ERRORS = 3.0


@dataclass(frozen=True)
class Budget:
    """One protocol the regression tests train at.

    Attributes:
        scenario: Scenario name.
        obs: Observation mode.
        steps: Training budget [env steps].
        feedback_steps: Feedback window [env steps].
        conditions: Conditions trained; the first pair of ``orderings`` compares two of them.
        test_seeds: Seeds the regression test averages (k), >= 1.
        ci_conditions: Conditions checked in the default test run; the others only with
            ``pytest -m regression``.
        orderings: (better, worse) condition pairs: mean return of better > worse.
    """

    scenario: str
    obs: str
    steps: int
    feedback_steps: int
    conditions: tuple[str, ...]
    test_seeds: int
    ci_conditions: tuple[str, ...]
    orderings: tuple[tuple[str, str], ...]

    def configs(self, seeds: int, first_seed: int = 0) -> list[RunConfig]:
        """The runs of this budget for ``seeds`` seeds from ``first_seed`` on (period 2,
        50 bins, no evaluation)."""
        return [
            RunConfig(
                scenario=self.scenario,
                condition=c,
                seed=s,
                steps=self.steps,
                feedback_steps=self.feedback_steps,
                obs=self.obs,
                eval_episodes=0,
            )
            for c in self.conditions
            for s in range(first_seed, first_seed + seeds)
        ]


PENDULUM_CONDITIONS = tuple(c.name for c in conditions_of("pendulum"))
BUDGETS = (
    Budget(
        scenario="pendulum",
        obs="truth",
        steps=3000,
        feedback_steps=2000,
        conditions=PENDULUM_CONDITIONS,
        test_seeds=2,
        ci_conditions=PENDULUM_CONDITIONS,
        orderings=((ORACLE_DISCRETE.name, BASELINE.name), (ORACLE_CONTINUOUS.name, BASELINE.name)),
    ),
    Budget(
        scenario="curvy_loop",
        obs="truth",
        steps=6000,
        feedback_steps=5000,
        conditions=(BASELINE.name, STEER_DISCRETE.name, HEAD_DISCRETE.name),
        test_seeds=2,
        ci_conditions=(BASELINE.name, STEER_DISCRETE.name),
        orderings=((STEER_DISCRETE.name, BASELINE.name), (HEAD_DISCRETE.name, BASELINE.name)),
    ),
)


def random_policy_return(config: RunConfig, episodes: int = RANDOM_EPISODES) -> float:
    """Mean episode return of uniformly random actions in the run's env (seeded)."""
    env = make_env(config)
    env.action_space.seed(config.seed)
    total = 0.0
    for episode in range(episodes):
        env.reset(seed=config.seed * 1000 + episode)
        done = False
        while not done:
            _, reward, terminated, truncated, _ = env.step(env.action_space.sample())
            total += float(reward)
            done = terminated or truncated
    env.close()
    return total / episodes


def per_seed_returns(folder: Path) -> dict[str, list[float]]:
    """Per-seed mean training return of each condition in a sweep folder."""
    returns: dict[str, list[float]] = {}
    for run in load_records([folder]):
        returns.setdefault(run.condition, []).append(run.summary.train_mean_return)
    return returns


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return f"{value:.3f}"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def measure(out_root: Path, workers: int | None = None) -> str:
    """Train every budget at ``MEASURE_SEEDS`` seeds and return the thresholds file text.

    A condition whose threshold would not sit above the random policy's return gets no
    threshold (a comment says why); its orderings are still checked.
    """
    today = datetime.date.today().isoformat()
    lines = [
        "# Reward thresholds of the regression tests (tests/test_regression.py).",
        f"# Measured {today} by: python -m hfbench.thresholds --out {out_root}",
        f"# min_return = mean - {STANDARD_ERRORS:g} * std / sqrt(test_seeds) of the per-seed mean",
        f"# training return over {MEASURE_SEEDS} seeds (seeds 0..{MEASURE_SEEDS - 1});",
        "# random_return = uniform-random policy, same env. Regenerate, never edit by hand.",
        '# Calibrated with the sb3 trainer (RunConfig.trainer = "sb3"), which the regression '
        "tests use.",
        "",
    ]
    for budget in BUDGETS:
        folder = out_root / f"{budget.scenario}-{budget.obs}-{budget.steps}"
        run_sweep(
            budget.configs(MEASURE_SEEDS), folder, SweepOptions(workers=workers), LogReporter()
        )
        returns = per_seed_returns(folder)
        random_return = random_policy_return(budget.configs(1)[0])
        for condition in budget.conditions:
            values = np.asarray(returns[condition])
            mean, std = float(values.mean()), float(values.std(ddof=1))
            minimum = mean - STANDARD_ERRORS * std / math.sqrt(budget.test_seeds)
            if minimum <= random_return:
                # A threshold at or below random play could not fail: leave it out, say so.
                lines.append(
                    f"# {budget.scenario} {condition}: no threshold, mean - 3 SE = "
                    f"{minimum:.1f} is not above the random policy's {random_return:.1f}"
                )
                lines.append("")
                continue
            entry = {
                "scenario": budget.scenario,
                "condition": condition,
                "obs": budget.obs,
                "steps": budget.steps,
                "feedback_steps": budget.feedback_steps,
                "test_seeds": budget.test_seeds,
                "ci": condition in budget.ci_conditions,
                "min_return": minimum,
                "random_return": random_return,
                "measured_mean": mean,
                "measured_std": std,
                "measured_seeds": MEASURE_SEEDS,
            }
            lines.append("[[threshold]]")
            lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
            lines.append("")
        for better, worse in budget.orderings:
            lines.append("[[ordering]]")
            entry = {
                "scenario": budget.scenario,
                "obs": budget.obs,
                "steps": budget.steps,
                "feedback_steps": budget.feedback_steps,
                "test_seeds": budget.test_seeds,
                "ci": {better, worse} <= set(budget.ci_conditions),
                "better": better,
                "worse": worse,
                "measured_better_mean": float(np.mean(returns[better])),
                "measured_worse_mean": float(np.mean(returns[worse])),
            }
            lines += [f"{k} = {_toml_value(v)}" for k, v in entry.items()]
            lines.append("")
    return "\n".join(lines)


def load_thresholds(path: Path = THRESHOLDS_FILE) -> dict:
    """The thresholds file as a dict with ``threshold`` and ``ordering`` lists."""
    return tomllib.loads(path.read_text())


def threshold_failure(entry: dict, returns: list[float]) -> str | None:
    """Why per-seed returns fail a threshold entry, or None where they pass.

    Args:
        entry: A ``[[threshold]]`` entry of the thresholds file.
        returns: Per-seed mean training returns of the entry's condition at its budget.
    """
    mean = float(np.mean(returns))
    if mean >= entry["min_return"]:
        return None
    return (
        f"{entry['scenario']} {entry['condition']}: mean return {mean:.1f} over "
        f"{len(returns)} seeds below the threshold {entry['min_return']:.1f} "
        f"(measured {entry['measured_mean']:.1f} ± {entry['measured_std']:.1f})"
    )


def budget_of(entry: dict) -> Budget:
    """The budget a threshold or ordering entry was measured at."""
    for budget in BUDGETS:
        if (budget.scenario, budget.obs, budget.steps) == (
            entry["scenario"],
            entry["obs"],
            entry["steps"],
        ):
            return budget
    raise KeyError(f"no budget for {entry}")


def main() -> None:
    """Measure every budget and write ``results/thresholds.toml``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/runs/thresholds"))
    parser.add_argument("--workers", type=int, default=None)
    args = parser.parse_args()
    text = measure(args.out, args.workers)
    THRESHOLDS_FILE.write_text(text)
    print(f"wrote {THRESHOLDS_FILE}")


if __name__ == "__main__":
    main()
