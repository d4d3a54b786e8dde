"""``report.md`` of a sweep folder: our Table 2 beside the paper's, significance against ``sac``,
the three returns per entry (docs/design-notes.md, Metrics), the figures, the command that
regenerates the runs, and where the numbers came from. Everything is computed from the run
files."""

from __future__ import annotations

import os
import shlex
from collections import defaultdict
from pathlib import Path
from typing import Any, NamedTuple

from hfbench.analysis import leaderboard, plots
from hfbench.analysis.markdown_text import code_block, md_text
from hfbench.analysis.plots import PLOTS_FOLDER, load_sweep
from hfbench.analysis.protocol_labels import protocol_tags, settings_of_groups
from hfbench.protocol.conditions import (
    Track,
    channels_of,
    condition_order,
    find,
    get_condition,
    paper_encoding_gap,
)
from hfbench.protocol.config import LATER_FIELDS, RunConfig, default_of
from hfbench.records.run_files import ensure_writable, runs_dir
from hfbench.records.run_record import RunRecord
from hfbench.records.untrusted_files import read_text
from hfbench.report.cross_check import cross_check_section
from hfbench.report.html_page import write_html
from hfbench.scenarios.common.atomic_file import atomic_open
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.common.strict_json import parse_json
from hfbench.studies import open_questions, trainer_equivalence

REPORT_FILE = "report.md"
BASELINE = leaderboard.BASELINE
FEEDBACK_TYPES = ("continuous", "discrete")
PENDULUM_COLUMN = "pendulum (ideal controller)"
# Defaults of ``hfbench run`` that need no flag in the regeneration command.
ORACLE_FIELDS = ("steer_oracle", "head_oracle")


_fmt = leaderboard.format_number


def _p(value: float | None) -> str:
    if value is None:
        return "—"
    return "< 0.001" if value < 0.001 else f"{value:.3f}"


def _pct(value: float | None, low: float | None = None, high: float | None = None) -> str:
    """An improvement [%] with its sign and interval: ``+12.3 % [-4.0, +28.6]``; "—" without."""
    return _signed(value, low, high, unit=" %")


def _mean_std(summary: dict[str, Any]) -> str:
    if summary["mean"] is None:
        return "—"
    return f"{summary['mean']:.1f} ± {summary['std']:.1f}"


def _entry_order(entry: dict[str, Any]) -> tuple[Any, ...]:
    return (entry["scenario"], entry["protocol_id"], condition_order(entry["condition"]))


def _by_protocol(document: dict[str, Any]) -> dict[tuple[str, str], dict[str, dict[str, Any]]]:
    """Leaderboard entries by (scenario, protocol) and condition (``sac`` first, then the
    paper's order)."""
    out: dict[tuple[str, str], dict[str, dict[str, Any]]] = defaultdict(dict)
    for entry in sorted(document["entries"], key=_entry_order):
        out[(entry["scenario"], entry["protocol_id"])][entry["condition"]] = entry
    return dict(out)


def _labels(
    groups: dict[tuple[str, str], dict[str, dict[str, Any]]],
) -> dict[tuple[str, str], str]:
    """Scenario name per (scenario, protocol); where a scenario has several protocols, with
    the settings that tell them apart (``protocol_labels.protocol_tags``); as Markdown text
    (``md_text``: a scenario name is a file's string)."""
    tags = protocol_tags(settings_of_groups(groups))
    return {(s, p): md_text(f"{s} {tags[(s, p)]}".rstrip()) for s, p in groups}


def _table_head(*columns: str) -> list[str]:
    """The first two lines of a Markdown table with these column titles."""
    return ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]


def _name(track: Track, channel: str, encoding: str) -> str | None:
    """The name of the track's condition with that channel and encoding, or None."""
    condition = find(track, channel, encoding)
    return condition.name if condition is not None else None


