"""Figures of a sweep: learning curves (paper Figures 3–6, 12) as IQM with 95 % CIs,
improvement over ``sac`` with its bootstrap CI beside the paper's Table 2, driving trajectories
(Figures 7–11), and rliable's aggregate IQM / optimality gap and performance profiles over the
driving scenarios. The numbers come from ``curves``, ``statistics`` and ``aggregate``; this
module only draws.

Every figure is drawn on a ``Figure`` bound to the Agg canvas (no pyplot, no display, no
global backend switch) and written as PNG and SVG; each function returns the paths it wrote.
"""

from __future__ import annotations

import sys
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.container import Container
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from hfbench.analysis import aggregate, leaderboard
from hfbench.analysis.curves import iqm_by_episode, iqm_by_steps, window_end_episode
from hfbench.analysis.protocol_labels import protocol_tags, settings_from_entries
from hfbench.protocol.conditions import (
    BASELINE,
    Track,
    colour,
    condition_order,
    paper_encoding_gap,
    paper_improvement,
)
from hfbench.records.run_files import ensure_writable, runs_dir, validate
from hfbench.records.run_record import RunRecord, load_records
from hfbench.records.untrusted_files import read_text
from hfbench.scenarios.common.atomic_file import atomic_path
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.common.strict_json import parse_json

PLOTS_FOLDER = "plots"
FORMATS = ("png", "svg")
DPI = 150  # [dots per inch] of the PNGs
TRAJECTORY_EPISODES = 50  # Figure 7 shows the first 50 episodes of one seed
CURVE_POINTS = 200  # step-grid points of the learning curves
CURVE_RESAMPLES = 500  # bootstrap resamples of a curve's CI band
PROFILE_TAUS = np.linspace(0.0, 1.0, 101)  # thresholds of the performance profiles
AGGREGATES_STEM = "aggregate_driving"
PROFILES_STEM = "profiles_driving"
TITLE_QUESTION_STEM = "title_question"  # discrete − continuous, every comparison
SHOWN_ALPHA = 0.05  # Holm p below it: the report's "shown"
SHOWN_COLOUR = "tab:red"


def _new_figure(width: float, height: float) -> Figure:
    figure = Figure(figsize=(width, height), layout="constrained")
    FigureCanvasAgg(figure)
    return figure


def _save(figure: Figure, out: Path, stem: str) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in FORMATS:
        path = out / f"{stem}.{fmt}"
        # No timestamp in the files, so a rerun on the same runs writes the same SVG.
        metadata = {"Date": None} if fmt == "svg" else {}
        # Through a new temp file: a planted link at ``path`` is replaced, never written through.
        with atomic_path(path) as temp:
            figure.savefig(temp, format=fmt, dpi=DPI, metadata=metadata)
        paths.append(path)
    return paths


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "-" for c in text)


def _tag_slug(tag: str) -> str:
    """A protocol tag in a file name: ``latent, dynamic`` -> ``latent_dynamic``, ``μ 0.6``
    -> ``mu0.6``, ``(ab12cd34)`` -> ``ab12cd34``."""
    words = tag.replace("μ ", "mu").replace("(", " ").replace(")", " ").replace(",", " ")
    return "_".join(_slug(word) for word in words.split())


def _group(runs: list[RunRecord]) -> dict[tuple[str, str], dict[str, list[RunRecord]]]:
    """Runs by (scenario, protocol) and condition, ``sac`` first, seeds in order."""
    groups: dict[tuple[str, str], dict[str, list[RunRecord]]] = defaultdict(
        lambda: defaultdict(list)
    )
    unique = {r.run_id: r for r in runs}
    for run in sorted(unique.values(), key=lambda r: condition_order(r.condition)):
        groups[(run.scenario, run.protocol_id)][run.condition].append(run)
    for by_condition in groups.values():
        for seeds in by_condition.values():
            seeds.sort(key=lambda r: r.seed)
    return dict(sorted(groups.items()))


def _stem(kind: str, scenario: str, tag: str, tail: str = "") -> str:
    """File stem such as ``curves_pendulum``, ``curves_curvy_loop_latent`` or
    ``trajectories_hairpin_sac_seed0``; ``tag`` tells a scenario's protocols apart
    (``protocol_labels.protocol_tags``)."""
    stem = f"{kind}_{_slug(scenario)}"
    if tag:
        stem += f"_{_tag_slug(tag)}"
    return f"{stem}_{_slug(tail)}" if tail else stem


