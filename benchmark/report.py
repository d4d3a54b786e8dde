"""``report.md`` of a sweep folder: our Table 2 beside the paper's, significance against ``sac``,
the three returns per entry (DESIGN.md, Metrics), the figures, the command that regenerates the
runs, and where the numbers came from. Everything is computed from the run files."""

from __future__ import annotations

import os
import shlex
from collections import defaultdict
from pathlib import Path
from typing import Any

from hfbench import leaderboard, paper, plots
from hfbench.plots import PLOTS_FOLDER, load_sweep
from hfbench.report_html import write_html
from hfbench.runfile import runs_dir

REPORT_FILE = "report.md"
BASELINE = leaderboard.BASELINE
FEEDBACK_TYPES = ("continuous", "discrete")
PENDULUM_COLUMN = "pendulum (ideal controller)"
DRIVING_CHANNELS = ("steer", "head")
# Defaults of ``hfbench run`` that need no flag in the regeneration command.
DEFAULT_ORACLES = {"steer_oracle": "lqr", "head_oracle": "pure_pursuit"}


_fmt = leaderboard.format_number


def _p(value: float | None) -> str:
    if value is None:
        return "—"
    return "< 0.001" if value < 0.001 else f"{value:.3f}"


def _pct(value: float | None, low: float | None = None, high: float | None = None) -> str:
    if value is None:
        return "—"
    text = f"{value:+.1f} %"
    if low is not None and high is not None:
        text += f" [{low:+.1f}, {high:+.1f}]"
    return text


def _mean_std(summary: dict[str, Any]) -> str:
    if summary["mean"] is None:
        return "—"
    return f"{summary['mean']:.1f} ± {summary['std']:.1f}"


def _entry_order(entry: dict[str, Any]) -> tuple[Any, ...]:
    return (entry["scenario"], entry["protocol_id"], plots.condition_order(entry["condition"]))


def _by_protocol(document: dict[str, Any]) -> dict[tuple[str, str], dict[str, dict[str, Any]]]:
    """Leaderboard entries by (scenario, protocol) and condition (``sac`` first, then the
    paper's order)."""
    out: dict[tuple[str, str], dict[str, dict[str, Any]]] = defaultdict(dict)
    for entry in sorted(document["entries"], key=_entry_order):
        out[(entry["scenario"], entry["protocol_id"])][entry["condition"]] = entry
    return dict(out)


def _labels(groups: dict[tuple[str, str], Any]) -> dict[tuple[str, str], str]:
    """Scenario name per (scenario, protocol), with the protocol id where a scenario has several."""
    scenarios = [s for s, _ in groups]
    return {(s, p): s if scenarios.count(s) == 1 else f"{s} ({p[:8]})" for s, p in groups}


def table_2(document: dict[str, Any]) -> str:
    """Our Table 2: rows continuous/discrete, a column per scenario and channel present, each
    beside the paper's value; cells are the improvement [%] with its 95 % bootstrap CI."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    # (header, condition prefix, header of the paper's column, (scenario, protocol))
    columns: list[tuple[str, str, str, tuple[str, str]]] = []
    for key, by_condition in groups.items():
        if key[0] == "pendulum":
            channels = [(PENDULUM_COLUMN, "oracle", "paper (pendulum)")]
        else:
            channels = [(f"{labels[key]}: {c}", c, "paper (CARLA)") for c in DRIVING_CHANNELS]
        for header, prefix, paper_header in channels:
            if any(f"{prefix}-{kind}" in by_condition for kind in FEEDBACK_TYPES):
                columns.append((header, prefix, paper_header, key))
    if not columns:
        return "_No feedback condition in this folder._\n"
    header = ["feedback"]
    for name, _, paper_header, _ in columns:
        header += [name, paper_header]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for kind in FEEDBACK_TYPES:
        row = [kind]
        for _, prefix, _, key in columns:
            condition = f"{prefix}-{kind}"
            entry = groups[key].get(condition)
            if entry is None:
                row.append("not run")
            else:
                t = entry["train_return"]
                low, high = t["improvement_ci_low"], t["improvement_ci_high"]
                row.append(_pct(entry["improvement_pct"], low, high))
            published = paper.paper_improvement(key[0], condition)
            row.append("—" if published is None else f"{published:.1f} %")
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def paper_table_2() -> str:
    """The paper's Table 2 as published (improvement over SAC [%])."""
    lines = [
        "| feedback | CARLA: steer | CARLA: head | pendulum |",
        "|---|---|---|---|",
    ]
    table = paper.TABLE_2_IMPROVEMENT_PCT
    for kind in FEEDBACK_TYPES:
        cells = (
            table[paper.DRIVING_TRACK][f"steer-{kind}"],
            table[paper.DRIVING_TRACK][f"head-{kind}"],
            table[paper.PENDULUM_TRACK][f"oracle-{kind}"],
        )
        lines.append(f"| {kind} | " + " | ".join(f"{v:.1f} %" for v in cells) + " |")
    return "\n".join(lines) + "\n"