def table_2(document: dict[str, Any]) -> str:
    """Our Table 2: rows continuous/discrete, a column per scenario and channel present, each
    beside the paper's value; cells are the improvement [%] with its 95 % bootstrap CI."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    # (header, track, channel, header of the paper's column, (scenario, protocol))
    columns: list[tuple[str, Track, str, str, tuple[str, str]]] = []
    for key, by_condition in groups.items():
        track: Track = "pendulum" if key[0] == "pendulum" else "driving"
        if track == "pendulum":
            header = PENDULUM_COLUMN if labels[key] == md_text(key[0]) else labels[key]
            channels = [(header, c, "paper (pendulum)") for c in channels_of(track)]
        else:
            channels = [(f"{labels[key]}: {c}", c, "paper (CARLA)") for c in channels_of(track)]
        for header, channel, paper_header in channels:
            names = {_name(track, channel, kind) for kind in FEEDBACK_TYPES}
            if names & set(by_condition):
                columns.append((header, track, channel, paper_header, key))
    if not columns:
        return "_No feedback condition in this folder._\n"
    titles = ["feedback"]
    for name, _, _, paper_header, _ in columns:
        titles += [name, paper_header]
    lines = _table_head(*titles)
    for kind in FEEDBACK_TYPES:
        row = [kind]
        for _, track, channel, _, key in columns:
            condition = find(track, channel, kind)
            entry = groups[key].get(condition.name) if condition is not None else None
            if entry is None:
                row.append("not run")
            else:
                t = entry["train_return"]
                low, high = t["improvement_ci_low"], t["improvement_ci_high"]
                row.append(_pct(entry["improvement_pct"], low, high))
            paper = condition.paper_improvement_pct if condition is not None else None
            row.append("—" if paper is None else f"{paper:.1f} %")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def against_the_paper(document: dict[str, Any]) -> str:
    """Where each measured Table 2 cell and each channel's encoding order stand against the
    paper's: the paper's improvement inside or outside our 95 % CI, and whether discrete
    beats continuous as in the paper (every one of the paper's channels has discrete above
    continuous) and whether that is significant (Mann–Whitney p < 0.05)."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = _table_head("scenario", "condition", "ours [95 % CI]", "paper", "the paper's value is")
    for key, by_condition in groups.items():
        for name, entry in by_condition.items():
            condition = get_condition(name)
            paper = condition.paper_improvement_pct
            t = entry["train_return"]
            low, high = t["improvement_ci_low"], t["improvement_ci_high"]
            if paper is None or entry["improvement_pct"] is None or low is None or high is None:
                continue
            where = (
                "inside it" if low <= paper <= high else ("below it" if paper < low else "above it")
            )
            lines.append(
                f"| {labels[key]} | {name} | {_pct(entry['improvement_pct'], low, high)} "
                f"| {paper:.1f} % | {where} |"
            )
    if len(lines) == 2:
        return "_No condition with a paper value here._\n"
    order = [
        "",
        *_table_head(
            "scenario",
            "channel",
            "discrete − continuous",
            "Mann–Whitney p",
            "the paper's order (discrete above)",
        ),
    ]
    for c in document.get("encodings") or []:
        label = labels.get((c["scenario"], c["protocol_id"]), md_text(c["scenario"]))
        p = c["mann_whitney_p"]
        above = (c["difference_pct"] or 0.0) > 0
        if p is not None and p < 0.05:
            verdict = "reproduced, significant" if above else "reversed, significant"
        else:
            verdict = "same sign, not significant" if above else "reversed sign, not significant"
        difference = _pct(c["difference_pct"], c["difference_ci_low"], c["difference_ci_high"])
        order.append(f"| {label} | {c['channel']} | {difference} | {_p(p)} | {verdict} |")
    return "\n".join(lines + (order if len(order) > 3 else [])) + "\n"


ANSWER_ALPHA = 0.05


def title_answer(document: dict[str, Any]) -> str:
    """The paper's title question, one row per scenario, protocol and channel: discrete −
    continuous on the paper's metric with its 95 % CI, Welch p, Holm's p over that
    scenario's comparisons, the MDE at 80 % power, the paper's gap against the interval and
    the answer: shown (Holm p < ``ANSWER_ALPHA``) one way or the other, or not shown with
    what could have been detected."""
    comparisons = document.get("encodings") or []
    if not comparisons:
        return "_No channel here ran with both encodings._\n"
    labels = _labels(_by_protocol(document))
    holm = leaderboard.encoding_holm(comparisons)
    lines = _table_head(
        "scenario",
        "channel",
        "seeds (discrete / continuous)",
        "discrete − continuous [95 % CI]",
        "Welch p",
        "Holm p",
        "MDE",
        "paper",
        "the paper's value is",
        "answer",
    )
    for k, c in enumerate(comparisons):
        label = labels.get((c["scenario"], c["protocol_id"]), md_text(c["scenario"]))
        track: Track = "pendulum" if c["scenario"] == leaderboard.PENDULUM_SCENARIO else "driving"
        low, high = c["difference_ci_low"], c["difference_ci_high"]
        paper = paper_encoding_gap(track, c["channel"])
        if paper is None or low is None or high is None:
            where = "—"
        else:
            where = (
                "inside it" if low <= paper <= high else ("below it" if paper < low else "above it")
            )
        p_holm, mde = holm[k], c["mde_pct"]
        if p_holm is not None and p_holm < ANSWER_ALPHA and (c["difference_pct"] or 0.0) != 0.0:
            better = "discrete" if c["difference_pct"] > 0 else "continuous"
            answer = f"{better} trains better (shown)"
        elif mde is None:
            answer = "not shown (no spread to size a detectable effect)"
        else:
            answer = f"not shown (80 % power only from ±{mde:.1f} %)"
        lines.append(
            f"| {label} | {c['channel']} | {c['n_discrete']} / {c['n_continuous']} "
            f"| {_pct(c['difference_pct'], low, high)} | {_p(c['welch_p'])} | {_p(p_holm)} "
            f"| {'—' if mde is None else f'{mde:.1f} %'} | {_pct(paper)} | {where} | {answer} |"
        )
    return "\n".join(lines) + "\n"


