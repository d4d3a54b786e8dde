"""Reward thresholds: measured from a distribution over seeds, checked by regression tests.

``results/thresholds.toml`` holds, per (scenario, condition, obs, budget), the minimum mean
training return (the paper's metric, averaged over the test's seeds) and the orderings the
study is about, measured on the ``CALIBRATION_SEEDS``; k is the number of seeds a test
averages, and SE = std / sqrt(k) the standard error of a k-seed mean. The tests train seeds
from ``TEST_FIRST_SEED`` on, disjoint from the calibration's.

- Plain SAC's minimum is ``mean - 3 SE``: a correct build falls below it rarely. It is
  refused where it is not above the uniform-random policy's return.
- A feedback condition's minimum must also catch the failure the suite is for: a feedback
  path that silently stops working (the expert never acts) trains plain SAC. Its minimum
  sits midway between its own ``mean - 3 SE`` and plain SAC's ``mean + 3 SE``, so that a
  correct build and a build whose expert never acts are each misjudged rarely; where the
  first is not above the second the threshold is refused, with the k it would need.
- An ordering (one condition's mean above another's) is tested only where the calibration
  shows it with a two-sided Mann–Whitney p < 0.05 and a gap of at least three standard
  errors of the test's k-seed difference, so that a correct build fails it rarely.

Re-measure with ``python -m hfbench.studies.thresholds`` (about 30 minutes on 2 cores).
"""

from __future__ import annotations

import argparse
import datetime
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from hfbench.analysis import statistics
from hfbench.protocol.builders import make_env
from hfbench.protocol.conditions import (
    BASELINE,
    HEAD_DISCRETE,
    STEER_DISCRETE,
    conditions_of,
    get_condition,
)
from hfbench.protocol.config import RunConfig
from hfbench.records.run_record import load_records
from hfbench.scenarios.common.errors import UserError
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.progress import LogReporter
from hfbench.sweep.work_units import SweepOptions

THRESHOLDS_FILE = Path(__file__).resolve().parents[2] / "results" / "thresholds.toml"
CALIBRATION_SEEDS = 10  # seeds 0..9 measure the thresholds
TEST_FIRST_SEED = 100  # the regression tests train seeds 100, 101, ...: never calibrated on
RANDOM_EPISODES = 20
STANDARD_ERRORS = 3.0
ORDERING_MAX_P = 0.05
TRAINER = "batched"  # the default trainer, which the published sweeps use