def _budget(
    steps: int, feedback_steps: int, period: int, acts: int = 1, episodes: int | None = None
) -> str:
    """One line of the protocol, e.g. "budget 8000 steps; feedback window 5000 steps, ..."
    (with an episode budget: "budget 90 episodes; ...")."""
    budget = f"{steps} steps" if episodes is None else f"{episodes} episodes"
    return (
        f"budget {budget}; feedback window {feedback_steps} steps, "
        f"expert acts on {acts} step(s) in {period}"
    )


def _step_horizon(by_condition: dict[str, list[RunRecord]]) -> int:
    """Where the env-step axis ends [steps]: the step budget, or with an episode budget
    (each run ends at its own step) the step at which the longest run ended."""
    config = next(iter(by_condition.values()))[0].config
    if config.episodes is None:
        return config.steps
    ends = [
        r.episodes.end_steps()[-1]
        for runs in by_condition.values()
        for r in runs
        if r.episodes.lengths
    ]
    return max(ends, default=config.steps)


def _seeds_text(counts: set[int]) -> str:
    """``{3}`` → "3 seeds", ``{1}`` → "1 seed", ``{2, 3}`` → "2/3 seeds"."""
    text = "/".join(str(n) for n in sorted(counts))
    return f"{text} seed" if counts == {1} else f"{text} seeds"


def _plain(text: str) -> str:
    """A file's string (a scenario name) as figure text matplotlib draws as it is: its
    dollar signs escaped, so that none starts mathtext (``$\\foo{$`` raised a parse error)."""
    return text.replace("$", r"\$")


def _over(scenarios: list[str], n_runs: set[int]) -> str:
    """``over 2 scenario(s) (a, b), 10 runs each`` for the aggregate figures' titles."""
    runs = _seeds_text(n_runs).replace("seed", "run")
    return f"over {len(scenarios)} scenario(s) ({_plain(', '.join(scenarios))}), {runs} each"


def plot_learning_curves(
    scenario: str, by_condition: dict[str, list[RunRecord]], out: Path, stem: str
) -> list[Path]:
    """IQM over seeds of the training return with its 95 % stratified bootstrap CI, one line
    per condition: against the episode index (left, as in the paper's figures) and against env
    steps (right). The std over seeds stays in the report's tables.

    Args:
        scenario: Scenario name, for the title.
        by_condition: Run records of one protocol by condition (``sac`` first).
        out: Folder to write to.
        stem: File name without extension.

    Returns:
        The PNG and SVG paths.
    """
    figure = _new_figure(12.0, 5.2)
    by_episode, by_step = figure.subplots(1, 2, sharey=True)
    config = next(iter(by_condition.values()))[0].config
    horizon = _step_horizon(by_condition)
    grid = np.linspace(0, horizon, CURVE_POINTS)
    seed = leaderboard.BOOTSTRAP_SEED
    has_window = False
    for condition, runs in by_condition.items():
        c = colour(condition)
        returns = [r.episodes.returns for r in runs]
        episode, iqm, low, high = iqm_by_episode(returns, seed, CURVE_RESAMPLES)
        label = f"{condition} ({_seeds_text({len(runs)})}, {episode.size} common episodes)"
        by_episode.plot(episode, iqm, color=c, linewidth=1.6, label=label)
        by_episode.fill_between(episode, low, high, color=c, alpha=0.2, lw=0)
        ends_per_seed = [r.episodes.end_steps() for r in runs]
        iqm, low, high = iqm_by_steps(ends_per_seed, returns, grid, seed, CURVE_RESAMPLES)
        by_step.plot(grid, iqm, color=c, linewidth=1.6)
        by_step.fill_between(grid, low, high, color=c, alpha=0.2, lw=0)
        window_ends = (
            window_end_episode(r.episodes.start_steps, r.config.feedback_steps) for r in runs
        )
        ends = [e for e in window_ends if e is not None]
        if condition != BASELINE.name and ends:
            by_episode.axvline(float(np.mean(ends)), color=c, linestyle="--", lw=1.0, alpha=0.8)
            has_window = True
    if has_window:
        by_step.axvline(config.feedback_steps, color="black", linestyle="--", linewidth=1.0)
        # One legend entry explains every dashed line.
        by_episode.plot(
            [], [], color="black", linestyle="--", lw=1.0, label="end of feedback window"
        )
    by_episode.set_xlabel("episode")
    by_episode.set_ylabel("return per episode")
    by_episode.set_title("against episode (paper's axis)", fontsize="medium")
    by_episode.set_xlim(left=1)
    by_step.set_xlabel("env steps [steps]")
    by_step.set_title("against env steps (latest finished episode)", fontsize="medium")
    by_step.set_xlim(0, horizon)
    for ax in (by_episode, by_step):
        ax.grid(alpha=0.3)
    seeds = _seeds_text({len(runs) for runs in by_condition.values()})
    budget = _budget(
        config.steps, config.feedback_steps, config.period, config.expert_acts, config.episodes
    )
    name = scenario if scenario == leaderboard.PENDULUM_SCENARIO else f"{scenario} ({config.obs})"
    name = _plain(name)
    figure.suptitle(
        f"{name}: training return, IQM and 95 % bootstrap CI over {seeds}\n{budget}",
        fontsize="large",
    )
    figure.legend(loc="outside lower center", ncols=min(3, len(by_condition) + 1), fontsize="small")
    return _save(figure, out, stem)


