"""The leaderboard: statistics over seeds per (scenario, condition, protocol), computed from run
files only (never edited by hand), validated against ``leaderboard.schema.json``."""

from __future__ import annotations

import csv
import dataclasses
import io
import math
from collections import defaultdict
from dataclasses import replace
from typing import Any

import numpy as np
from rich.console import Console
from rich.table import Table
from rich.text import Text

from hfbench.analysis import aggregate, measures, statistics
from hfbench.analysis.markdown_text import md_text
from hfbench.oracles.human_model.levels import LEVEL_CHANNELS, level_of
from hfbench.protocol import conditions
from hfbench.protocol.config import RunConfig
from hfbench.records.run_files import validate
from hfbench.records.run_record import RunRecord
from hfbench.scenarios.vehicle.kinematic_bicycle import DT

LEADERBOARD_SCHEMA_VERSION = 1
BASELINE = conditions.BASELINE.name
BOOTSTRAP_SEED = 0
LEADERBOARD_FILE = "leaderboard.json"  # a sweep folder's leaderboard (hfbench run writes it)
PENDULUM_SCENARIO = "pendulum"  # the one scenario outside the driving aggregate
PENDULUM_CHANNEL = "pendulum"  # the levels' table of the pendulum's oracle conditions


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


@dataclasses.dataclass(frozen=True)
class ProtocolRanges:
    """What the measures of one (scenario, protocol) share over all its conditions' runs."""

    step_matched: tuple[int, int] | None
    """``[feedback_steps, smallest final step)`` [env steps]: episodes starting here count
    for the step-matched after-window return; None where the runs share no such step."""
    auc: tuple[int, int] | None
    """``[largest first episode end, smallest final step)`` [env steps]: where every run's
    return-vs-step curve is defined; None where the runs share no such step."""
    lap_cap: float | None
    """Largest return of a completed training lap over the runs; None without one."""


def protocol_ranges(runs: list[RunRecord]) -> ProtocolRanges:
    """The common step ranges and the lap cap of the runs of one (scenario, protocol)."""
    finals = [measures.final_step(r.episodes.start_steps, r.episodes.lengths) for r in runs]
    first_ends = [
        r.episodes.start_steps[0] + r.episodes.lengths[0] if r.episodes.lengths else r.config.steps
        for r in runs
    ]
    return ProtocolRanges(
        step_matched=measures.common_range([r.config.feedback_steps for r in runs], finals),
        auc=measures.common_range(first_ends, finals),
        lap_cap=measures.lap_cap(
            (x for r in runs for x in r.episodes.returns),
            (x for r in runs for x in r.episodes.successes),
        ),
    )


@dataclasses.dataclass(frozen=True)
class RunMeasures:
    """One run's measures that resolve (``hfbench.analysis.measures``); None where the run
    has none (no such episode, or a run file without the evaluation fields)."""

    first_lap: tuple[int, int] | None
    """(episode, env step) of the first lap begun after the feedback window (any lap for the
    baseline, which has no expert and so no window)."""
    step_matched_return: float | None
    """Mean return of its episodes starting in ``ProtocolRanges.step_matched``."""
    auc_return: float | None
    """Normalised area under its return-vs-step curve over ``ProtocolRanges.auc``."""
    eval_lap_time: float | None
    """Mean lap time of its successful evaluation episodes [s]."""
    eval_abs_lateral: float | None
    """Mean over its evaluation episodes of their mean |lateral offset| [m]."""
    eval_success_rate: float | None
    """Share of its evaluation episodes that completed a lap, in [0, 1]."""