def paper_table_2() -> str:
    """The paper's Table 2 as published (improvement over SAC [%])."""
    lines = _table_head("feedback", "CARLA: steer", "CARLA: head", "pendulum")
    columns: list[tuple[Track, str]] = [("driving", c) for c in channels_of("driving")]
    columns += [("pendulum", c) for c in channels_of("pendulum")]
    for kind in FEEDBACK_TYPES:
        cells = []
        for track, channel in columns:
            condition = find(track, channel, kind)
            paper = condition.paper_improvement_pct if condition is not None else None
            cells.append("—" if paper is None else f"{paper:.1f} %")
        lines.append(f"| {kind} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def significance_table(document: dict[str, Any]) -> str:
    """Per condition against ``sac``: improvement with CI, Welch and Mann–Whitney p, P(X > Y)."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = _table_head(
        "scenario",
        "condition",
        "n seeds (condition / sac)",
        "improvement [95 % CI]",
        "Welch p",
        "Mann–Whitney p",
        "P(improvement)",
    )
    for key, by_condition in groups.items():
        baseline = by_condition.get(BASELINE)
        n_base = str(len(baseline["seeds"])) if baseline else "0"
        for condition, entry in by_condition.items():
            if condition == BASELINE:
                continue
            t = entry["train_return"]
            improvement = _pct(
                entry["improvement_pct"], t["improvement_ci_low"], t["improvement_ci_high"]
            )
            lines.append(
                f"| {labels[key]} | {condition} | {len(entry['seeds'])} / {n_base} "
                f"| {improvement} | {_p(t['welch_p'])} | {_p(t['mann_whitney_p'])} "
                f"| {_fmt(t['prob_improvement'], 2)} |"
            )
    return "\n".join(lines) + "\n"


def encodings_table(document: dict[str, Any]) -> str:
    """Discrete against continuous per scenario, protocol and channel (leaderboard
    ``encodings``): both means, the difference with its CI and the tests."""
    comparisons = document.get("encodings")
    if comparisons is None:
        return (
            "_This leaderboard was written without the comparison of encodings; rebuild it "
            "with `hfbench leaderboard` on the run files._\n"
        )
    if not comparisons:
        return "_No channel here ran with both encodings._\n"
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = _table_head(
        "scenario",
        "channel",
        "n seeds (discrete / continuous)",
        "discrete",
        "continuous",
        "difference [95 % CI]",
        "Welch p",
        "Mann–Whitney p",
        "P(discrete higher)",
    )
    for c in comparisons:
        label = labels.get((c["scenario"], c["protocol_id"]), md_text(c["scenario"]))
        difference = _pct(c["difference_pct"], c["difference_ci_low"], c["difference_ci_high"])
        lines.append(
            f"| {label} | {c['channel']} | {c['n_discrete']} / {c['n_continuous']} "
            f"| {c['discrete_mean']:.1f} | {c['continuous_mean']:.1f} | {difference} "
            f"| {_p(c['welch_p'])} | {_p(c['mann_whitney_p'])} "
            f"| {_fmt(c['prob_discrete_higher'], 2)} |"
        )
    return "\n".join(lines) + "\n"


def aggregate_table(document: dict[str, Any]) -> str:
    """rliable's aggregates over the driving scenarios: IQM and optimality gap per condition."""
    summary = document.get("aggregates")
    if summary is None and any(
        e["scenario"] != leaderboard.PENDULUM_SCENARIO for e in document["entries"]
    ):
        return (
            "_This leaderboard was written without the aggregate over driving scenarios; it "
            "needs the run files (rebuild it with `hfbench leaderboard` on the sweep)._\n"
        )
    if summary is None:
        return "_No driving scenario in this folder._\n"
    lines = _table_head(
        "condition", "scenarios", "runs per scenario", "IQM [95 % CI]", "optimality gap [95 % CI]"
    )
    rows = sorted(summary["conditions"], key=lambda a: condition_order(a["condition"]))
    for a in rows:
        iqm = f"{_fmt(a['iqm'], 2)} [{_fmt(a['iqm_ci_low'], 2)}, {_fmt(a['iqm_ci_high'], 2)}]"
        gap = (
            f"{_fmt(a['optimality_gap'], 2)} [{_fmt(a['optimality_gap_ci_low'], 2)}, "
            f"{_fmt(a['optimality_gap_ci_high'], 2)}]"
        )
        lines.append(f"| {a['condition']} | {a['n_scenarios']} | {a['n_runs']} | {iqm} | {gap} |")
    scenarios = ", ".join(md_text(t["scenario"]) for t in summary["tasks"])
    lines += ["", f"Scenarios: {scenarios}. Scores normalised {summary['normalisation']}."]
    return "\n".join(lines) + "\n"


def returns_table(document: dict[str, Any]) -> str:
    """The three returns of every entry (mean ± std over seeds) and the expert's share."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = _table_head(
        "scenario",
        "condition",
        "seeds",
        "train return, all episodes (paper's metric)",
        "episodes after the window",
        "eval, deterministic policy",
        "expert steps (share)",
    )
    for key, by_condition in groups.items():
        for condition, entry in by_condition.items():
            share = entry["expert_steps"] / entry["steps"] if entry["steps"] else 0.0
            lines.append(
                f"| {labels[key]} | {condition} | {len(entry['seeds'])} "
                f"| {_mean_std(entry['train_return'])} | {_mean_std(entry['post_window_return'])} "
                f"| {_mean_std(entry['eval_return'])} "
                f"| {entry['expert_steps']:.0f} ({100 * share:.1f} %) |"
            )
    return "\n".join(lines) + "\n"


def _cell(value: float | None, low: float | None, high: float | None, digits: int = 1) -> str:
    """``value [low, high]``, the value alone without an interval (one seed), "—" without it."""
    return leaderboard.interval_cell(value, low, high, digits)


def _signed(
    value: float | None, low: float | None = None, high: float | None = None, unit: str = ""
) -> str:
    """A difference with its sign, ``unit`` and interval: ``+12.3 [-4.0, +28.6]``; "—" without
    it."""
    if value is None:
        return "—"
    text = f"{value:+.1f}{unit}"
    if low is not None and high is not None:
        text += f" [{low:+.1f}, {high:+.1f}]"
    return text


def _mde(stats: dict[str, Any]) -> str:
    """A comparison's minimum detectable effect: ``156.4 (31 %)``, or "—"."""
    return leaderboard.mde_cell(stats)


SATURATED_NOTE = (
    "**saturated**: the mean training return is within 10 % of the lap cap (the largest "
    "return of a completed training lap over the protocol's runs), where the paper's metric "
    "cannot grow much whatever the feedback does."
)


def measures_table(document: dict[str, Any]) -> str:
    """The measures that resolve per entry (docs/design-notes.md, Measures that resolve):
    first lap after the window, step-matched after-window return, AUC, eval lap time and
    lateral offset, and the saturation flag; with the protocols' common step ranges."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = [
        "| scenario | condition | seeds | first lap after window: episode (median) "
        "| env step (median) | step-matched return [95 % CI] | AUC return [95 % CI] "
        "| eval lap [s] [95 % CI] | eval mean abs. lateral offset [m] [95 % CI] | saturated |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    ranges: list[str] = []
    saturated: list[str] = []
    for key, by_condition in groups.items():
        for condition, entry in by_condition.items():
            if "step_matched_return" not in entry:
                return (
                    "_This leaderboard was written without the measures that resolve; rebuild "
                    "it with `hfbench leaderboard` on the run files._\n"
                )
            driving = key[0] != leaderboard.PENDULUM_SCENARIO
            first_lap = entry["first_lap_after_window"] if driving else None
            flag = entry["saturated"]
            if flag:
                saturated.append(f"{labels[key]} {condition}")
            lines.append(
                f"| {labels[key]} | {condition} | {len(entry['seeds'])} "
                f"| {leaderboard.first_lap_cell(first_lap)} "
                f"| {leaderboard.first_lap_cell(first_lap, 'median_step')} "
                f"| {leaderboard.measure_cell(entry['step_matched_return'])} "
                f"| {leaderboard.measure_cell(entry['auc_return'])} "
                f"| {leaderboard.measure_cell(entry['eval_lap_time'])} "
                f"| {leaderboard.measure_cell(entry['eval_abs_lateral'], 2)} "
                f"| {'—' if flag is None else ('**yes**' if flag else 'no')} |"
            )
        first = next(iter(by_condition.values()))
        matched, auc = first["step_matched_return"]["range"], first["auc_return"]["range"]
        span = "none common" if matched is None else f"{matched['low']:,}–{matched['high']:,}"
        auc_span = "none common" if auc is None else f"{auc['low']:,}–{auc['high']:,}"
        cap = first["lap_cap"]
        ranges.append(
            f"- {labels[key]}: step-matched episodes start in {span} env steps; AUC over "
            f"{auc_span} env steps; lap cap {_fmt(cap)}"
        )
    notes = [
        "",
        *ranges,
        "",
        SATURATED_NOTE
        + (" Saturated here: " + ", ".join(saturated) + "." if saturated else " None here."),
    ]
    return "\n".join(lines + notes) + "\n"


def comparisons_table(document: dict[str, Any]) -> str:
    """Every comparison (each condition against ``sac``, and discrete against continuous per
    channel) as a difference of means with its Welch 95 % CI and the minimum detectable effect
    at 80 % power (two-sided alpha 0.05), on the paper's metric and the step-matched return."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = [
        "| scenario | comparison | seeds | paper's metric: difference [95 % CI] | MDE (% of "
        "reference) | step-matched return: difference [95 % CI] | MDE (% of reference) "
        "| AUC: difference [95 % CI] | MDE (% of reference) |",
        "|---|---|---|---|---|---|---|---|---|",
    ]

    def row(label: str, name: str, seeds: str, *compared: dict[str, Any]) -> str:
        cells = [label, name, seeds]
        for stats in compared:  # the paper's metric, step-matched return, AUC
            low, high = stats.get("difference_ci_low"), stats.get("difference_ci_high")
            cells += [_signed(stats.get("difference"), low, high), _mde(stats)]
        return "| " + " | ".join(cells) + " |"

    for key, by_condition in groups.items():
        baseline = by_condition.get(BASELINE)
        n_base = len(baseline["seeds"]) if baseline else 0
        for condition, entry in by_condition.items():
            if condition == BASELINE or "step_matched_return" not in entry:
                continue
            seeds = f"{len(entry['seeds'])} / {n_base}"
            measured = (entry["step_matched_return"], entry["auc_return"])
            lines.append(
                row(labels[key], f"{condition} − sac", seeds, entry["train_return"], *measured)
            )
    for c in document.get("encodings") or []:
        if "measures" not in c:
            continue
        label = labels.get((c["scenario"], c["protocol_id"]), md_text(c["scenario"]))
        paper = {
            "difference": c["difference"],
            "difference_ci_low": c["difference_return_ci_low"],
            "difference_ci_high": c["difference_return_ci_high"],
            "mde": c["mde"],
            "mde_pct": c["mde_pct"],
        }
        seeds = f"{c['n_discrete']} / {c['n_continuous']}"
        measured = (c["measures"]["step_matched_return"], c["measures"]["auc_return"])
        lines.append(row(label, f"{c['discrete']} − {c['continuous']}", seeds, paper, *measured))
    if len(lines) == 2:
        return "_No comparison here._\n"
    return "\n".join(lines) + "\n"