def plot_aggregates(summary: dict[str, Any], out: Path, stem: str) -> list[Path]:
    """rliable's aggregate figure: IQM and optimality gap of the normalised scores over every
    driving scenario, a point and its 95 % stratified bootstrap CI per condition.

    Args:
        summary: The leaderboard's ``aggregates`` section.
        out: Folder to write to.
        stem: File name without extension.

    Returns:
        The PNG and SVG paths.
    """
    rows = sorted(summary["conditions"], key=lambda a: condition_order(a["condition"]))
    figure = _new_figure(9.0, 1.6 + 0.5 * len(rows))
    axes = figure.subplots(1, 2, sharey=True)
    y = np.arange(len(rows))[::-1]
    panels = (
        ("iqm", "IQM (higher is better)"),
        ("optimality_gap", "optimality gap (lower is better)"),
    )
    for ax, (key, title) in zip(axes, panels, strict=True):
        for i, row in zip(y, rows, strict=True):
            point, low, high = row[key], row[f"{key}_ci_low"], row[f"{key}_ci_high"]
            if point is None or low is None or high is None:
                continue
            c = colour(row["condition"])
            # rliable's interval plot: a bar spanning the CI, a black tick at the point.
            ax.barh(i, max(high - low, 0.005), left=low, height=0.6, color=c, alpha=0.75)
            ax.vlines(point, i - 0.3, i + 0.3, color="black", linewidth=2)
        ax.set_title(title, fontsize="medium")
        ax.set_xlabel("normalised score")
        ax.set_xlim(-0.02, 1.02)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(y, [r["condition"] for r in rows])
    scenarios = [t["scenario"] for t in summary["tasks"]]
    figure.suptitle(
        f"driving, aggregate {_over(scenarios, {r['n_runs'] for r in rows})}: "
        f"point and 95 % CI\n{summary['normalisation']}",
        fontsize="small",
    )
    return _save(figure, out, stem)


def plot_performance_profiles(
    matrices: dict[str, np.ndarray], tasks: list[str], out: Path, stem: str
) -> list[Path]:
    """rliable's performance profiles: the fraction of runs (over all driving scenarios) whose
    normalised score exceeds each threshold, with 95 % stratified bootstrap CI bands.

    Args:
        matrices: Per condition, normalised scores of shape ``(n_runs, n_tasks)``.
        tasks: The scenario of each task column, for the title.
        out: Folder to write to.
        stem: File name without extension.

    Returns:
        The PNG and SVG paths.
    """
    from rliable import plot_utils  # imports seaborn and pyplot: only when drawing this

    profiles, cis = aggregate.performance_profiles(
        matrices, PROFILE_TAUS, leaderboard.BOOTSTRAP_SEED, CURVE_RESAMPLES
    )
    order = sorted(profiles, key=condition_order)
    figure = _new_figure(7.5, 5.0)
    ax = figure.add_subplot()
    plot_utils.plot_performance_profiles(
        {c: profiles[c] for c in order},
        PROFILE_TAUS,
        performance_profile_cis={c: cis[c] for c in order},
        ax=ax,
        colors={c: colour(c) for c in order},
        xlabel=r"normalised score $\tau$",
        ylabel=r"fraction of runs with score $> \tau$",
        labelsize="medium",
        ticklabelsize="small",
    )
    ax.legend(fontsize="small", loc="lower left")
    n_runs = {m.shape[0] for m in matrices.values()}
    ax.set_title(
        f"driving: performance profiles {_over(tasks, n_runs)},\n95 % CI bands", fontsize="small"
    )
    return _save(figure, out, stem)