@dataclass(frozen=True)
class Budget:
    """One protocol the regression tests train at.

    Attributes:
        scenario: Scenario name.
        obs: Observation mode.
        steps: Training budget [env steps].
        feedback_steps: Feedback window [env steps].
        conditions: Conditions trained (the baseline among them).
        test_seeds: Seeds the regression test averages (k), >= 1.
        ci_conditions: Conditions checked in the default test run; the others only with
            ``pytest -m regression``.
        encoder: Autoencoder of the latent observation (``""`` for truth).
        vehicle: The driving car the thresholds were calibrated on (``RunConfig.vehicle``):
            the committed calibration is the kinematic car's; ignored on the pendulum.
    """

    scenario: str
    obs: str
    steps: int
    feedback_steps: int
    conditions: tuple[str, ...]
    test_seeds: int
    ci_conditions: tuple[str, ...]
    encoder: str = ""
    vehicle: str = "kinematic"

    def configs(self, seeds: int, first_seed: int = 0) -> list[RunConfig]:
        """The runs of this budget for ``seeds`` seeds from ``first_seed`` on (period 2,
        50 bins, no evaluation, the batched trainer at this machine's precision)."""
        from hfbench.training.batched.sac import resolve_device, resolve_precision

        encoder = ("", "")
        if self.encoder:
            from hfbench.encoders.autoencoder import encoder_identity

            encoder = encoder_identity(self.encoder)
        precision = resolve_precision("auto", resolve_device("cpu"))
        return [
            RunConfig(
                scenario=self.scenario,
                condition=c,
                seed=s,
                steps=self.steps,
                feedback_steps=self.feedback_steps,
                obs=self.obs,
                eval_episodes=0,
                encoder=encoder[0],
                encoder_sha256=encoder[1],
                trainer=TRAINER,
                precision=precision,
                vehicle=self.vehicle,
            )
            for c in self.conditions
            for s in range(first_seed, first_seed + seeds)
        ]

    def test_configs(self, condition: str) -> list[RunConfig]:
        """The runs a regression test trains for one condition (seeds from
        ``TEST_FIRST_SEED``, disjoint from the calibration's)."""
        configs = self.configs(self.test_seeds, TEST_FIRST_SEED)
        return [c for c in configs if c.condition == condition]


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
    ),
    # The window covers 5000 of the 6000 steps: the feedback conditions' paper metric
    # leads sac's by about one std of their seeds; telling a working expert from one that
    # never acts at 3 SE on each side takes 9 seeds (``seeds_to_separate``). Its 18 runs
    # took about 5.5 of the default suite's 23 minutes, so only ``pytest -m regression``
    # trains it: the default run checks the driving claims in the published latent mode.
    Budget(
        scenario="curvy_loop",
        obs="truth",
        steps=6000,
        feedback_steps=5000,
        conditions=(BASELINE.name, STEER_DISCRETE.name, HEAD_DISCRETE.name),
        test_seeds=9,
        ci_conditions=(),
    ),
    # The published observation: the camera through the paper's plain autoencoder. At 4000
    # steps plain SAC already drives laps in the latent mode (2026-12-12, 10 seeds: sac
    # 93 ± 40, steer-discrete 161 ± 93); at 2500 (sac 14 ± 24, steer-discrete 79 ± 57)
    # 14 test seeds separate them at 3 SE on each side. The default run trains steer-discrete
    # alone: its threshold, above sac's mean + 3 SE, is the claim (an expert that never acts
    # fails it), and the 14 sac runs it would add cost about 3 minutes; ``pytest -m
    # regression`` trains sac too and checks its threshold and the ordering. (Shorter
    # budgets separate worse: at 2000 steps, all in the window, 10 seeds gave sac -12 ± 18
    # and steer-discrete 5 ± 35, which would need 85 test seeds.)
    Budget(
        scenario="curvy_loop",
        obs="latent",
        steps=2500,
        feedback_steps=2000,
        conditions=(BASELINE.name, STEER_DISCRETE.name),
        test_seeds=14,
        ci_conditions=(STEER_DISCRETE.name,),
        encoder="plain",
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


def per_seed_returns(folder: Path, configs: list[RunConfig]) -> dict[str, list[float]]:
    """Per-seed mean training return of each condition among the runs of ``configs`` in a
    sweep folder (other run files there are left out), seeds in order."""
    wanted = {c.run_id() for c in configs}
    records = [r for r in load_records([folder]) if r.run_id in wanted]
    returns: dict[str, list[float]] = {}
    for run in sorted(records, key=lambda r: r.seed):
        mean_return = run.summary.train_mean_return
        if mean_return is None:
            raise UserError(f"run {run.run_id} finished no training episode: it has no return")
        returns.setdefault(run.condition, []).append(mean_return)
    return returns


def _toml_value(value: object) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        # Small p-values keep their digits: 0.000 would read as p = 0.
        return f"{value:.3e}" if 0.0 < abs(value) < 0.01 else f"{value:.3f}"
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def ordering_gap_in_standard_errors(
    better: list[float] | np.ndarray, worse: list[float] | np.ndarray, test_seeds: int
) -> float:
    """The calibrated gap of two conditions' means in standard errors of the difference of
    two ``test_seeds``-seed means (pooled per-seed std); 0 when there is no spread."""
    b, w = np.asarray(better, dtype=float), np.asarray(worse, dtype=float)
    pooled = math.sqrt((b.var(ddof=1) + w.var(ddof=1)) / 2.0)
    if pooled == 0.0:
        return math.inf if b.mean() > w.mean() else 0.0
    return float((b.mean() - w.mean()) / (pooled * math.sqrt(2.0 / test_seeds)))


def seeds_to_separate(
    mean: float, std: float, baseline_mean: float, baseline_std: float
) -> int | float:
    """The fewest test seeds k at which a condition's ``mean - 3 std / sqrt(k)`` lies above
    the baseline's ``mean + 3 std / sqrt(k)`` (returns in the same units); ``math.inf``
    where its mean is not above the baseline's."""
    if mean <= baseline_mean:
        return math.inf
    root = STANDARD_ERRORS * (std + baseline_std) / (mean - baseline_mean)
    k = max(1, math.ceil(root**2))
    while mean - STANDARD_ERRORS * std / math.sqrt(k) <= (
        baseline_mean + STANDARD_ERRORS * baseline_std / math.sqrt(k)
    ):
        k += 1  # ceil of a float square can land on the boundary itself
    return k


def _entry_lines(kind: str, entry: dict) -> list[str]:
    return [f"[[{kind}]]", *(f"{k} = {_toml_value(v)}" for k, v in entry.items()), ""]


def budget_text(budget: Budget, returns: dict[str, list[float]], random_return: float) -> str:
    """The thresholds and orderings of one budget from its calibration returns.

    Args:
        budget: The budget measured.
        returns: Per condition, the per-seed mean training return of the calibration seeds.
        random_return: Mean episode return of the uniform-random policy in the budget's env.
    """
    lines: list[str] = []
    where = {
        "scenario": budget.scenario,
        "obs": budget.obs,
        "encoder": budget.encoder,
        "steps": budget.steps,
        "feedback_steps": budget.feedback_steps,
        "test_seeds": budget.test_seeds,
    }
    baseline = np.asarray(returns[BASELINE.name], dtype=float)
    baseline_mean, baseline_std = float(baseline.mean()), float(baseline.std(ddof=1))
    baseline_upper = baseline_mean + STANDARD_ERRORS * baseline_std / math.sqrt(budget.test_seeds)
    for condition in budget.conditions:
        values = np.asarray(returns[condition], dtype=float)
        mean, std = float(values.mean()), float(values.std(ddof=1))
        lower = mean - STANDARD_ERRORS * std / math.sqrt(budget.test_seeds)
        minimum, refusal = lower, None
        if lower <= random_return:
            refusal = f"not above the random policy's {random_return:.1f}"
        elif not get_condition(condition).is_baseline:
            if lower <= baseline_upper:
                needed = seeds_to_separate(mean, std, baseline_mean, baseline_std)
                refusal = (
                    f"not above {BASELINE.name}'s mean + 3 SE, {baseline_upper:.1f} "
                    f"(separating them needs test_seeds >= {needed})"
                )
            minimum = (lower + baseline_upper) / 2.0
        if refusal is not None:
            # A threshold that the failure it is for could pass: leave it out, say so.
            lines += [
                f"# {budget.scenario} {budget.obs} {condition}: no threshold, mean - 3 SE = "
                f"{lower:.1f} is {refusal}",
                "",
            ]
            continue
        entry = {
            **where,
            "condition": condition,
            "ci": condition in budget.ci_conditions,
            "min_return": minimum,
            "random_return": random_return,
            "baseline_mean": baseline_mean,
            "baseline_upper": baseline_upper,
            "measured_mean": mean,
            "measured_std": std,
            "measured_seeds": len(values),
        }
        lines += _entry_lines("threshold", entry)
    for better in budget.conditions:
        for worse in budget.conditions:
            if better == worse or np.mean(returns[better]) <= np.mean(returns[worse]):
                continue
            p = statistics.mann_whitney_p(returns[better], returns[worse])
            gap = ordering_gap_in_standard_errors(
                returns[better], returns[worse], budget.test_seeds
            )
            if not (p < ORDERING_MAX_P and gap >= STANDARD_ERRORS):
                continue
            entry = {
                **where,
                "ci": {better, worse} <= set(budget.ci_conditions),
                "better": better,
                "worse": worse,
                "measured_better_mean": float(np.mean(returns[better])),
                "measured_worse_mean": float(np.mean(returns[worse])),
                "mann_whitney_p": p,
                "gap_standard_errors": gap,
            }
            lines += _entry_lines("ordering", entry)
    return "\n".join(lines)


def measure(out_root: Path) -> str:
    """Train every budget at the calibration seeds and return the thresholds file text."""
    today = datetime.date.today().isoformat()
    lines = [
        "# Reward thresholds of the regression tests (tests/benchmark/studies/test_regression.py).",
        f"# Measured {today} by: python -m hfbench.studies.thresholds",
        "# Per-seed mean training return over the calibration seeds "
        f"0..{CALIBRATION_SEEDS - 1}; the tests",
        f"# train seeds {TEST_FIRST_SEED}.. (disjoint). SE = std / sqrt(test_seeds). sac: "
        f"min_return = mean - {STANDARD_ERRORS:g} SE.",
        f"# A feedback condition: min_return = midway between its mean - {STANDARD_ERRORS:g} SE "
        f"and baseline_upper = sac's mean + {STANDARD_ERRORS:g} SE",
        "# (a build whose expert never acts trains sac). random_return = uniform-random "
        "policy, same env. Orderings:",
        f"# Mann-Whitney p < {ORDERING_MAX_P} and a gap >= {STANDARD_ERRORS:g} standard errors of "
        "the test's difference.",
        f"# Trainer: {TRAINER}. Regenerate, never edit by hand.",
        "",
    ]
    for budget in BUDGETS:
        name = f"{budget.scenario}-{budget.obs}{'-' + budget.encoder if budget.encoder else ''}"
        folder = out_root / f"{name}-{budget.steps}"
        configs = budget.configs(CALIBRATION_SEEDS)
        run_sweep(configs, folder, SweepOptions(workers=1), LogReporter())
        returns = per_seed_returns(folder, configs)
        random_return = random_policy_return(configs[0])
        lines.append(budget_text(budget, returns, random_return))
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
        if (budget.scenario, budget.obs, budget.encoder, budget.steps) == (
            entry["scenario"],
            entry["obs"],
            entry.get("encoder", ""),
            entry["steps"],
        ):
            return budget
    raise KeyError(f"no budget for {entry}")


def main() -> None:
    """Measure every budget and write ``results/thresholds.toml``."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/runs/thresholds"))
    args = parser.parse_args()
    text = measure(args.out)
    THRESHOLDS_FILE.write_text(text)
    print(f"wrote {THRESHOLDS_FILE}")


if __name__ == "__main__":
    main()