class PublishedRun(NamedTuple):
    """What the regeneration command needs of a run, rebuilt from a leaderboard entry (a
    published folder keeps its leaderboard, not its run files)."""

    run_id: str
    scenario: str
    protocol_id: str
    condition: str
    seed: int
    config: RunConfig


def runs_from_leaderboard(document: dict[str, Any]) -> list[PublishedRun]:
    """One :class:`PublishedRun` per (entry, seed) of a leaderboard document."""
    out = []
    for e in document["entries"]:
        oracles = e.get("oracles") or {}
        for seed in e["seeds"]:
            config = RunConfig(
                scenario=e["scenario"],
                condition=e["condition"],
                seed=seed,
                steps=e["steps"],
                episodes=e.get("episodes"),
                feedback_steps=e["feedback_steps"],
                period=e["period"],
                bins=e["bins"],
                obs=e["obs"],
                eval_episodes=e.get("eval_episodes", 0),
                steer_oracle=oracles.get("steer") or default_of("steer_oracle"),
                head_oracle=oracles.get("head") or default_of("head_oracle"),
                trainer=LATER_FIELDS["trainer"],  # entries name no trainer: as before one did
            )
            run_id = f"{e['protocol_id']}/{e['condition']}/{seed}"
            out.append(PublishedRun(run_id, e["scenario"], e["protocol_id"], e["condition"],
                                    seed, config))  # fmt: skip
    return out