def _improvement_entries(
    document: dict[str, Any],
) -> dict[tuple[str, str], list[dict[str, Any]]]:
    """Leaderboard entries other than ``sac`` by (scenario, protocol)."""
    out: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for entry in sorted(document["entries"], key=lambda e: condition_order(e["condition"])):
        if entry["condition"] != BASELINE.name:
            out[(entry["scenario"], entry["protocol_id"])].append(entry)
    return dict(out)


def plot_improvement(
    scenario: str, entries: list[dict[str, Any]], out: Path, stem: str
) -> list[Path]:
    """Improvement of the mean training return over ``sac`` per condition (Table 2 as bars).

    Args:
        scenario: Scenario name, for the title and the paper's values.
        entries: Leaderboard entries of one protocol, without ``sac``.
        out: Folder to write to.
        stem: File name without extension.

    Returns:
        The PNG and SVG paths.
    """
    figure = _new_figure(max(4.5, 1.4 * len(entries) + 2.0), 4.5)
    ax = figure.add_subplot()
    x = np.arange(len(entries))
    paper_drawn = False
    for i, entry in enumerate(entries):
        stats = entry["train_return"]
        value = entry["improvement_pct"]
        if value is None:
            ax.text(i, 0, "n/a", ha="center", va="bottom", fontsize="small")
        else:
            low, high = stats["improvement_ci_low"], stats["improvement_ci_high"]
            error = None
            if low is not None and high is not None:
                error = [[max(value - low, 0.0)], [max(high - value, 0.0)]]
            ax.bar(i, value, width=0.6, color=colour(entry["condition"]), alpha=0.85)
            ax.errorbar(i, value, yerr=error, color="black", capsize=5, linewidth=1.2)
            top = value if error is None else value + error[1][0]
            ax.annotate(
                f"{value:+.1f} %",
                (i, max(top, 0.0)),
                xytext=(0, 4),
                textcoords="offset points",
                ha="center",
                va="bottom",
                fontsize="small",
            )
        paper = paper_improvement(entry["condition"])
        if paper is not None:
            ax.plot(
                i, paper, marker="D", markersize=9, markerfacecolor="none",
                markeredgecolor="black", markeredgewidth=1.5, linestyle="none",
            )  # fmt: skip
            paper_drawn = True
    ax.axhline(0.0, color="black", linewidth=0.8)
    ax.set_xticks(x, [e["condition"] for e in entries])
    ax.set_xlim(-0.6, len(entries) - 0.4)
    ax.set_ylabel("improvement of mean training return over sac [%]")
    ax.margins(y=0.12)  # room for the value labels above the bars
    ax.set_xlabel("condition")
    seeds = _seeds_text({len(e["seeds"]) for e in entries})
    ax.set_title(f"{_plain(scenario)}: improvement over sac ({seeds})")
    first = entries[0]
    figure.suptitle(
        _budget(
            first["steps"], first["feedback_steps"], first["period"], episodes=first.get("episodes")
        ),
        fontsize="small",
        color="0.35",
    )
    ax.grid(axis="y", alpha=0.3)
    handles: list[Artist | Container] = [
        ax.errorbar(
            [], [], yerr=[], color="black", capsize=5, label="this sweep, 95 % bootstrap CI"
        )
    ]
    if paper_drawn:
        source = "pendulum" if scenario == "pendulum" else "CARLA"
        handles.append(
            ax.plot(
                [], [], marker="D", markerfacecolor="none", markeredgecolor="black",
                linestyle="none", label=f"paper, Table 2 ({source})",
            )[0]
        )  # fmt: skip
    figure.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small")
    return _save(figure, out, stem)