def run_measures(run: RunRecord, ranges: ProtocolRanges) -> RunMeasures:
    """The measures of one run within its protocol's ranges."""
    e = run.episodes
    matched = ranges.step_matched
    auc = ranges.auc
    successes = run.eval_successes
    # The baseline has no expert, so no window: every lap of it is its own.
    window = 0 if run.condition == BASELINE else run.config.feedback_steps
    return RunMeasures(
        first_lap=measures.first_lap_after_window(e.start_steps, e.lengths, e.successes, window),
        step_matched_return=(
            measures.mean_return_starting_in(e.start_steps, e.returns, *matched)
            if matched
            else None
        ),
        auc_return=measures.normalised_auc(e.end_steps(), e.returns, *auc) if auc else None,
        eval_lap_time=measures.eval_lap_time(run.eval_lengths, successes, DT),
        eval_abs_lateral=measures.mean_or_none(run.eval_mean_abs_lateral),
        eval_success_rate=float(np.mean(successes)) if successes else None,
    )


def _range(bounds: tuple[int, int] | None) -> dict[str, int] | None:
    return {"low": bounds[0], "high": bounds[1]} if bounds else None


def _measure(values: list[float | None], baseline: list[float | None] | None) -> dict[str, Any]:
    """A measure's per-seed values and :class:`statistics.MeasureStats` (against the
    baseline's values where given)."""
    return {"per_seed": values, **statistics.summarize_measure(values, baseline).to_dict()}


def _first_lap(laps: list[tuple[int, int] | None]) -> dict[str, Any]:
    episodes = [lap[0] if lap else None for lap in laps]
    steps = [lap[1] if lap else None for lap in laps]
    return {
        "per_seed_episode": episodes,
        "per_seed_step": steps,
        "never": sum(lap is None for lap in laps),
        "n_seeds": len(laps),
        "median_episode": statistics.median_or_none(episodes),
        "median_step": statistics.median_or_none(steps),
        "episode": statistics.summarize_measure(episodes).to_dict(),
        "step": statistics.summarize_measure(steps).to_dict(),
    }


def resolving_measures(
    runs: list[RunRecord],
    baseline: list[RunRecord] | None,
    ranges: ProtocolRanges,
    train_mean: float,
) -> dict[str, Any]:
    """The entry's measures that resolve (docs/design-notes.md, Measures that resolve).

    Args:
        runs: The condition's runs, seeds in order.
        baseline: The baseline's runs of the same protocol, or None for the baseline itself.
        ranges: The protocol's common ranges and lap cap.
        train_mean: The entry's mean training return over seeds (the paper's metric).
    """
    mine = [run_measures(r, ranges) for r in runs]
    theirs = [run_measures(r, ranges) for r in baseline] if baseline else None

    def measure(name: str) -> dict[str, Any]:
        values = [getattr(m, name) for m in mine]
        other = [getattr(m, name) for m in theirs] if theirs is not None else None
        return _measure(values, other)

    return {
        "first_lap_after_window": _first_lap([m.first_lap for m in mine]),
        "step_matched_return": {
            "range": _range(ranges.step_matched),
            **measure("step_matched_return"),
        },
        "auc_return": {
            "range": _range(ranges.auc),
            "interpolation": measures.AUC_INTERPOLATION,
            **measure("auc_return"),
        },
        "eval_lap_time": measure("eval_lap_time"),
        "eval_abs_lateral": measure("eval_abs_lateral"),
        "eval_success_rate": measure("eval_success_rate"),
        "lap_cap": ranges.lap_cap,
        "lap_cap_source": measures.LAP_CAP_SOURCE,
        "saturated": measures.is_saturated(train_mean, ranges.lap_cap),
    }


def baseline_protocol(config: RunConfig) -> str:
    """The protocol whose ``sac`` runs a run is compared with: its own without the channel's
    constants. ``sac`` has no channel, so the runs of a simulated-human level (``--channel-
    profile``, which records its constants in ``channel_params``) compare with the ``sac``
    runs that share everything else with them."""
    return replace(config, channel_params=()).protocol_id()


def human_level(config: RunConfig) -> str | None:
    """The shipped level of a run's expert channel (``expert``, ``typical``, ``novice``),
    ``"custom"`` for another profile (a calibrated twin), None for a run without an expert."""
    channel = conditions.get_condition(config.condition).channel
    if channel is None:
        return None
    table = PENDULUM_CHANNEL if channel == "oracle" else channel
    if table not in LEVEL_CHANNELS:  # the combined channel keeps the published expert
        return "expert" if not config.channel_params else "custom"
    level = level_of(table, config.channel_params)
    return level or "custom"


