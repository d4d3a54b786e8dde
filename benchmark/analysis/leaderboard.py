"""The leaderboard: statistics over seeds per (scenario, condition, protocol), computed from run
files only (never edited by hand), validated against ``leaderboard.schema.json``."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from collections import defaultdict
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table

from hfbench.analysis import aggregate, statistics
from hfbench.protocol import conditions
from hfbench.records.run_files import validate
from hfbench.records.run_record import RunRecord

LEADERBOARD_SCHEMA_VERSION = 1
BASELINE = conditions.BASELINE.name
BOOTSTRAP_SEED = 0
LEADERBOARD_FILE = "leaderboard.json"  # a sweep folder's leaderboard (hfbench run writes it)
PENDULUM_SCENARIO = "pendulum"  # the one scenario outside the driving aggregate


def _mean_std(values: list[float | None]) -> dict[str, Any]:
    present = [v for v in values if v is not None]
    if not present:
        return {"mean": None, "std": None, "n": 0}
    mean, std = statistics.mean_std(present)
    return {"mean": mean, "std": std, "n": len(present)}


def train_scores(runs: list[RunRecord]) -> list[float]:
    """Per-seed paper metric; a run with no finished episode scores 0."""
    return [
        r.summary.train_mean_return if r.summary.train_mean_return is not None else 0.0
        for r in runs
    ]


def _entry(runs: list[RunRecord], baseline: list[RunRecord] | None) -> dict[str, Any]:
    first = runs[0]
    config = first.config
    scores = train_scores(runs)
    baseline_scores = train_scores(baseline) if baseline else None
    stats = statistics.summarize(scores, baseline_scores, BOOTSTRAP_SEED).to_dict()
    first_success = [statistics.first_success_episode(r.episodes.successes) for r in runs]
    rates = [r.steps_per_second for r in runs if r.steps_per_second is not None]
    gaps = [r.summary.expert_policy_gap for r in runs]
    return {
        "scenario": first.scenario,
        "condition": first.condition,
        "protocol_id": first.protocol_id,
        "obs": config.obs,
        "steps": config.steps,
        "episodes": config.episodes,
        "feedback_steps": config.feedback_steps,
        "period": config.period,
        "bins": config.bins,
        "eval_episodes": config.eval_episodes,
        "seeds": [r.seed for r in runs],
        "train_return": stats,
        "post_window_return": _mean_std([r.summary.post_window_mean_return for r in runs]),
        "eval_return": _mean_std([r.summary.eval_mean_return for r in runs]),
        "improvement_pct": stats["improvement_pct"],
        "expert_steps": float(np.mean([r.summary.expert_steps for r in runs])),
        "expert_policy_gap": _mean_std(gaps)["mean"],
        "first_success_episode": {
            "per_seed": first_success,
            "median": statistics.median_or_none(first_success),
        },
        "steps_per_second": float(np.mean(rates)) if rates else None,
        "oracles": {"steer": config.steer_oracle, "head": config.head_oracle},
    }


def driving_tasks(runs: list[RunRecord]) -> dict[tuple[str, str], dict[str, list[float]]]:
    """Per-seed paper scores of every driving (scenario, protocol) by condition, seeds in order.

    Args:
        runs: Run records (duplicates by run id merge).

    Returns:
        ``{(scenario, protocol): {condition: scores}}``, scores of shape ``(n_seeds,)``,
        the baseline first; the pendulum is left out (it is not a driving task).
    """
    unique = {r.run_id: r for r in runs}
    tasks: dict[tuple[str, str], dict[str, list[RunRecord]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for run in sorted(unique.values(), key=lambda r: (r.scenario, r.condition, r.seed)):
        if run.scenario != PENDULUM_SCENARIO:
            tasks[(run.scenario, run.protocol_id)][run.condition].append(run)
    return {
        key: {
            c: train_scores(by_condition[c])
            for c in sorted(by_condition, key=conditions.condition_order)
        }
        for key, by_condition in sorted(tasks.items())
    }


def aggregates(runs: list[RunRecord]) -> dict[str, Any] | None:
    """The leaderboard's ``aggregates`` section: rliable's IQM and optimality gap per condition
    over every driving scenario of the runs (see ``hfbench.analysis.aggregate``), or None
    without any."""
    tasks = driving_tasks(runs)
    if not tasks:
        return None
    matrices = aggregate.score_matrices(tasks)
    return {
        "track": "driving",
        "normalisation": aggregate.NORMALISATION,
        "tasks": [{"scenario": s, "protocol_id": p} for s, p in tasks],
        "conditions": [a.to_dict() for a in aggregate.aggregate(matrices, BOOTSTRAP_SEED)],
    }


@dataclasses.dataclass(frozen=True)
class EncodingComparison:
    """Discrete against continuous feedback of one channel, on one (scenario, protocol)."""

    scenario: str
    protocol_id: str
    obs: str
    channel: str
    """The feedback channel (``steer``, ``head``, ``oracle``)."""
    discrete: str
    """The discrete condition's name."""
    continuous: str
    """The continuous condition's name."""
    n_discrete: int
    n_continuous: int
    discrete_mean: float
    """Mean over seeds of the paper's metric [return per episode]."""
    continuous_mean: float
    """Mean over seeds of the paper's metric [return per episode]."""
    difference_pct: float | None
    """100 (discrete mean - continuous mean) / |continuous mean| [%]."""
    difference_ci_low: float | None
    """Lower end of its stratified bootstrap 95 % CI [%]."""
    difference_ci_high: float | None
    """Upper end of its stratified bootstrap 95 % CI [%]."""
    welch_p: float | None
    """Two-sided Welch t-test p-value."""
    mann_whitney_p: float | None
    """Two-sided Mann–Whitney U p-value."""
    prob_discrete_higher: float | None
    """P(discrete > continuous) + 0.5 P(equal), over pairs of seeds, in [0, 1]."""