@dataclass(frozen=True)
class TitleRow:
    """One discrete − continuous comparison of the title question's figure."""

    label: str
    """Scenario, protocol tag and channel, with the seeds (discrete/continuous)."""
    difference: float | None
    """discrete − continuous of the mean training return [% of continuous]."""
    low: float | None
    """Its 95 % CI's lower end [%]."""
    high: float | None
    """Its 95 % CI's upper end [%]."""
    mde: float | None
    """Minimum detectable effect at 80 % power [%]."""
    paper: float | None
    """The paper's discrete − continuous from its Table 2 [%], or None."""
    shown: bool
    """Holm p < ``SHOWN_ALPHA`` within the scenario."""


def title_rows(document: dict[str, Any]) -> list[TitleRow]:
    """The rows of the title question's figure from a leaderboard document's ``encodings``,
    in its order."""
    comparisons = document.get("encodings") or []
    tags = protocol_tags(settings_from_entries(document["entries"]))
    rows = []
    for c, p in zip(comparisons, leaderboard.encoding_holm(comparisons), strict=True):
        tag = tags.get((c["scenario"], c["protocol_id"]), "")
        track: Track = "pendulum" if c["scenario"] == leaderboard.PENDULUM_SCENARIO else "driving"
        rows.append(
            TitleRow(
                label=_plain(f"{c['scenario']} {tag}".rstrip())
                + f": {c['channel']} ({c['n_discrete']}/{c['n_continuous']})",
                difference=c["difference_pct"],
                low=c["difference_ci_low"],
                high=c["difference_ci_high"],
                mde=c["mde_pct"],
                paper=paper_encoding_gap(track, c["channel"]),
                shown=p is not None and p < SHOWN_ALPHA,
            )
        )
    return rows


def plot_title_question(document: dict[str, Any], out: Path, stem: str) -> list[Path]:
    """The title question as a forest plot: per scenario, protocol and channel, discrete −
    continuous of the mean training return [% of continuous] with its 95 % CI (the
    leaderboard's ``encodings``), the band of ±MDE (80 % power) around 0, the paper's value
    from its Table 2, and in red the differences shown (Holm p < ``SHOWN_ALPHA`` within the
    scenario, as in the report's table).

    Args:
        document: A leaderboard document.
        out: Folder to write to.
        stem: File name without extension.

    Returns:
        The PNG and SVG paths; none where no channel ran with both encodings.
    """
    rows = title_rows(document)
    if not rows:
        return []
    n = len(rows)
    figure = _new_figure(8.0, 1.6 + 0.42 * n)
    ax = figure.add_subplot()
    reach = [0.0]
    for i, row in enumerate(rows):
        y = n - 1 - i
        if row.mde is not None:
            ax.fill_betweenx([y - 0.32, y + 0.32], -row.mde, row.mde, color="0.88", linewidth=0)
            reach.append(row.mde)
        if row.difference is not None:
            error = None
            if row.low is not None and row.high is not None:
                error = [
                    [max(row.difference - row.low, 0.0)],
                    [max(row.high - row.difference, 0.0)],
                ]
                reach += [abs(row.low), abs(row.high)]
            ax.errorbar(row.difference, y, xerr=error, fmt="o", capsize=4, markersize=5,
                        color=SHOWN_COLOUR if row.shown else "black")  # fmt: skip
        if row.paper is not None:
            ax.plot(row.paper, y, marker="D", markersize=8, markerfacecolor="none",
                    markeredgecolor="black", linestyle="none")  # fmt: skip
            reach.append(abs(row.paper))
    ax.set_yticks(np.arange(n), [row.label for row in rows][::-1])
    ax.set_ylim(-0.7, n - 0.3)
    ax.axvline(0.0, color="black", linewidth=0.8)
    limit = 1.08 * max(reach)
    ax.set_xlim(-limit, limit)
    ax.set_xlabel("discrete − continuous, mean training return [% of continuous]")
    figure.suptitle("discrete against continuous feedback (seeds: discrete/continuous)")
    ax.grid(axis="x", alpha=0.3)
    handles: list[Artist | Container] = [
        ax.errorbar([], [], xerr=[], fmt="o", color="black", capsize=4,
                    label="this study, 95 % CI (Welch below 10 seeds, else bootstrap)"),
        ax.fill_between([], [], color="0.88", label="± MDE at 80 % power"),
        ax.plot([], [], marker="D", markerfacecolor="none", markeredgecolor="black",
                linestyle="none", label="paper, from its Table 2")[0],
        ax.errorbar([], [], xerr=[], fmt="o", color=SHOWN_COLOUR, capsize=4,
                    label=f"shown: Holm p < {SHOWN_ALPHA:g} within the scenario"),
    ]  # fmt: skip
    figure.legend(handles=handles, loc="outside lower center", ncols=2, fontsize="small")
    return _save(figure, out, stem)