def significance_table(document: dict[str, Any]) -> str:
    """Per condition against ``sac``: improvement with CI, Welch and Mann–Whitney p, P(X > Y)."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = [
        "| scenario | condition | n seeds (condition / sac) | improvement [95 % CI] "
        "| Welch p | Mann–Whitney p | P(improvement) |",
        "|---|---|---|---|---|---|---|",
    ]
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


def aggregate_table(document: dict[str, Any]) -> str:
    """rliable's aggregates over the driving scenarios: IQM and optimality gap per condition."""
    summary = document.get("aggregates")
    if summary is None and any(e["scenario"] != leaderboard.PENDULUM_SCENARIO
                               for e in document["entries"]):  # fmt: skip
        return (
            "_This leaderboard was written without the aggregate over driving scenarios; it "
            "needs the run files (rebuild it with `hfbench leaderboard` on the sweep)._\n"
        )
    if summary is None:
        return "_No driving scenario in this folder._\n"
    lines = [
        "| condition | scenarios | runs per scenario | IQM [95 % CI] | optimality gap [95 % CI] |",
        "|---|---|---|---|---|",
    ]
    rows = sorted(summary["conditions"], key=lambda a: plots.condition_order(a["condition"]))
    for a in rows:
        iqm = f"{_fmt(a['iqm'], 2)} [{_fmt(a['iqm_ci_low'], 2)}, {_fmt(a['iqm_ci_high'], 2)}]"
        gap = (
            f"{_fmt(a['optimality_gap'], 2)} [{_fmt(a['optimality_gap_ci_low'], 2)}, "
            f"{_fmt(a['optimality_gap_ci_high'], 2)}]"
        )
        lines.append(f"| {a['condition']} | {a['n_scenarios']} | {a['n_runs']} | {iqm} | {gap} |")
    scenarios = ", ".join(t["scenario"] for t in summary["tasks"])
    lines += ["", f"Scenarios: {scenarios}. Scores normalised {summary['normalisation']}."]
    return "\n".join(lines) + "\n"


def returns_table(document: dict[str, Any]) -> str:
    """The three returns of every entry (mean ± std over seeds) and the expert's share."""
    groups = _by_protocol(document)
    labels = _labels(groups)
    lines = [
        "| scenario | condition | seeds | train return, all episodes (paper's metric) "
        "| episodes after the window | eval, deterministic policy | expert steps (share) |",
        "|---|---|---|---|---|---|---|",
    ]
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


def regenerate_command(runs: list[dict[str, Any]], folder: Path) -> str:
    """The ``hfbench run`` command that reproduces a set of runs of one protocol.

    Args:
        runs: Run documents of one (scenario, protocol).
        folder: The sweep folder (``--out``).

    Returns:
        One shell command line; equal configs give equal run ids, so rerunning it on the
        folder itself does no work.
    """
    config = runs[0]["config"]
    conditions = sorted({r["condition"] for r in runs}, key=plots.condition_order)
    n_seeds = max(r["seed"] for r in runs) + 1
    eval_episodes = config.get("eval_episodes")
    words = ["hfbench", "run"]
    if config.get("net"):
        words += ["--net", config["net"]]
        if config.get("route"):
            words += ["--route", ",".join(config["route"])]
    else:
        words += ["--scenario", config["scenario"]]
    words += [
        "--conditions", ",".join(conditions),
        "--seeds", str(n_seeds),
        *(("--episodes", str(config["episodes"])) if config.get("episodes")
          else ("--steps", str(config["steps"]))),
        "--feedback-steps", str(config["feedback_steps"]),
        "--period", str(config["period"]),
        "--bins", str(config["bins"]),
        "--obs", config["obs"],
    ]  # fmt: skip
    if eval_episodes is not None:  # a leaderboard written before it kept eval_episodes lacks it
        words += ["--eval-episodes", str(eval_episodes)]
    if config.get("expert_acts", 1) != 1:
        words += ["--expert-acts", str(config["expert_acts"])]
    if config.get("encoder"):
        words += ["--encoder", config["encoder"]]
    for name, default in DEFAULT_ORACLES.items():
        if config.get(name, default) != default:
            words += ["--" + name.replace("_", "-"), config[name]]
    words += ["--out", str(folder)]
    return shlex.join(words)