def _entry(
    runs: list[RunRecord], baseline: list[RunRecord] | None, ranges: ProtocolRanges
) -> dict[str, Any]:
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
        "vehicle": None if first.scenario == PENDULUM_SCENARIO else config.vehicle,
        "friction": None if first.scenario == PENDULUM_SCENARIO else config.friction,
        "precision": config.precision,
        "human_level": human_level(config),
        **resolving_measures(runs, baseline, ranges, stats["mean"]),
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
    ci_method: str | None
    """How ``difference_ci_*`` was made (``statistics.improvement_interval``)."""
    difference: float | None
    """discrete mean - continuous mean [return per episode]."""
    difference_return_ci_low: float | None
    """Lower end of its Welch 95 % CI [return per episode]; None with one seed in a group."""
    difference_return_ci_high: float | None
    """Upper end of its Welch 95 % CI [return per episode]; None with one seed in a group."""
    mde: float | None
    """Minimum detectable difference at 80 % power, two-sided alpha 0.05, Welch
    [return per episode]; None with one seed in a group or no spread."""
    mde_pct: float | None
    """``mde`` as % of the continuous mean's magnitude [%]."""
    measures: dict[str, Any]
    """The same comparison on the measures that resolve: per measure name
    (``step_matched_return``, ``auc_return``, ``eval_lap_time``, ``eval_abs_lateral``), the
    discrete condition's ``statistics.MeasureStats`` against the continuous one."""


COMPARED_MEASURES = ("step_matched_return", "auc_return", "eval_lap_time", "eval_abs_lateral")
"""The measures that resolve which ``encodings`` also compares, discrete against continuous."""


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
            ranges = protocol_ranges([r for group in by_condition.values() for r in group])
            d_measures = [run_measures(r, ranges) for r in d_runs]
            c_measures = [run_measures(r, ranges) for r in c_runs]
            compared = {
                name: statistics.summarize_measure(
                    [getattr(m, name) for m in d_measures], [getattr(m, name) for m in c_measures]
                ).to_dict()
                for name in COMPARED_MEASURES
            }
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
                ci_method=stats.improvement_ci_method,
                difference=stats.difference,
                difference_return_ci_low=stats.difference_ci_low,
                difference_return_ci_high=stats.difference_ci_high,
                mde=stats.mde,
                mde_pct=stats.mde_pct,
                measures=compared,
            )
            out.append(statistics.json_safe_fields(comparison))
    return out


def encoding_holm(comparisons: list[dict[str, Any]]) -> list[float | None]:
    """Holm-adjusted Welch p of each discrete − continuous comparison (``encodings``), the
    family being its scenario's comparisons (all its protocols and channels); None where a
    comparison has no p."""
    holm: dict[int, float | None] = {}
    for scenario in sorted({c["scenario"] for c in comparisons}):
        family = [k for k, c in enumerate(comparisons) if c["scenario"] == scenario]
        adjusted = statistics.holm_adjusted([comparisons[k]["welch_p"] for k in family])
        holm.update(zip(family, adjusted, strict=True))
    return [holm[k] for k in range(len(comparisons))]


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
    baselines = {
        (scenario, baseline_protocol(by_condition[BASELINE][0].config)): by_condition[BASELINE]
        for (scenario, _), by_condition in groups.items()
        if BASELINE in by_condition
    }
    entries = []
    for (scenario, _), by_condition in sorted(groups.items()):
        own = by_condition.get(BASELINE)
        first = next(iter(by_condition.values()))[0]
        baseline = own or baselines.get((scenario, baseline_protocol(first.config)))
        pool = [r for group in by_condition.values() for r in group]
        ranges = protocol_ranges(pool if own or baseline is None else pool + baseline)
        order = sorted(by_condition, key=lambda c: (c != BASELINE, c))
        for condition in order:
            compare_to = baseline if condition != BASELINE else None
            entry = _entry(by_condition[condition], compare_to, ranges)
            entry["baseline_protocol_id"] = baseline[0].protocol_id if baseline else None
            entries.append(entry)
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