def plot_trajectories(
    run: RunRecord,
    out: Path,
    stem: str,
    episodes: Sequence[int] | None = None,
    road_xy: np.ndarray | None = None,
) -> list[Path]:
    """The ego's path of chosen training episodes of one driving run in the x–y plane.

    Args:
        run: One run record with non-empty ``episodes.trajectories``.
        out: Folder to write to.
        stem: File name without extension.
        episodes: 1-based episode indices to draw; default the first
            ``TRAJECTORY_EPISODES`` (as in Figure 7).
        road_xy: Road centre line [m], shape ``(n, 2)``, drawn underneath; or None.

    Returns:
        The PNG and SVG paths, or ``[]`` when the run recorded no trajectory (pendulum).
    """
    trajectories = run.episodes.trajectories
    if not any(trajectories):
        return []
    if episodes is None:
        episodes = range(1, min(TRAJECTORY_EPISODES, len(trajectories)) + 1)
    chosen = [e for e in episodes if 1 <= e <= len(trajectories) and trajectories[e - 1]]
    if not chosen:
        return []
    figure = _new_figure(7.0, 6.0)
    ax = figure.add_subplot()
    if road_xy is not None:
        road = np.asarray(road_xy, dtype=float).reshape(-1, 2)
        ax.plot(road[:, 0], road[:, 1], color="0.75", linewidth=6, zorder=0, label="road centre")
    cmap = colormaps["viridis"]
    first, last = min(chosen), max(max(chosen), min(chosen) + 1)
    norm = Normalize(vmin=first, vmax=last)
    for e in chosen:
        xy = np.asarray(trajectories[e - 1], dtype=float).reshape(-1, 2)  # (n_poses, 2) [m]
        ax.plot(xy[:, 0], xy[:, 1], color=cmap(norm(e)), linewidth=1.0, alpha=0.8)
        ax.plot(xy[-1, 0], xy[-1, 1], marker="x", color=cmap(norm(e)), markersize=4)
    bar = figure.colorbar(ScalarMappable(norm=norm, cmap=cmap), ax=ax, label="episode")
    bar.ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    end = window_end_episode(run.episodes.start_steps, run.config.feedback_steps)
    if run.condition != BASELINE.name and end is not None and first <= end <= last:
        bar.ax.axhline(end, color="red", linewidth=2)
        bar.ax.text(1.5, end, "window\nends", color="red", fontsize="x-small", va="center",
                    transform=bar.ax.get_yaxis_transform())  # fmt: skip
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    span = f"episodes {min(chosen)}–{max(chosen)}"
    if len(chosen) != max(chosen) - min(chosen) + 1:
        span = f"{len(chosen)} of {span}"
    title = f"{run.scenario} · {run.condition} · seed {run.seed}: {span} (× = episode end)"
    ax.set_title(_plain(title))
    ax.grid(alpha=0.3)
    if road_xy is not None:
        ax.legend(fontsize="small", loc="best")
    return _save(figure, out, stem)


def load_sweep(
    folder: Path,
    skip_invalid: bool = False,
    report_invalid: bool = True,
    leaderboard_only: bool = False,
) -> tuple[list[RunRecord], dict[str, Any]]:
    """The run files of a sweep folder and their leaderboard document.

    Args:
        folder: The sweep folder.
        skip_invalid: Go on without invalid run files instead of raising.
        report_invalid: Name each invalid run file on stderr (one line each).
        leaderboard_only: Without run files, fall back to ``folder/leaderboard.json`` (a
            published folder whose run files are not committed) and return no runs.

    Raises:
        UserError: The folder does not exist, or holds no valid run file (and, with
            ``leaderboard_only``, no run file at all and no valid leaderboard either).
        InvalidRunFiles: Some run file is invalid and ``skip_invalid`` is False.
    """
    if not folder.is_dir():
        raise UserError(f"no such folder: {folder}")
    runs = load_records([folder], skip_invalid, sys.stderr if report_invalid else None)
    if runs:
        return runs, leaderboard.build(runs)
    path = folder / leaderboard.LEADERBOARD_FILE
    # Only a folder without run files is a published one: all of them invalid is an error.
    published = not any(runs_dir(folder).glob("*.json"))
    if leaderboard_only and published and path.is_file():
        try:
            document = parse_json(read_text(path, folder))
            validate(document, "leaderboard")
        except (OSError, ValueError, jsonschema.ValidationError) as error:
            message = str(error).splitlines()[0]
            raise UserError(f"not a valid leaderboard: {path} ({message})") from None
        return [], document
    raise UserError(f"no run files under {runs_dir(folder)}")