def regenerate_command(
    runs: list[RunRecord] | list[PublishedRun], folder: Path, eval_episodes: bool = True
) -> str:
    """The ``hfbench run`` command that reproduces a set of runs of one protocol.

    Args:
        runs: Run records of one (scenario, protocol).
        folder: The sweep folder (``--out``).
        eval_episodes: Whether the runs' ``--eval-episodes`` is known (a leaderboard written
            before it kept the value lacks it); if not, the flag is left out.

    Returns:
        One shell command line; equal configs give equal run ids, so rerunning it on the
        folder itself does no work.
    """
    config = runs[0].config
    conditions = sorted({r.condition for r in runs}, key=condition_order)
    n_seeds = max(r.seed for r in runs) + 1
    words = ["hfbench", "run"]
    if config.net:
        words += ["--net", config.net]
        if config.route:
            words += ["--route", ",".join(config.route)]
        if config.vclass != "passenger":
            words += ["--vclass", config.vclass]
    else:
        words += ["--scenario", config.scenario]
    words += [
        "--conditions", ",".join(conditions),
        "--seeds", str(n_seeds),
        *(("--episodes", str(config.episodes)) if config.episodes
          else ("--steps", str(config.steps))),
        "--feedback-steps", str(config.feedback_steps),
        "--period", str(config.period),
        "--bins", str(config.bins),
        "--obs", config.obs,
    ]  # fmt: skip
    if eval_episodes:
        words += ["--eval-episodes", str(config.eval_episodes)]
    if config.expert_acts != 1:
        words += ["--expert-acts", str(config.expert_acts)]
    if config.encoder:
        words += ["--encoder", config.encoder]
    # Both are part of the run id; the CLI's default trainer is batched at auto precision.
    if config.trainer == "batched":
        words += ["--precision", config.precision]
    else:
        words += ["--trainer", config.trainer]
    for name in ORACLE_FIELDS:
        if getattr(config, name) != default_of(name):
            words += ["--" + name.replace("_", "-"), getattr(config, name)]
    words += ["--out", str(folder)]
    return shlex.join(words)


