"""Reward thresholds: measured from a distribution over seeds, checked by regression tests.

``results/thresholds.toml`` holds, per (scenario, condition, obs, budget), the minimum mean
training return (the paper's metric, averaged over the test's seeds) and the orderings the
study is about, measured on seeds 0..n-1 (a budget's ``calibration_seeds``) at the pinned
``PRECISION``; k is the number of seeds a test averages. The tests train seeds from
``TEST_FIRST_SEED`` on, disjoint from the calibration's. Each probability below is the
predictive Student-t one of ``hfbench.studies.threshold_risk``, which counts the
calibration's own uncertainty, and is written beside its entry.

- Every minimum sits where a working build's k-seed mean falls below it with the budget's
  ``false_failure`` probability. Plain SAC's is refused where it is not above the
  uniform-random policy's return.
- A feedback condition's minimum must also catch the failure the suite is for: a feedback
  path that silently stops working (the expert never acts) trains plain SAC. Where plain
  SAC's k-seed mean would reach the minimum with a probability above
  ``EXPERT_DISABLED_MAX_PASS``, the threshold is refused, with the k it would need.
- An ordering (one condition's mean above another's) is tested only where the calibration
  shows it with a two-sided Mann–Whitney p < 0.05 and a working build fails it with at most
  the budget's ``false_failure`` probability.
- The file's head sums the probabilities of the checks one default ``pytest`` run makes,
  and those of ``pytest -m regression`` (a union bound): at most ``DEFAULT_RUN_MAX_FAILURE``
  for the default run.

Re-measure with ``python -m hfbench.studies.thresholds`` (resumable; hours on 2 cores).
"""

from __future__ import annotations

import argparse
import datetime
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
from hfbench.protocol.config import PENDULUM_SCENARIO, RunConfig
from hfbench.records.run_record import load_records
from hfbench.scenarios.common.errors import UserError
from hfbench.studies import threshold_risk
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.progress import LogReporter
from hfbench.sweep.work_units import SweepOptions

THRESHOLDS_FILE = Path(__file__).resolve().parents[2] / "results" / "thresholds.toml"
CALIBRATION_SEEDS = 20  # seeds 0..19 measure a budget's thresholds unless it says otherwise
TEST_FIRST_SEED = 100  # the regression tests train seeds 100, 101, ...: never calibrated on
RANDOM_EPISODES = 20
ORDERING_MAX_P = 0.05
TRAINER = "batched"  # the default trainer, which the published sweeps use
# The batched trainer's matrix products, pinned: ``--precision auto`` is bf16 on a CPU with
# native bf16 (AMX) and fp32 elsewhere, and CI runs on either; fp32 runs everywhere, so
# the thresholds are measured and tested at fp32 whatever the CPU.
PRECISION = "fp32"
DEFAULT_RUN_MAX_FAILURE = 0.01  # one default ``pytest`` run fails a working build at most so
EXPERT_DISABLED_MAX_PASS = 0.01  # a feedback minimum a disabled expert passes more often: refused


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
        false_failure: Probability, in (0, 0.5), that a working build's k-seed mean falls
            below one of this budget's minima; each minimum is placed there.
        ci_expert_disabled: Whether the default test run also checks that this budget's
            feedback minima fail when the expert never acts (``pytest -m regression``
            always does).
        encoder: Autoencoder of the latent observation (``""`` for truth).
        vehicle: The driving car (``RunConfig.vehicle``); ignored on the pendulum.
        calibration_seeds: Seeds 0..n-1 that measure the thresholds (n), >= 2.
        baseline_test_seeds: Seeds the test averages for the baseline (plain SAC), where
            they differ from ``test_seeds``; None: ``test_seeds``.
    """

    scenario: str
    obs: str
    steps: int
    feedback_steps: int
    conditions: tuple[str, ...]
    test_seeds: int
    ci_conditions: tuple[str, ...]
    false_failure: float
    ci_expert_disabled: bool = False
    encoder: str = ""
    vehicle: str = "dynamic"
    calibration_seeds: int = CALIBRATION_SEEDS
    baseline_test_seeds: int | None = None

    def seeds_of(self, condition: str) -> int:
        """The seeds a test averages for one condition (k)."""
        if get_condition(condition).is_baseline and self.baseline_test_seeds is not None:
            return self.baseline_test_seeds
        return self.test_seeds

    @property
    def name(self) -> str:
        """The budget's name, e.g. ``curvy_loop-latent-plain-2500`` (its calibration's
        folder)."""
        encoder = f"-{self.encoder}" if self.encoder else ""
        return f"{self.scenario}-{self.obs}{encoder}-{self.steps}"

    @property
    def car(self) -> str:
        """The vehicle its thresholds file records: ``""`` on the pendulum, which has none."""
        return "" if self.scenario == PENDULUM_SCENARIO else self.vehicle

    def configs(self, seeds: int, first_seed: int = 0) -> list[RunConfig]:
        """The runs of this budget for ``seeds`` seeds from ``first_seed`` on (period 2,
        50 bins, no evaluation, the batched trainer at ``PRECISION``)."""
        encoder = ("", "")
        if self.encoder:
            from hfbench.encoders.autoencoder import encoder_identity

            encoder = encoder_identity(self.encoder)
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
                precision=PRECISION,
                vehicle=self.vehicle,
            )
            for c in self.conditions
            for s in range(first_seed, first_seed + seeds)
        ]

    def calibration_configs(self) -> list[RunConfig]:
        """The runs that measure this budget's thresholds (seeds 0..n-1)."""
        return self.configs(self.calibration_seeds)

    def test_configs(self, condition: str) -> list[RunConfig]:
        """The runs a regression test trains for one condition (seeds from
        ``TEST_FIRST_SEED``, disjoint from the calibration's)."""
        configs = self.configs(self.seeds_of(condition), TEST_FIRST_SEED)
        return [c for c in configs if c.condition == condition]