def encoding_comparisons(
    groups: dict[tuple[str, str], dict[str, list[RunRecord]]],
) -> list[dict[str, Any]]:
    """The paper's question per (scenario, protocol, channel): the discrete condition's paper
    metric against the continuous one's, compared as ``statistics.summarize`` compares a
    condition with ``sac`` (continuous in the baseline's place).

    Args:
        groups: Runs by (scenario, protocol) and condition.

    Returns:
        ``EncodingComparison`` dicts, one per channel where both encodings ran.
    """
    out = []
    for (scenario, protocol), by_condition in sorted(groups.items()):
        track: conditions.Track = "pendulum" if scenario == PENDULUM_SCENARIO else "driving"
        for channel in conditions.channels_of(track):
            discrete = conditions.find(track, channel, "discrete")
            continuous = conditions.find(track, channel, "continuous")
            if discrete is None or continuous is None:
                continue
            d_runs, c_runs = by_condition.get(discrete.name), by_condition.get(continuous.name)
            if not d_runs or not c_runs:
                continue
            d_scores, c_scores = train_scores(d_runs), train_scores(c_runs)
            stats = statistics.summarize(d_scores, c_scores, BOOTSTRAP_SEED)
            comparison = EncodingComparison(
                scenario=scenario,
                protocol_id=protocol,
                obs=d_runs[0].config.obs,
                channel=channel,
                discrete=discrete.name,
                continuous=continuous.name,
                n_discrete=len(d_scores),
                n_continuous=len(c_scores),
                discrete_mean=float(np.mean(d_scores)),
                continuous_mean=float(np.mean(c_scores)),
                difference_pct=stats.improvement_pct,
                difference_ci_low=stats.improvement_ci_low,
                difference_ci_high=stats.improvement_ci_high,
                welch_p=stats.welch_p,
                mann_whitney_p=stats.mann_whitney_p,
                prob_discrete_higher=stats.prob_improvement,
            )
            out.append(statistics.json_safe_fields(comparison))
    return out