def _commands(
    runs: list[RunRecord] | list[PublishedRun], folder: Path, eval_episodes: bool = True
) -> list[tuple[str, str]]:
    """(note, command) per (scenario, protocol) of the folder."""
    groups: dict[tuple[str, str], list[Any]] = defaultdict(list)
    for run in {r.run_id: r for r in runs}.values():
        groups[(run.scenario, run.protocol_id)].append(run)
    out = []
    for _, group in sorted(groups.items()):
        n_seeds = max(r.seed for r in group) + 1
        per_condition: dict[str, set[int]] = defaultdict(set)
        for run in group:
            per_condition[run.condition].add(run.seed)
        partial = sorted(c for c, s in per_condition.items() if s != set(range(n_seeds)))
        note = ""
        if partial:
            note = (
                f"This folder lacks some of seeds 0–{n_seeds - 1} of {', '.join(partial)}; "
                "the command runs them all."
            )
        if not eval_episodes:
            note = (
                f"{note} The leaderboard does not record `--eval-episodes` (part of each run "
                "id): add the value the runs used."
            ).strip()
        out.append((note, regenerate_command(group, folder, eval_episodes)))
    return out


def _plots(folder: Path, runs_mtime: float | None) -> list[Path]:
    """The PNGs under ``folder/plots``, drawn anew if missing or older than a run file (with
    no run files, ``runs_mtime`` None, those there are kept)."""
    out = folder / PLOTS_FOLDER
    pngs = sorted(out.glob("*.png"))
    if runs_mtime is None and pngs:
        return pngs
    if not pngs or runs_mtime is None or min(p.stat().st_mtime for p in pngs) < runs_mtime:
        # write_report has already reported (or refused) the invalid run files
        drawn = plots.plot_folder(folder, out, skip_invalid=True, report_invalid=False)
        pngs = sorted(p for p in drawn if p.suffix == ".png")
    return pngs


FIGURE_SECTIONS = (
    ("curves_", "Learning curves (paper Figures 3–6 and 12)"),
    ("improvement_", "Improvement over sac (Table 2 as a picture)"),
    (plots.AGGREGATES_STEM, "Aggregate over the driving scenarios (rliable)"),
    (plots.PROFILES_STEM, "Performance profiles over the driving scenarios (rliable)"),
    ("trajectories_", "Trajectories of one seed (paper Figures 7–11)"),
)


def _figure_lines(folder: Path, png: Path) -> list[str]:
    """A figure's image line (relative to ``folder``), with its SVG linked where it exists."""
    link = Path(os.path.relpath(png, folder)).as_posix()
    svg = png.with_suffix(".svg")
    extra = f" ([SVG]({Path(os.path.relpath(svg, folder)).as_posix()}))" if svg.exists() else ""
    return [f"![{png.stem}]({link}){extra}", ""]


def _title_figure(folder: Path, pngs: list[Path]) -> list[str]:
    """The title question's forest plot (``plots.plot_title_question``), where it was drawn."""
    for png in pngs:
        if png.stem == plots.TITLE_QUESTION_STEM:
            return _figure_lines(folder, png)
    return []


def _figures(folder: Path, pngs: list[Path]) -> list[str]:
    lines: list[str] = []
    for prefix, title in FIGURE_SECTIONS:
        chosen = [p for p in pngs if p.name.startswith(prefix)]
        if not chosen:
            continue
        lines += [f"### {title}", ""]
        for png in chosen:
            lines += _figure_lines(folder, png)
    return lines


def _trainer_equivalence(folder: Path) -> list[str]:
    """The trainer-equivalence section, where ``folder`` holds its JSON (and figure)."""
    path = folder / trainer_equivalence.JSON_FILE
    if not path.is_file():
        return []
    try:
        document = parse_json(read_text(path, folder))
        text = trainer_equivalence.section(document)
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise UserError(f"{path} is not a trainer-equivalence file: {error}") from None
    lines = ["## Trainer equivalence: `--trainer batched` against `sb3`", "", text]
    png = folder / PLOTS_FOLDER / f"{trainer_equivalence.PLOT_STEM}.png"
    if png.is_file():
        lines += [f"![{png.stem}]({PLOTS_FOLDER}/{png.name})", ""]
    return lines


def _open_questions(folder: Path) -> list[str]:
    """The open-questions section, where ``folder`` holds its JSON (figures in plots/)."""
    path = folder / open_questions.JSON_FILE
    if not path.is_file():
        return []
    try:
        text = open_questions.section(parse_json(read_text(path, folder)))
    except (OSError, ValueError, KeyError, TypeError) as error:
        raise UserError(f"{path} is not an open-questions file: {error}") from None
    return ["## The paper's open questions (its Sec. 9)", "", text]