PENDULUM_CONDITIONS = tuple(c.name for c in conditions_of("pendulum"))
# k and n by the arithmetic of docs/design-notes.md ("Regression thresholds that can fail"),
# from the pilot and the previous calibration in results/thresholds_pilot.json.
BUDGETS = (
    # The default run checks all of it. The oracles lead plain SAC by about 2.5 of their own
    # stds (fp32, 30 seeds: sac 25 ± 1.8, oracle-continuous 127 ± 44, oracle-discrete
    # 137 ± 38), and plain SAC's spread is small: 3 test seeds hold each minimum at 0.1 %
    # with a disabled expert's pass below 1e-10. Planned from the bf16 spreads, a
    # calibration's own draw would leave oracle-continuous's minimum out at 20 calibration
    # seeds and 3 test seeds in about half the calibrations (simulated,
    # results/thresholds_pilot.json), hence 30. Its 6 expert-disabled runs would add about
    # 2 minutes to the default run: only ``pytest -m regression`` trains them, and the
    # default run checks the stated probability that a disabled expert passes instead.
    Budget(
        scenario="pendulum",
        obs="truth",
        steps=3000,
        feedback_steps=2000,
        conditions=PENDULUM_CONDITIONS,
        test_seeds=3,
        ci_conditions=PENDULUM_CONDITIONS,
        false_failure=0.001,
        calibration_seeds=30,
    ),
    # The window covers 5000 of the 6000 steps; only ``pytest -m regression`` trains it
    # (its runs are the suite's longest): the default run checks the driving claim in the
    # published latent mode. On the friction-limited car plain SAC's return stays negative
    # (pilot, 3 seeds: sac -52 ± 15, steer-discrete 150 ± 78): 4 test seeds would separate
    # them at 20 calibration seeds, but a calibration's own draw would leave each feedback
    # minimum out in about 1 of 6 calibrations, at 6 in 1 of 30 (simulated); on the
    # kinematic car (sac 69 ± 25, steer-discrete 166 ± 69 over 10 seeds) it took 21. The
    # fp32 calibration (20 seeds) drew that 1 in 30 for head-discrete (163.6 ± 92.1 against
    # sac -24.7 ± 34.2: a disabled expert passed its minimum at 6 test seeds with
    # probability 0.020), so the tests train 7.
    Budget(
        scenario="curvy_loop",
        obs="truth",
        steps=6000,
        feedback_steps=5000,
        conditions=(BASELINE.name, STEER_DISCRETE.name, HEAD_DISCRETE.name),
        test_seeds=7,
        ci_conditions=(),
        false_failure=0.001,
        baseline_test_seeds=10,
    ),
    # The published observation: the camera through the paper's plain autoencoder, on the
    # friction-limited car. There plain SAC's return stays negative for the whole 2500 steps
    # while the feedback's, with the expert's half of the window, is far above it but
    # spread wide (fp32, 20 seeds: sac -62 ± 12, steer-discrete 297 ± 197; the 3-seed pilot
    # gave 316 ± 116), so 6 test seeds separate them (at 5 a disabled expert would pass with
    # a probability of 0.16); on the kinematic car (10 seeds: sac 14 ± 24 against 79 ± 57)
    # it would take 88 test seeds at 20 calibration seeds. The default run trains
    # steer-discrete alone: its
    # minimum is the claim (a disabled expert passes it with a negligible probability);
    # ``pytest -m regression`` trains sac too and checks its threshold and the ordering.
    # Plain SAC's minimum must clear the random policy's return (-83 on this car), 22 below
    # its pilot mean: about 7 seeds hold it at 0.1 % and above it, and a calibration's own
    # draw leaves it out at 10 in about 1 of 5 calibrations, at 14 in 1 of 8 (simulated), so
    # its test averages 14 (truth's 10: its margin is 31).
    Budget(
        scenario="curvy_loop",
        obs="latent",
        steps=2500,
        feedback_steps=2000,
        conditions=(BASELINE.name, STEER_DISCRETE.name),
        test_seeds=6,
        ci_conditions=(STEER_DISCRETE.name,),
        false_failure=0.001,
        encoder="plain",
        baseline_test_seeds=14,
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
        # Small values keep their digits: 0.000 would read as p = 0, 0.014 hides 0.01352.
        if 0.0 < abs(value) < 0.01:
            return f"{value:.3e}"
        if abs(value) >= 1.0:
            return f"{value:.3f}"
        text = f"{value:.4g}"
        return text if "." in text or "e" in text else f"{text}.0"  # a TOML float, not an int
    if isinstance(value, str):
        return f'"{value}"'
    return str(value)


def _entry_lines(kind: str, entry: dict) -> list[str]:
    return [f"[[{kind}]]", *(f"{k} = {_toml_value(v)}" for k, v in entry.items()), ""]


@dataclass(frozen=True)
class BudgetMeasurement:
    """What one budget's calibration gives: the thresholds file's entries for it.

    Attributes:
        thresholds: The ``[[threshold]]`` entries kept, in condition order.
        orderings: The ``[[ordering]]`` entries kept.
        refusals: One comment line per condition left without a threshold, and why.
    """

    thresholds: list[dict]
    orderings: list[dict]
    refusals: list[str]

    def text(self) -> str:
        """The entries as TOML (the refusals as comments)."""
        lines = [line for refusal in self.refusals for line in (refusal, "")]
        for entry in self.thresholds:
            lines += _entry_lines("threshold", entry)
        for entry in self.orderings:
            lines += _entry_lines("ordering", entry)
        return "\n".join(lines)


def measure_budget(
    budget: Budget, returns: dict[str, list[float]], random_return: float
) -> BudgetMeasurement:
    """The thresholds and orderings of one budget from its calibration returns.

    Args:
        budget: The budget measured.
        returns: Per condition, the per-seed mean training return of the calibration seeds.
        random_return: Mean episode return of the uniform-random policy in the budget's env.
    """
    risk = budget.false_failure
    where = {
        "scenario": budget.scenario,
        "obs": budget.obs,
        "encoder": budget.encoder,
        "vehicle": budget.car,
        "precision": PRECISION,
        "steps": budget.steps,
        "feedback_steps": budget.feedback_steps,
    }
    baseline = np.asarray(returns[BASELINE.name], dtype=float)
    baseline_mean, baseline_std = float(baseline.mean()), float(baseline.std(ddof=1))
    kept = BudgetMeasurement([], [], [])
    for condition in budget.conditions:
        values = np.asarray(returns[condition], dtype=float)
        mean, std, n = float(values.mean()), float(values.std(ddof=1)), len(values)
        # A build whose expert never acts trains this condition's k seeds as plain SAC.
        k = budget.seeds_of(condition)
        minimum = threshold_risk.predictive_lower_bound(mean, std, n, k, risk)
        feedback: dict[str, object] = {}
        refusal = None
        if minimum <= random_return:
            needed = threshold_risk.seeds_above(mean, std, n, random_return, risk)
            refusal = (
                f"not above the random policy's {random_return:.1f} (test_seeds >= {needed} "
                f"would do at {n} calibration seeds)"
            )
        elif not get_condition(condition).is_baseline:
            passes = 1.0 - threshold_risk.probability_below(
                minimum, baseline_mean, baseline_std, len(baseline), k
            )
            feedback = {
                "expert_disabled_pass": passes,
                "ci_expert_disabled": budget.ci_expert_disabled,
            }
            if passes > EXPERT_DISABLED_MAX_PASS:
                needed = threshold_risk.seeds_to_separate(
                    mean, std, baseline_mean, baseline_std, n, risk, EXPERT_DISABLED_MAX_PASS
                )
                refusal = (
                    f"passed by {BASELINE.name} (an expert that never acts) with probability "
                    f"{passes:.3f} > {EXPERT_DISABLED_MAX_PASS} (test_seeds >= {needed} "
                    f"would do at {n} calibration seeds)"
                )
        if refusal is not None:
            # A threshold that fails too often or that the failure it is for could pass.
            kept.refusals.append(
                f"# {budget.name} {condition}: no threshold, the minimum {minimum:.1f} at "
                f"false-failure probability {risk} is {refusal}"
            )
            continue
        kept.thresholds.append(
            {
                **where,
                "condition": condition,
                "test_seeds": k,
                "ci": condition in budget.ci_conditions,
                "min_return": minimum,
                "false_failure": threshold_risk.probability_below(minimum, mean, std, n, k),
                **feedback,
                "random_return": random_return,
                "baseline_mean": baseline_mean,
                "baseline_std": baseline_std,
                "measured_mean": mean,
                "measured_std": std,
                "measured_seeds": n,
            }
        )
    for better in budget.conditions:
        for worse in budget.conditions:
            if better == worse or np.mean(returns[better]) <= np.mean(returns[worse]):
                continue
            p = statistics.mann_whitney_p(returns[better], returns[worse])
            b, w = np.asarray(returns[better]), np.asarray(returns[worse])
            if b.size != w.size:
                raise UserError(f"{budget.name}: {better} and {worse} have unequal seeds")
            summary = {
                "measured_better_mean": float(b.mean()),
                "measured_better_std": float(b.std(ddof=1)),
                "measured_worse_mean": float(w.mean()),
                "measured_worse_std": float(w.std(ddof=1)),
            }
            failure = threshold_risk.ordering_failure_probability(
                summary["measured_better_mean"],
                summary["measured_better_std"],
                summary["measured_worse_mean"],
                summary["measured_worse_std"],
                b.size,
                budget.seeds_of(better),
                budget.seeds_of(worse),
            )
            if not (p < ORDERING_MAX_P and failure <= risk):
                continue
            kept.orderings.append(
                {
                    **where,
                    "ci": {better, worse} <= set(budget.ci_conditions),
                    "better": better,
                    "worse": worse,
                    "better_test_seeds": budget.seeds_of(better),
                    "worse_test_seeds": budget.seeds_of(worse),
                    "false_failure": failure,
                    **summary,
                    "measured_seeds": b.size,
                    "mann_whitney_p": p,
                }
            )
    return kept


def budget_text(budget: Budget, returns: dict[str, list[float]], random_return: float) -> str:
    """:func:`measure_budget` as the thresholds file's TOML."""
    return measure_budget(budget, returns, random_return).text()


def run_false_failure(document: dict, *, default_run: bool) -> float:
    """Upper bound (the union bound over its checks) on the probability that one test run
    fails a working build: the default ``pytest`` run (``default_run``) or ``pytest -m
    regression`` (every check).

    A check's false failure: a threshold's ``false_failure`` and an ordering's, and, for
    the expert-disabled test (``tests/benchmark/studies/test_regression_power.py``), which
    fails where a feedback minimum is passed with the expert disabled, each feedback
    threshold's ``expert_disabled_pass``.

    Args:
        document: A thresholds file as :func:`load_thresholds` reads it.
        default_run: True for the default run's checks (entries with ``ci``, expert-disabled
            checks with ``ci_expert_disabled``), False for all.
    """
    total = 0.0
    for entry in [*document.get("threshold", []), *document.get("ordering", [])]:
        if entry["ci"] or not default_run:
            total += entry["false_failure"]
    for entry in document.get("threshold", []):
        if "expert_disabled_pass" in entry and (entry["ci_expert_disabled"] or not default_run):
            total += entry["expert_disabled_pass"]
    return total


def _header(document: dict) -> list[str]:
    calibration = sorted({b.calibration_seeds for b in BUDGETS})
    return [
        "# Reward thresholds of the regression tests (tests/benchmark/studies/test_regression.py).",
        f"# Measured {datetime.date.today().isoformat()} by: python -m hfbench.studies.thresholds",
        "# Per-seed mean training return over each budget's calibration seeds 0..measured_seeds-1",
        f"# ({', '.join(map(str, calibration))}); the tests train test_seeds seeds from "
        f"{TEST_FIRST_SEED} on (disjoint).",
        "# Probabilities are predictive Student-t ones (hfbench.studies.threshold_risk): a new",
        "# k-seed mean differs from an n-seed calibration mean by t_{n-1} s sqrt(1/k + 1/n).",
        "# min_return: where a working build's k-seed mean falls below it with probability",
        "# false_failure. expert_disabled_pass: the probability that a build whose expert never",
        "# acts (it trains sac, whose law baseline_mean and baseline_std give) passes a feedback",
        f"# minimum (refused above {EXPERT_DISABLED_MAX_PASS}). Orderings: Mann-Whitney p < "
        f"{ORDERING_MAX_P} and a false_failure",
        "# at most the budget's. The totals sum (a union bound) every check of one run, the",
        "# expert-disabled test's (expert_disabled_pass) included: at most "
        f"{DEFAULT_RUN_MAX_FAILURE} for the default run.",
        f"# Trainer: {TRAINER}, precision {PRECISION} on every CPU. Regenerate, never edit.",
        "",
        f'trainer = "{TRAINER}"',
        f'precision = "{PRECISION}"',
        f"false_failure_default_run = {_toml_value(run_false_failure(document, default_run=True))}",
        "false_failure_regression_run = "
        f"{_toml_value(run_false_failure(document, default_run=False))}",
        "",
    ]


def thresholds_text(measurements: list[BudgetMeasurement]) -> str:
    """The whole thresholds file: the header with the run totals, then every budget's
    entries."""
    document = {
        "threshold": [e for m in measurements for e in m.thresholds],
        "ordering": [e for m in measurements for e in m.orderings],
    }
    return "\n".join([*_header(document), *(m.text() for m in measurements)])


def train_budget(budget: Budget, out_root: Path) -> Path:
    """Train (or resume) a budget's calibration runs; returns their sweep folder."""
    folder = out_root / budget.name
    run_sweep(budget.calibration_configs(), folder, SweepOptions(workers=1), LogReporter())
    return folder


def measure(out_root: Path) -> str:
    """Train every budget at its calibration seeds and return the thresholds file text."""
    measurements = []
    for budget in BUDGETS:
        folder = train_budget(budget, out_root)
        configs = budget.calibration_configs()
        returns = per_seed_returns(folder, configs)
        missing = len(configs) - sum(len(r) for r in returns.values())
        if missing:
            raise UserError(f"{budget.name}: {missing} calibration runs did not finish")
        measurements.append(measure_budget(budget, returns, random_policy_return(configs[0])))
    return thresholds_text(measurements)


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
    """Measure every budget and write ``results/thresholds.toml`` (or, with
    ``--train-only``, train some budgets' calibration runs and write nothing)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/runs/thresholds"))
    parser.add_argument(
        "--train-only",
        action="append",
        choices=[b.name for b in BUDGETS],
        help="train (or resume) this budget's calibration runs only; repeatable",
    )
    args = parser.parse_args()
    if args.train_only:
        for budget in BUDGETS:
            if budget.name in args.train_only:
                train_budget(budget, args.out)
        return
    text = measure(args.out)
    THRESHOLDS_FILE.write_text(text)
    print(f"wrote {THRESHOLDS_FILE}")


if __name__ == "__main__":
    main()