def interval_cell(
    value: float | None, low: float | None, high: float | None, digits: int = 1
) -> str:
    """``value [low, high]``; the value alone where there is no interval (one seed), never a
    point posing as one; "—" without a value."""
    text = format_number(value, digits)
    if text == "—" or low is None or high is None:
        return text
    return f"{text} [{format_number(low, digits)}, {format_number(high, digits)}]"


def mde_cell(stats: dict[str, Any]) -> str:
    """The minimum detectable effect of a comparison: ``mde (mde_pct %)``, or "—"."""
    if stats.get("mde") is None:
        return "—"
    pct = stats.get("mde_pct")
    return format_number(stats["mde"]) + ("" if pct is None else f" ({pct:.0f} %)")


def first_lap_cell(first_lap: dict[str, Any] | None, key: str = "median_episode") -> str:
    """Median first lap after the window over the seeds that have one, with how many never
    had one: ``33 (2 of 5 never)``; "—" for a leaderboard without the measure."""
    if first_lap is None:
        return "—"
    digits = 0 if key == "median_step" else 1
    text = format_number(first_lap[key], digits).removesuffix(".0")
    if first_lap["never"]:
        text += f" ({first_lap['never']} of {first_lap['n_seeds']} never)"
    return text


def measure_cell(measure: dict[str, Any] | None, digits: int = 1) -> str:
    """A measure's mean with its Student-t 95 % CI (``interval_cell``); "—" without it."""
    if measure is None:
        return "—"
    return interval_cell(measure["mean"], measure["ci_low"], measure["ci_high"], digits)


COLUMNS = (
    "scenario",
    "condition",
    "seeds",
    "train return (mean ± std)",
    "mean [95% CI]",
    "IQM [95% CI]",
    "improvement %",
    "p (Welch)",
    "MDE (% of baseline)",
    "expert steps",
    "saturated",
)
MEASURE_COLUMNS = (
    "after window",
    "eval",
    "first lap after window (episode)",
    "first lap after window (env step)",
    "step-matched return [95% CI]",
    "AUC return [95% CI]",
    "eval lap [s]",
    "eval mean abs. lateral [m]",
)
"""The measures that resolve: a second table (``measure_rows``) beside the paper's."""
KEY_COLUMNS = 3  # scenario, condition, seeds (plus the protocol where several): both tables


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


def _key_cells(e: dict[str, Any], with_protocol: bool) -> list[str]:
    cells = [e["scenario"], e["condition"], str(len(e["seeds"]))]
    if with_protocol:
        cells.insert(1, e["protocol_id"][:PROTOCOL_ID_CHARS])
    return cells


def rows(document: dict[str, Any]) -> list[list[str]]:
    """One row of text cells per entry, in the order of ``columns(document)``."""
    out = []
    with_protocol = several_protocols(document)
    for e in document["entries"]:
        t = e["train_return"]
        baseline = e["condition"] == BASELINE
        improvement = "baseline" if baseline else _fmt(e["improvement_pct"])
        if not baseline and t["improvement_ci_low"] is not None:
            improvement += f" [{_fmt(t['improvement_ci_low'])}, {_fmt(t['improvement_ci_high'])}]"
        saturated = e.get("saturated")
        key = _key_cells(e, with_protocol)
        out.append(
            [
                *key,
                f"{_fmt(t['mean'])} ± {_fmt(t['std'])}",
                interval_cell(t["mean"], t.get("mean_ci_low"), t.get("mean_ci_high")),
                interval_cell(t["iqm"], t["iqm_ci_low"], t["iqm_ci_high"]),
                improvement,
                _fmt(t["welch_p"], 3),
                "—" if baseline else mde_cell(t),
                f"{e['expert_steps']:.0f}",
                "—" if saturated is None else ("yes" if saturated else "no"),
            ]
        )
    return out


def key_columns(document: dict[str, Any]) -> int:
    """How many of a row's first cells name its entry (scenario, protocol where the document
    has several, condition, seeds): ``_key_cells``'s length."""
    return KEY_COLUMNS + several_protocols(document)


