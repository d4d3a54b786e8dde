"""The driving factorial's plan, from its pilot's run files (docs/design-notes.md, "The powered
study: design before the runs", the decision rule of the driving factorial).

The pilot is a latent sweep of ``sac`` and the four expert-level feedback conditions. From
its run files the plan takes, per channel, the pooled coefficient of variation ``c`` of the
paper's metric (each seed's mean training return) between the discrete and the continuous
condition, the seeds ``n`` that give 80 % power for a 15 % difference (at least
``MIN_SEEDS``), the mean env steps of a run of each condition and the machine's throughput,
and from those the cost of each design the rule allows and which one runs:

1. ``n`` = the power table's seeds for the larger ``c`` of the two channels, >= ``MIN_SEEDS``;
2. cost = new runs × the pilot's mean steps of a run of that condition / the pilot's env
   steps per second of machine time; the expert arm reuses the pilot's seeds;
3. the latent factorial with ``typical`` runs if it fits the budget, with ``novice`` too if
   that fits; otherwise the factorial runs in the cheaper mode and latent confirms the main
   contrast (steer, ``typical``) at the pilot's seeds;
4. where ``sac``'s mean lies within 10 % of the lap cap the budget is halved first.

Machine time: the pilot runs in chunks of ``chunk_seeds`` seeds (one ``hfbench run`` each,
seeds 0..k-1, then k..2k-1, ...), each chunk's batches side by side, one per core. A run
file's ``wall_seconds`` is that run's own training time, up to its last episode; its batch
trains on until its slowest run ends, so a chunk holds the machine for its slowest run's
time, and the pilot took the sum over chunks of each chunk's longest ``wall_seconds``
(stated in the output). Start-up and the final evaluation are not in ``wall_seconds``: the
cost is low by those (about a minute a chunk on the pilot's first).

Run: ``python -m hfbench.studies.factorial_plan PILOT_DIR [OUT.json] [--chunk-seeds 2]
[--protocol ID] [--budget-hours 8]``.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.analysis import leaderboard
from hfbench.analysis.measures import is_saturated
from hfbench.protocol.conditions import BASELINE
from hfbench.records.run_record import RunRecord, load_records
from hfbench.scenarios.common.errors import UserError
from hfbench.studies.power_table import TARGET_DIFFERENCE, k_of, seeds_needed
from hfbench.studies.study_output import write_result

MIN_SEEDS = 10
MAX_SEEDS = 100
CHANNELS = ("steer", "head")
LEVELS_BEYOND_EXPERT = ("typical", "novice")
BUDGET_HOURS = 8.0


def _condition(channel: str, encoding: str) -> str:
    return f"{channel}-{encoding}"


def pooled_cv(discrete: list[float], continuous: list[float]) -> float:
    """``sqrt((s_d² + s_c²) / 2) / |mean_c|``: the spread of a discrete − continuous contrast
    relative to the continuous mean, >= 0 (sample standard deviations).

    Raises:
        UserError: Fewer than two seeds on a side, or a continuous mean of zero.
    """
    if len(discrete) < 2 or len(continuous) < 2:
        raise UserError("the pilot needs at least two seeds of each feedback condition")
    mean = float(np.mean(continuous))
    if mean == 0.0:
        raise UserError("the pilot's continuous mean is 0: no relative spread")
    spread = math.sqrt((np.var(discrete, ddof=1) + np.var(continuous, ddof=1)) / 2.0)
    return spread / abs(mean)


def pilot_runs(runs: list[RunRecord], protocol: str | None = None) -> list[RunRecord]:
    """The runs of one (scenario, protocol): those of ``protocol`` (a protocol id, as the
    leaderboard prints it) or, without one, all of them where they are one group.

    Raises:
        UserError: No run has ``protocol``, or there are several groups and none is named.
    """
    if protocol is not None:
        runs = [r for r in runs if r.protocol_id == protocol]
        if not runs:
            raise UserError(f"no run of protocol {protocol!r} in the pilot folder")
    protocols = {(r.scenario, r.protocol_id) for r in runs}
    if len(protocols) != 1:
        raise UserError(
            f"the pilot folder holds {len(protocols)} (scenario, protocol) groups; give it one "
            "or name one with --protocol"
        )
    return runs


def chunk_seconds(runs: list[RunRecord], chunk_seeds: int) -> dict[int, float]:
    """Machine time of each chunk of the pilot [s]: its longest run's ``wall_seconds``.

    Args:
        runs: The pilot's run records.
        chunk_seeds: Seeds per chunk, >= 1: chunk ``j`` holds seeds ``j·chunk_seeds`` to
            ``(j + 1)·chunk_seeds - 1``.

    Returns:
        Chunk index -> seconds, for the chunks that hold runs.
    """
    if chunk_seeds < 1:
        raise UserError(f"--chunk-seeds must be at least 1, not {chunk_seeds}")
    longest: dict[int, float] = {}
    for run in runs:
        chunk = run.seed // chunk_seeds
        longest[chunk] = max(longest.get(chunk, 0.0), run.wall_seconds)
    return dict(sorted(longest.items()))


def plan(
    runs: list[RunRecord], chunk_seeds: int, budget_hours: float = BUDGET_HOURS
) -> dict[str, Any]:
    """The factorial's sizes, costs and chosen design from the pilot's runs.

    Args:
        runs: The pilot's run records: one (scenario, protocol), ``sac`` and the four
            expert-level feedback conditions, >= 2 seeds each.
        chunk_seeds: Seeds per chunk of the pilot (one ``hfbench run``, its batches side
            by side), >= 1.
        budget_hours: The study's budget [h of the machine], > 0.

    Raises:
        UserError: Not one protocol, a condition without two seeds, or ``chunk_seeds``
            below 1.
    """
    runs = pilot_runs(runs)
    by_condition: dict[str, list[RunRecord]] = {}
    for run in runs:
        by_condition.setdefault(run.condition, []).append(run)
    needed = [
        BASELINE.name,
        *(_condition(c, e) for c in CHANNELS for e in ("discrete", "continuous")),
    ]
    missing = [name for name in needed if name not in by_condition]
    if missing:
        raise UserError(f"the pilot lacks {', '.join(missing)}")
    scores = {name: leaderboard.train_scores(by_condition[name]) for name in needed}
    steps = {
        name: float(np.mean([sum(r.episodes.lengths) for r in by_condition[name]]))
        for name in needed
    }
    table = {n: k_of(n) for n in range(3, MAX_SEEDS + 1)}
    channels: dict[str, dict[str, Any]] = {}
    wanted: list[int | None] = []
    for channel in CHANNELS:
        d, c = scores[_condition(channel, "discrete")], scores[_condition(channel, "continuous")]
        cv = pooled_cv(d, c)
        wanted.append(seeds_needed(cv, TARGET_DIFFERENCE, table))
        channels[channel] = {"pooled_cv": cv, "seeds_for_target": wanted[-1]}
    n = MAX_SEEDS if None in wanted else max([MIN_SEEDS, *(w for w in wanted if w is not None)])
    pilot_seeds = {name: len(scores[name]) for name in needed}
    chunks = chunk_seconds(runs, chunk_seeds)
    machine_seconds = sum(chunks.values())
    total_steps = sum(sum(r.episodes.lengths) for r in runs)
    steps_per_second = total_steps / machine_seconds
    ranges = leaderboard.protocol_ranges(runs)
    sac_mean = float(np.mean(scores[BASELINE.name]))
    saturated = bool(is_saturated(sac_mean, ranges.lap_cap))
    budget = budget_hours / 2 if saturated else budget_hours

    def hours(runs_of: dict[str, int]) -> float:
        return sum(count * steps[name] for name, count in runs_of.items()) / steps_per_second / 3600

    extend = {name: max(0, n - pilot_seeds[name]) for name in needed}
    feedback = [name for name in needed if name != BASELINE.name]
    designs = {"expert arm to n seeds": hours(extend)}
    for level in LEVELS_BEYOND_EXPERT:
        designs[f"{level} level, latent"] = hours({name: n for name in feedback})
    latent_typical = designs["expert arm to n seeds"] + designs["typical level, latent"]
    with_novice = latent_typical + designs["novice level, latent"]
    if with_novice <= budget:
        decision = "latent factorial: expert, typical and novice"
    elif latent_typical <= budget:
        decision = "latent factorial: expert and typical"
    else:
        decision = (
            "the factorial in truth_scaled; latent confirms steer, typical, discrete - "
            "continuous at the pilot's seeds"
        )
    return {
        "scenario": runs[0].scenario,
        "protocol_id": runs[0].protocol_id,
        "obs": runs[0].config.obs,
        "vehicle": runs[0].config.vehicle,
        "precision": runs[0].config.precision,
        "pilot_seeds": pilot_seeds,
        "train_return_mean_std": {
            name: [float(np.mean(s)), float(np.std(s, ddof=1))] for name, s in scores.items()
        },
        "mean_steps_per_run": steps,
        "target_difference": TARGET_DIFFERENCE,
        "channels": channels,
        "seeds": n,
        "min_seeds": MIN_SEEDS,
        "chunk_seeds": chunk_seeds,
        "chunk_seconds": {str(k): v for k, v in chunks.items()},
        "machine_seconds": machine_seconds,
        "env_steps_per_second": steps_per_second,
        "lap_cap": ranges.lap_cap,
        "sac_share_of_lap_cap": sac_mean / ranges.lap_cap if ranges.lap_cap else None,
        "sac_saturated": saturated,
        "budget_hours": budget,
        "design_hours": designs,
        "latent_expert_and_typical_hours": latent_typical,
        "latent_with_novice_hours": with_novice,
        "decision": decision,
    }


def main(argv: list[str] | None = None) -> int:
    """Write the plan of ``PILOT_DIR`` to ``OUT`` (or print it); exit 2 on a bad folder."""
    parser = argparse.ArgumentParser(prog="python -m hfbench.studies.factorial_plan")
    parser.add_argument("pilot", type=Path)
    parser.add_argument("out", nargs="?")
    parser.add_argument("--chunk-seeds", type=int, default=2, help="seeds per chunk")
    parser.add_argument("--protocol", help="the pilot's protocol id, where the folder has others")
    parser.add_argument("--budget-hours", type=float, default=BUDGET_HOURS)
    args = parser.parse_args(argv)
    try:
        result = plan(
            pilot_runs(load_records([args.pilot], skip_invalid=False), args.protocol),
            args.chunk_seeds,
            args.budget_hours,
        )
    except UserError as error:
        print(f"factorial_plan: error: {error}", file=sys.stderr)
        return 2
    return write_result(result, [args.out] if args.out else [])


if __name__ == "__main__":
    raise SystemExit(main())