def plot_folder(
    folder: Path, out: Path | None = None, skip_invalid: bool = False, report_invalid: bool = True
) -> list[Path]:
    """Every figure of a sweep folder (``folder/runs/*.json``).

    A folder with only ``leaderboard.json`` (published results without their run files) gets
    the figures the leaderboard holds the numbers of: the improvement bars, and the aggregate
    over driving scenarios where the leaderboard has one; learning curves, trajectories and
    performance profiles need the run files, and figures already there are left as they are.

    Args:
        folder: The sweep folder.
        out: Where the figures go; default ``folder/plots``.
        skip_invalid: Draw without invalid run files instead of raising.
        report_invalid: Name each invalid run file on stderr (one line each).

    Returns:
        The written paths (PNG and SVG of each figure).

    Raises:
        UserError: No run files under ``folder/runs`` and no leaderboard, or ``out``
            cannot be written.
        InvalidRunFiles: Some run file is invalid and ``skip_invalid`` is False.
    """
    if not folder.is_dir():
        raise UserError(f"no such folder: {folder}")
    out = folder / PLOTS_FOLDER if out is None else out
    ensure_writable(out)  # before the work: a file in the way, a read-only folder
    runs, document = load_sweep(folder, skip_invalid, report_invalid, leaderboard_only=True)
    groups = _group(runs)
    improvements = _improvement_entries(document)
    tags = protocol_tags(settings_from_entries(document["entries"]))
    written: list[Path] = []
    for (scenario, protocol), by_condition in groups.items():
        tag = tags[(scenario, protocol)]
        written += plot_learning_curves(scenario, by_condition, out, _stem("curves", scenario, tag))
        if (scenario, protocol) in improvements:
            stem = _stem("improvement", scenario, tag)
            written += plot_improvement(scenario, improvements[(scenario, protocol)], out, stem)
        road_xy = _road_centre_line(by_condition)
        for condition, seeds in by_condition.items():
            run = seeds[0]
            stem = _stem("trajectories", scenario, tag, f"{condition}_seed{run.seed}")
            written += plot_trajectories(run, out, stem, road_xy=road_xy)
    if not runs:  # a published folder: the leaderboard's numbers only
        for (scenario, protocol), entries in improvements.items():
            stem = _stem("improvement", scenario, tags[(scenario, protocol)])
            written += plot_improvement(scenario, entries, out, stem)
    written += plot_title_question(document, out, TITLE_QUESTION_STEM)
    summary = document.get("aggregates")
    if summary is not None:
        written += plot_aggregates(summary, out, AGGREGATES_STEM)
        matrices = aggregate.score_matrices(leaderboard.driving_tasks(runs)) if runs else {}
        if matrices:
            tasks = [t["scenario"] for t in summary["tasks"]]
            written += plot_performance_profiles(matrices, tasks, out, PROFILES_STEM)
    return written


def _road_centre_line(by_condition: dict[str, list[RunRecord]]) -> np.ndarray | None:
    """The route's centre line [m], shape (n, 2), of a driving sweep; None for the pendulum."""
    run = next(iter(by_condition.values()))[0]
    if not any(run.episodes.trajectories):
        return None
    from hfbench.scenarios.common.errors import UserError
    from hfbench.scenarios.envs.driving_spec import load_spec, spec_from_net

    config = run.config
    try:
        if config.net:
            spec = spec_from_net(config.net, list(config.route) or None)
        else:
            spec = load_spec(config.scenario)
        return np.asarray(spec.road().points)[:, :2]
    except (UserError, OSError):
        return None