def measure_columns(document: dict[str, Any]) -> tuple[str, ...]:
    """The key columns of ``columns(document)``, then ``MEASURE_COLUMNS``."""
    return (*columns(document)[: key_columns(document)], *MEASURE_COLUMNS)


def measure_rows(document: dict[str, Any]) -> list[list[str]]:
    """One row per entry of the measures that resolve, in the order of
    ``measure_columns(document)``; "—" where a leaderboard or run file lacks a measure."""
    out = []
    with_protocol = several_protocols(document)
    for e in document["entries"]:
        # The pendulum has no lap to complete.
        first_lap = e.get("first_lap_after_window") if e["scenario"] != PENDULUM_SCENARIO else None
        out.append(
            [
                *_key_cells(e, with_protocol),
                _fmt(e["post_window_return"]["mean"]),
                _fmt(e["eval_return"]["mean"]),
                first_lap_cell(first_lap),
                first_lap_cell(first_lap, "median_step"),
                measure_cell(e.get("step_matched_return")),
                measure_cell(e.get("auc_return")),
                measure_cell(e.get("eval_lap_time")),
                measure_cell(e.get("eval_abs_lateral"), 2),
            ]
        )
    return out


def _markdown_table(header: tuple[str, ...], body: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(row) + " |" for row in body]


def to_markdown(document: dict[str, Any]) -> str:
    """The leaderboard as two Markdown tables: the paper's metric with its comparison, then
    the measures that resolve."""
    keys = key_columns(document)  # the cells that come from files

    def text(body: list[list[str]]) -> list[list[str]]:
        return [[*map(md_text, row[:keys]), *row[keys:]] for row in body]

    lines = _markdown_table(columns(document), text(rows(document)))
    lines += ["", *_markdown_table(measure_columns(document), text(measure_rows(document)))]
    return "\n".join(lines) + "\n"


def _flat(entry: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    """An entry's scalars under ``a_b`` names (``train_return_iqm_ci_low``); lists are left
    out but for their length where they count seeds (``n_seeds``)."""
    out: dict[str, Any] = {}
    for key, value in entry.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(_flat(value, f"{name}_"))
        elif isinstance(value, list):
            if key == "seeds":
                out["n_seeds"] = len(value)
        else:
            out[name] = value
    return out


def to_csv(document: dict[str, Any]) -> str:
    """The leaderboard as CSV for spreadsheets and ``pandas.read_csv``: one row per entry,
    every figure of ``leaderboard.json`` a plain number at full precision (``mean``,
    ``ci_low``, ``ci_high``, ``welch_p``, ... under flattened names such as
    ``train_return_iqm_ci_low``), an empty cell where the JSON has ``null``, a ``baseline``
    column of ``True``/``False``; no display text (``±``, ``—``, ``baseline``)."""
    flat = [{**_flat(e), "baseline": e["condition"] == BASELINE} for e in document["entries"]]
    header: list[str] = []
    for row in flat:
        header += [k for k in row if k not in header]
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=header, restval="", lineterminator="\n")
    writer.writeheader()
    for row in flat:
        writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                         for k, v in row.items()})  # fmt: skip
    return buffer.getvalue()


def wide_console() -> Console:
    """A console for tables: the terminal's width, or 200 columns when piped to a file."""
    console = Console()
    return console if console.is_terminal else Console(width=200)


def print_table(document: dict[str, Any]) -> None:
    """The leaderboard as a rich table on stdout."""
    console = wide_console()
    table = Table(title="hfbench leaderboard (returns per episode)")
    for column in columns(document):
        table.add_column(column)
    for row in rows(document):
        table.add_row(*map(Text, row))  # plain text: a file's name is not console markup
    console.print(table)
    measures_table = Table(
        title="measures that resolve (means over seeds, Student-t 95 % CI; first laps: median)"
    )
    for column in measure_columns(document):
        measures_table.add_column(column)
    for row in measure_rows(document):
        measures_table.add_row(*map(Text, row))
    console.print(measures_table)