def _provenance(runs: list[RunRecord], document: dict[str, Any]) -> list[str]:
    """Versions, machines, commits and run count; machines from the leaderboard without runs."""
    lines = []
    version_sets = document["provenance"]["versions"]
    for versions in version_sets:
        keys = ("hfbench", "stable-baselines3", "torch", "gymnasium", "numpy")
        text = ", ".join(f"{k} {md_text(versions.get(k) or '?')}" for k in keys if k in versions)
        lines.append(f"- versions: {text}")
    if len(version_sets) > 1:
        lines.append("- **the runs were made with different package versions**")
    machines = sorted(
        {(r.machine["cpu"], r.machine.get("cores"), r.machine.get("python")) for r in runs},
        key=str,
    )
    for cpu, cores, python in machines:
        lines.append(f"- CPU: {md_text(cpu)} ({md_text(cores)} cores), Python {md_text(python)}")
    if not runs:
        lines += [f"- CPU: {md_text(cpu)}" for cpu in document["provenance"]["machine"]]
    commits = ", ".join(md_text(c) for c in document["provenance"]["git_commits"])
    lines.append(f"- git commit: {commits}")
    lines.append(f"- run files: {document['provenance']['runs']}")
    return lines


HOW_TO_READ = """\
- **Improvement** is the paper's metric: the mean training return over *all* training episodes
  of a condition (averaged over seeds) against that of `sac`, as
  `100 · (mean − mean_sac) / |mean_sac|`. Below 10 seeds in either group its interval is
  Welch's 95 % interval of the difference of means over `|mean_sac|` (it excludes 0 exactly
  when Welch p < 0.05); from 10 seeds on a 95 % percentile bootstrap over seeds, each group
  resampled on its own. Means get Student-t intervals. One seed gets no interval at all.
- **Measures that resolve** (docs/design-notes.md): the paper's metric counts the expert's
  work and saturates where a lap ends the episode, so each entry also gives the first lap
  begun after the window, the mean return of episodes that start in one env-step range
  common to every condition (step-matched), the area under the return-vs-step curve over a
  common range, and the evaluation's lap time and lateral offset. Each comparison states its
  minimum detectable effect (MDE): the true difference a Welch test would find with 80 %
  power at these seeds and spreads; a difference well below it is not evidence of none.
- **The training return during the feedback window includes the expert's actions.** Inside the
  window the expert acts on one step in `period`, so those episodes measure the expert as much
  as the agent. The returns table therefore also gives the mean return of episodes that start
  after the window (what SAC itself learned) and the return of the deterministic policy at the
  end (eval). A large improvement with no gain after the window is the expert's, not SAC's.
- The learning curves show each condition's interquartile mean (IQM) over seeds with its 95 %
  stratified bootstrap CI (rliable), twice: against the episode index (the paper's axis; only
  episodes every seed reached, so a condition with long episodes has a short curve) and against
  env steps (the return of the latest finished episode), where all conditions share the budget.
  The dashed lines mark the end of the feedback window. The std over seeds is in the tables.
- **Across driving scenarios** each scenario's per-seed scores are normalised to [0, 1]
  (0 = the lowest seed of any condition there, 1 = the highest), then rliable gives the IQM and
  the optimality gap (mean shortfall from 1) over all runs of all scenarios, and performance
  profiles (the fraction of runs above each normalised score). The normalisation is relative to
  the sweep, so compare conditions within one report.
- With few seeds the intervals are wide and the tests have little power; the significance table
  gives the number of seeds behind each comparison, and the comparisons table the MDE.
- The paper's numbers come from 10 seeds, a human driver in CARLA (steer, head) and an
  algorithmic expert on the pendulum; our driving scenarios are SUMO tracks with oracle experts,
  so compare the direction and order of the effects, not their size.
- **The paper's pendulum figures are not episode returns.** An InvertedPendulum episode pays 1
  per step for at most 1000 steps, so no episode returns more than 1000, yet the paper reports
  946.9 (SAC), 1360.1 (continuous) and 1656 (discrete); its pendulum metric must sum over more
  than one episode, and the paper does not say how. hfbench's pendulum metric is the same as
  its driving one, the mean return per training episode (at most 1000), so only the
  improvement percentages, not the returns, can be set beside the paper's; they also depend
  on the budget: the shorter it is, the lower SAC's mean and the larger the relative gain.
"""