def build(runs: list[RunRecord]) -> dict[str, Any]:
    """The leaderboard document of a set of run files (any order; duplicates by run id merge).

    Runs are grouped by (scenario, protocol, condition); each condition is compared with the
    ``sac`` runs of the same scenario and protocol.
    """
    unique = {r.run_id: r for r in runs}
    groups: dict[tuple[str, str], dict[str, list[RunRecord]]] = defaultdict(
        lambda: defaultdict(list)
    )
    for run in sorted(unique.values(), key=lambda r: (r.scenario, r.condition, r.seed)):
        groups[(run.scenario, run.protocol_id)][run.condition].append(run)
    entries = []
    for (_, _), by_condition in sorted(groups.items()):
        baseline = by_condition.get(BASELINE)
        order = sorted(by_condition, key=lambda c: (c != BASELINE, c))
        for condition in order:
            compare_to = baseline if condition != BASELINE else None
            entries.append(_entry(by_condition[condition], compare_to))
    versions = sorted({tuple(sorted(r.versions.items())) for r in unique.values()})
    machines = sorted({r.machine["cpu"] for r in unique.values()})
    document = {
        "schema_version": LEADERBOARD_SCHEMA_VERSION,
        "provenance": {
            "hfbench": sorted({r.versions["hfbench"] or "?" for r in unique.values()}),
            "versions": [dict(v) for v in versions],
            "machine": machines,
            "git_commits": sorted({r.git_commit or "none" for r in unique.values()}),
            "runs": len(unique),
        },
        "entries": entries,
    }
    summary = aggregates(list(unique.values()))
    if summary is not None:
        document["aggregates"] = summary
    document["encodings"] = encoding_comparisons(groups)
    validate(document, "leaderboard")
    return document


def format_number(value: float | None, digits: int = 1) -> str:
    """A table cell: the value to ``digits`` decimals, or "—" when missing or not finite."""
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{value:.{digits}f}"


_fmt = format_number


COLUMNS = (
    "scenario",
    "condition",
    "seeds",
    "train return (mean ± std)",
    "IQM [95% CI]",
    "after window",
    "eval",
    "improvement %",
    "p (Welch)",
    "expert steps",
)


PROTOCOL_COLUMN = "protocol"
PROTOCOL_ID_CHARS = 8  # a short protocol id, as ``git log --oneline`` shortens commits


def several_protocols(document: dict[str, Any]) -> bool:
    """Whether the leaderboard's entries come from more than one protocol."""
    return len({e["protocol_id"] for e in document["entries"]}) > 1


def columns(document: dict[str, Any]) -> tuple[str, ...]:
    """``COLUMNS``, with a short protocol id after the scenario where several protocols are
    present (else two entries of one scenario and condition could not be told apart)."""
    if not several_protocols(document):
        return COLUMNS
    return (COLUMNS[0], PROTOCOL_COLUMN, *COLUMNS[1:])


def rows(document: dict[str, Any]) -> list[list[str]]:
    """One row of text cells per entry, in the order of ``columns(document)``."""
    out = []
    with_protocol = several_protocols(document)
    for e in document["entries"]:
        t = e["train_return"]
        improvement = "baseline" if e["condition"] == BASELINE else _fmt(e["improvement_pct"])
        if e["condition"] != BASELINE and t["improvement_ci_low"] is not None:
            improvement += f" [{_fmt(t['improvement_ci_low'])}, {_fmt(t['improvement_ci_high'])}]"
        out.append(
            [
                e["scenario"],
                e["condition"],
                str(len(e["seeds"])),
                f"{_fmt(t['mean'])} ± {_fmt(t['std'])}",
                f"{_fmt(t['iqm'])} [{_fmt(t['iqm_ci_low'])}, {_fmt(t['iqm_ci_high'])}]",
                _fmt(e["post_window_return"]["mean"]),
                _fmt(e["eval_return"]["mean"]),
                improvement,
                _fmt(t["welch_p"], 3),
                f"{e['expert_steps']:.0f}",
            ]
        )
        if with_protocol:
            out[-1].insert(1, e["protocol_id"][:PROTOCOL_ID_CHARS])
    return out


def to_markdown(document: dict[str, Any]) -> str:
    """The leaderboard as a Markdown table."""
    header = columns(document)
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows(document)]
    return "\n".join(lines) + "\n"


def to_csv(document: dict[str, Any]) -> str:
    """The leaderboard as CSV with the table's columns."""
    buffer = io.StringIO()
    writer = csv.writer(buffer)
    writer.writerow(columns(document))
    writer.writerows(rows(document))
    return buffer.getvalue()


def wide_console() -> Console:
    """A console for tables: the terminal's width, or 200 columns when piped to a file."""
    console = Console()
    return console if console.is_terminal else Console(width=200)


def print_table(document: dict[str, Any]) -> None:
    """The leaderboard as a rich table on stdout."""
    table = Table(title="hfbench leaderboard (returns per episode)")
    for column in columns(document):
        table.add_column(column)
    for row in rows(document):
        table.add_row(*row)
    wide_console().print(table)