def _commands(runs: list[dict[str, Any]], folder: Path) -> list[tuple[str, str]]:
    """(note, command) per (scenario, protocol) of the folder."""
    groups: dict[tuple[str, str], list[dict[str, Any]]] = defaultdict(list)
    for run in {r["run_id"]: r for r in runs}.values():
        groups[(run["scenario"], run["protocol_id"])].append(run)
    out = []
    for _, group in sorted(groups.items()):
        n_seeds = max(r["seed"] for r in group) + 1
        per_condition: dict[str, set[int]] = defaultdict(set)
        for run in group:
            per_condition[run["condition"]].add(run["seed"])
        partial = sorted(c for c, s in per_condition.items() if s != set(range(n_seeds)))
        note = ""
        if partial:
            note = (
                f"This folder lacks some of seeds 0–{n_seeds - 1} of {', '.join(partial)}; "
                "the command runs them all."
            )
        if "eval_episodes" not in group[0]["config"]:
            note += (
                " The leaderboard does not record `--eval-episodes` (part of each run id): "
                "add the value the runs used."
            ).lstrip()
        out.append((note, regenerate_command(group, folder)))
    return out


def runs_from_leaderboard(document: dict[str, Any]) -> list[dict[str, Any]]:
    """Stand-ins for the run files of a published folder, one per (entry, seed), holding what
    the regeneration command needs: scenario, protocol, condition, seed and the protocol's
    config as the leaderboard keeps it."""
    out = []
    for e in document["entries"]:
        config = {k: e[k] for k in ("steps", "feedback_steps", "period", "bins", "obs")}
        config["scenario"] = e["scenario"]
        if "eval_episodes" in e:
            config["eval_episodes"] = e["eval_episodes"]
        oracles = e.get("oracles") or {}
        for name, default in DEFAULT_ORACLES.items():
            config[name] = oracles.get(name.removesuffix("_oracle")) or default
        for seed in e["seeds"]:
            out.append(
                {
                    "run_id": f"{e['protocol_id']}/{e['condition']}/{seed}",
                    "scenario": e["scenario"],
                    "protocol_id": e["protocol_id"],
                    "condition": e["condition"],
                    "seed": seed,
                    "config": config,
                }
            )
    return out


def _plots(folder: Path, runs_mtime: float | None) -> list[Path]:
    """The PNGs under ``folder/plots``, drawn anew if missing or older than a run file (with
    no run files, those there are kept)."""
    out = folder / PLOTS_FOLDER
    pngs = sorted(out.glob("*.png"))
    if runs_mtime is None and pngs:
        return pngs
    if not pngs or runs_mtime is None or min(p.stat().st_mtime for p in pngs) < runs_mtime:
        pngs = [p for p in plots.plot_folder(folder, out) if p.suffix == ".png"]
    return pngs


FIGURE_SECTIONS = (
    ("curves_", "Learning curves (paper Figures 3–6 and 12)"),
    ("improvement_", "Improvement over sac (Table 2 as a picture)"),
    (plots.AGGREGATES_STEM, "Aggregate over the driving scenarios (rliable)"),
    (plots.PROFILES_STEM, "Performance profiles over the driving scenarios (rliable)"),
    ("trajectories_", "Trajectories of one seed (paper Figures 7–11)"),
)


def _figures(folder: Path, pngs: list[Path]) -> list[str]:
    lines: list[str] = []
    for prefix, title in FIGURE_SECTIONS:
        chosen = [p for p in pngs if p.name.startswith(prefix)]
        if not chosen:
            continue
        lines += [f"### {title}", ""]
        for png in chosen:
            link = Path(os.path.relpath(png, folder)).as_posix()
            svg = png.with_suffix(".svg")
            extra = ""
            if svg.exists():
                extra = f" ([SVG]({Path(os.path.relpath(svg, folder)).as_posix()}))"
            lines += [f"![{png.stem}]({link}){extra}", ""]
    return lines