def write_report(folder: Path, skip_invalid: bool = False, html: bool = False) -> Path:
    """Write ``folder/report.md`` from the run files of a sweep folder.

    A published folder without run files is reported from its ``leaderboard.json``: the
    tables as they were, the figures that are there, the commands without what the
    leaderboard does not keep.

    Args:
        folder: The sweep folder (``folder/runs/*.json``). Figures under ``folder/plots`` are
            drawn if missing or older than the newest run file.
        skip_invalid: Write the report without invalid run files (each is named on stderr)
            instead of raising.
        html: Also write ``folder/report.html``, one self-contained page (``report_html``).

    Returns:
        The path of the report (the Markdown one).

    Raises:
        UserError: No run files under ``folder/runs`` and no leaderboard, or the folder
            cannot be written.
        InvalidRunFiles: Some run file is invalid and ``skip_invalid`` is False.
    """
    if folder.is_dir():
        ensure_writable(folder)  # before the work (load_sweep names a missing folder)
    runs, document = load_sweep(folder, skip_invalid, leaderboard_only=True)
    source = f"`{runs_dir(folder).as_posix()}/*.json`"
    runs_mtime = None
    known_eval = True
    commands_of: list[Any] = runs
    if runs:
        runs_mtime = max(p.stat().st_mtime for p in runs_dir(folder).glob("*.json"))
    else:  # published results: the run files are not committed, the leaderboard is
        source = f"`{(folder / leaderboard.LEADERBOARD_FILE).as_posix()}` (no run files here)"
        commands_of = runs_from_leaderboard(document)
        known_eval = all("eval_episodes" in e for e in document["entries"])
    pngs = _plots(folder, runs_mtime)
    scenarios = sorted({r.scenario for r in commands_of})
    lines = [
        f"# hfbench report: {folder.name or folder.resolve().name}",
        "",
        f"{document['provenance']['runs']} runs of {', '.join(map(md_text, scenarios))}; "
        "generated from "
        f"{source} by `hfbench report` (do not edit by hand).",
        "",
        "## How to read this",
        "",
        HOW_TO_READ,
        "## The title question: does discrete feedback train better than continuous?",
        "",
        "Per scenario, protocol and channel: the paper's metric of the discrete condition "
        "against the continuous one, `100 · (discrete − continuous) / |continuous|` with its "
        "95 % CI (Welch below 10 seeds, else bootstrap); Holm's adjustment runs over each "
        "scenario's comparisons; shown means Holm p < 0.05; the MDE is the difference a "
        "two-sided Welch test at 0.05 detects with 80 % power for these seeds and spreads; "
        "the paper's value is its discrete − continuous in the same unit, from its Table 2.",
        "",
        title_answer(document),
        *_title_figure(folder, pngs),
        "## Table 2: improvement over SAC",
        "",
        "Ours (95 % CI: Welch below 10 seeds, else bootstrap) beside the paper's value for "
        "the same kind of feedback:",
        "",
        table_2(document),
        "The paper's Table 2 as published:",
        "",
        paper_table_2(),
        "### Against the paper",
        "",
        "Each of our improvements against the paper's for the same kind of feedback, and each",
        "channel's discrete condition against its continuous one (the paper has discrete above",
        'continuous on every channel). results/README.md, "Published results", discusses the',
        "differences and what was measured about them.",
        "",
        against_the_paper(document),
        *cross_check_section(document, _labels(_by_protocol(document))),
        "## Significance against sac",
        "",
        significance_table(document),
        "## Discrete against continuous (the paper's question)",
        "",
        "The paper's metric of each channel's discrete condition against its continuous one;",
        "the difference is `100 · (discrete − continuous) / |continuous|`.",
        "",
        encodings_table(document),
        "## Returns: training, after the feedback window, evaluation",
        "",
        "Mean ± std over seeds [return per episode].",
        "",
        returns_table(document),
        "## Measures that resolve",
        "",
        "Means over seeds with Student-t 95 % CIs (first laps: the median over the seeds that "
        "had one); definitions in docs/design-notes.md, Measures that resolve.",
        "",
        measures_table(document),
        "## Comparisons and their minimum detectable effects",
        "",
        "Differences of means [return per episode] with Welch 95 % CIs; the MDE at 80 % power "
        "(two-sided alpha 0.05, Welch, noncentral t) for these seeds and spreads, also as % of "
        "the reference's mean (`sac`, or the continuous condition).",
        "",
        comparisons_table(document),
        "## Across driving scenarios (rliable)",
        "",
        aggregate_table(document),
        *_trainer_equivalence(folder),
        *_open_questions(folder),
        "## Figures",
        "",
        *(
            []
            if runs_mtime is not None
            else [
                "This folder holds no run files: the learning curves and trajectories below are "
                "those drawn when it did (their titles say what they show); the improvement bars "
                "are drawn from the leaderboard.",
                "",
            ]
        ),
        *_figures(folder, pngs),
        "## Regenerate",
        "",
    ]
    for note, command in _commands(commands_of, folder, known_eval):
        if note:
            lines += [note, ""]
        lines += [*code_block([command, f"hfbench report {shlex.quote(str(folder))}"], "sh"), ""]
    lines += ["## Provenance", "", *_provenance(runs, document), ""]
    path = folder / REPORT_FILE
    text = "\n".join(lines)
    with atomic_open(path, "w") as f:  # a new temp file: no planted link is written through
        f.write(text)
    if html:
        write_html(folder, text, lines[0].removeprefix("# "))
    return path
