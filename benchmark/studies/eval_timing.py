"""Evaluation wall time of a batch, run by run against all runs together, in one process.

``python -m hfbench.studies.eval_timing [FILE]`` writes the figures behind
docs/design-notes.md, "Batched evaluation": for each case (a pendulum batch of 6 runs with
10 evaluation episodes each, a ``curvy_loop`` truth batch of 4 runs with 3) it trains the
batch briefly with the batched trainer, then evaluates the trained policies both ways, in
turn, ``REPEATS`` rounds: run by run as before (``hfbench.training.evaluation.evaluate`` of
each run's SB3 policy, SB3's ``evaluate_policy``) and all together
(``hfbench.training.batched.evaluation.evaluate_batch``). A way's figure is its best round,
so a load that comes and goes slows both alike; every round also checks that both give the
same evaluations, exactly. The SB3 models (needed for the policy files either way) are built
before the clock starts.
"""

from __future__ import annotations

import sys
import time
from typing import Any

from hfbench.protocol.conditions import ORACLE_DISCRETE, SAC, STEER_DISCRETE
from hfbench.protocol.config import RunConfig
from hfbench.records.provenance import provenance
from hfbench.studies.study_output import write_result
from hfbench.sweep.batched_units import policy_state, sb3_model
from hfbench.training.batched.evaluation import evaluate_batch
from hfbench.training.batched.trainer import BatchTrainer
from hfbench.training.evaluation import evaluate

REPEATS = 3  # best of: the machine is shared
THREADS = 1  # torch threads of training and evaluation
# (scenario, conditions, seeds per condition, training steps, evaluation episodes)
CASES = (
    ("pendulum", (SAC.name, ORACLE_DISCRETE.name), 3, 2000, 10),
    ("curvy_loop", (SAC.name, STEER_DISCRETE.name), 2, 1000, 3),
)


def case_configs(
    scenario: str, conditions: tuple[str, ...], seeds: int, steps: int, episodes: int
) -> list[RunConfig]:
    """The runs of one case (truth observations, the default, on the driving scenario)."""
    return [
        RunConfig(
            scenario=scenario, condition=condition, seed=seed, steps=steps, eval_episodes=episodes
        )
        for condition in conditions
        for seed in range(seeds)
    ]


def measure_case(configs: list[RunConfig]) -> dict[str, Any]:
    """Train the batch, then time both evaluations of it [s] and compare them."""
    # One torch thread: on a shared machine a second one spins waiting for a busy core.
    trainer = BatchTrainer(configs, threads=THREADS)
    start = time.perf_counter()
    trainer.train()
    train_seconds = time.perf_counter() - start
    print(f"{configs[0].scenario}: trained in {train_seconds:.0f} s", file=sys.stderr, flush=True)
    indices = range(len(configs))
    states = [policy_state(trainer, i)[0] for i in indices]
    models = [sb3_model(trainer, i) for i in indices]
    rounds: dict[str, list[float]] = {"per_run": [], "batched": []}
    identical = True
    lengths: list[list[int]] = []
    try:
        for _ in range(REPEATS):
            start = time.perf_counter()
            own = [evaluate(model, config) for model, config in zip(models, configs, strict=True)]
            rounds["per_run"].append(time.perf_counter() - start)
            start = time.perf_counter()
            together = evaluate_batch(configs, states)
            rounds["batched"].append(time.perf_counter() - start)
            identical = identical and together == own
            lengths = [e.lengths for e in together]
            print(f"  round: {rounds}", file=sys.stderr, flush=True)
    finally:
        trainer.close()
    best = {way: min(seconds) for way, seconds in rounds.items()}
    env_steps = sum(sum(x) for x in lengths)
    return {
        "runs": len(configs),
        "conditions": sorted({c.condition for c in configs}),
        "train_steps": configs[0].steps,
        "train_seconds": train_seconds,
        "eval_episodes": configs[0].eval_episodes,
        "eval_env_steps": env_steps,
        "eval_lengths": lengths,
        "seconds": best,
        "rounds_seconds": rounds,
        "env_steps_per_s": {way: env_steps / s for way, s in best.items()},
        "speedup": best["per_run"] / best["batched"],
        "identical": identical,
    }


def measure() -> dict[str, Any]:
    """Every case's figures, with the machine they were measured on."""
    cases = {}
    for scenario, conditions, seeds, steps, episodes in CASES:
        cases[scenario] = measure_case(case_configs(scenario, conditions, seeds, steps, episodes))
    return {
        "what": "Evaluation wall time [s] of one batch's trained policies: per_run is each "
        "run's SB3 evaluate_policy in turn (before), batched is every run's episodes stepped "
        f"together with one actor forward per step (after); best of {REPEATS} rounds, the two "
        "ways in turn in each round, one process; identical: both gave equal evaluations "
        "(returns, lengths, lap completions, lateral offsets) in every round",
        "cases": cases,
        "torch_threads": THREADS,
        **provenance(),
    }


def main(argv: list[str]) -> int:
    """Measure and write FILE (default: print)."""
    return write_result(measure(), argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