def _provenance(runs: list[dict[str, Any]], document: dict[str, Any]) -> list[str]:
    lines = []
    version_sets = document["provenance"]["versions"]
    for versions in version_sets:
        keys = ("hfbench", "stable-baselines3", "torch", "gymnasium", "numpy")
        text = ", ".join(f"{k} {versions.get(k) or '?'}" for k in keys if k in versions)
        lines.append(f"- versions: {text}")
    if len(version_sets) > 1:
        lines.append("- **the runs were made with different package versions**")
    machines = sorted(
        {
            (r["machine"]["cpu"], r["machine"].get("cores"), r["machine"].get("python"))
            for r in runs
            if "machine" in r
        },
        key=str,
    )
    for cpu, cores, python in machines:
        lines.append(f"- CPU: {cpu} ({cores} cores), Python {python}")
    if not machines:
        lines += [f"- CPU: {cpu}" for cpu in document["provenance"]["machine"]]
    commits = ", ".join(document["provenance"]["git_commits"])
    lines.append(f"- git commit: {commits}")
    lines.append(f"- run files: {document['provenance']['runs']}")
    return lines


HOW_TO_READ = """\
- **Improvement** is the paper's metric: the mean training return over *all* training episodes
  of a condition (averaged over seeds) against that of `sac`, as
  `100 · (mean − mean_sac) / |mean_sac|`. The interval is a 95 % percentile bootstrap over seeds,
  each group resampled on its own.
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
  gives the number of seeds behind each comparison. A CI collapsed to one point means one seed.
- The paper's numbers come from 10 seeds, a human driver in CARLA (steer, head) and an
  algorithmic expert on the pendulum; our driving scenarios are SUMO tracks with oracle experts,
  so compare the direction and order of the effects, not their size.
"""


def write_report(folder: Path, html: bool = False) -> Path:
    """Write ``folder/report.md`` from the run files of a sweep folder.

    Args:
        folder: The sweep folder (``folder/runs/*.json``). Figures under ``folder/plots`` are
            drawn if missing or older than the newest run file.
        html: Also write ``folder/report.html``, one self-contained page (``report_html``).

    Returns:
        The path of the report (the Markdown one).

    Raises:
        UserError: No run files under ``folder/runs``.
    """
    runs, document = load_sweep(folder, leaderboard_only=True)
    source = f"`{runs_dir(folder).as_posix()}/*.json`"
    runs_mtime = None
    if runs:
        runs_mtime = max(p.stat().st_mtime for p in runs_dir(folder).glob("*.json"))
    else:  # published results: the run files are not committed, the leaderboard is
        source = f"`{(folder / leaderboard.LEADERBOARD_FILE).as_posix()}` (no run files here)"
        runs = runs_from_leaderboard(document)
    pngs = _plots(folder, runs_mtime)
    scenarios = sorted({r["scenario"] for r in runs})
    lines = [
        f"# hfbench report: {folder.name or folder.resolve().name}",
        "",
        f"{document['provenance']['runs']} runs of {', '.join(scenarios)}; generated from "
        f"{source} by `hfbench report` (do not edit by hand).",
        "",
        "## How to read this",
        "",
        HOW_TO_READ,
        "## Table 2: improvement over SAC",
        "",
        "Ours (95 % bootstrap CI) beside the paper's value for the same kind of feedback:",
        "",
        table_2(document),
        "The paper's Table 2 as published:",
        "",
        paper_table_2(),
        "## Significance against sac",
        "",
        significance_table(document),
        "## Returns: training, after the feedback window, evaluation",
        "",
        "Mean ± std over seeds [return per episode].",
        "",
        returns_table(document),
        "## Across driving scenarios (rliable)",
        "",
        aggregate_table(document),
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
    for note, command in _commands(runs, folder):
        if note:
            lines += [note, ""]
        lines += ["```sh", command, f"hfbench report {shlex.quote(str(folder))}", "```", ""]
    lines += ["## Provenance", "", *_provenance(runs, document), ""]
    path = folder / REPORT_FILE
    text = "\n".join(lines)
    temp = path.with_name(path.name + ".partial")
    temp.write_text(text)
    temp.replace(path)
    if html:
        write_html(folder, text, lines[0].removeprefix("# "))
    return path
