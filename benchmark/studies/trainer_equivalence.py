"""The equivalence study of the two trainers: does ``--trainer batched`` learn as SB3 does?

``python -m hfbench.studies.trainer_equivalence`` runs, for each study below, the same sweep on the
batched trainer at both precisions (``--precision bf16`` and ``fp32``) and on the reference
(``--trainer sb3 --workers 2``) as ``hfbench run`` subprocesses into ``--out`` (resumable:
rerun the command to finish an interrupted study), then compares per condition the paper's
metric (mean training return per seed) of each batched precision with the reference's:

- pendulum ``sac`` and ``oracle-discrete``, 10 seeds, 8000 steps;
- ``curvy_loop`` truth ``sac`` and ``steer-discrete``, 10 seeds, 6000 steps.

A comparison passes when the trainers do not differ significantly (two-sided Mann–Whitney
p > 0.05) and their means are within 15 % of each other (of the larger magnitude). The
figures go to ``--json`` (default ``results/trainer_equivalence.json``) and the learning
curves of both trainers to ``results/plots/trainer_equivalence.png``; ``hfbench report``
adds the section of a folder holding the JSON.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.analysis import statistics
from hfbench.analysis.leaderboard import train_scores
from hfbench.protocol.conditions import ORACLE_DISCRETE, SAC, STEER_DISCRETE
from hfbench.records.provenance import git_commit, machine
from hfbench.records.run_files import write_json_atomic
from hfbench.records.run_record import RunRecord, load_records

JSON_FILE = "trainer_equivalence.json"
PLOT_STEM = "trainer_equivalence"
MAX_P = 0.05  # a condition passes with Mann–Whitney p above this ...
MAX_RELATIVE_GAP = 0.15  # ... and means within this fraction of the larger magnitude
PROTOCOL_SEEDS = 10  # the protocol of the comparison: every study has at least this many seeds
BOOTSTRAP_SEED = 0
REFERENCE = "sb3"
TRAINERS = {  # each batched precision is compared with the reference
    "batched-bf16": ["--trainer", "batched", "--precision", "bf16"],
    "batched-fp32": ["--trainer", "batched", "--precision", "fp32"],
    REFERENCE: ["--trainer", "sb3", "--workers", "2"],
}


@dataclass(frozen=True)
class Study:
    """One sweep run on both trainers.

    Attributes:
        name: Folder name under ``--out`` and key in the JSON.
        arguments: ``hfbench run`` arguments without seeds, trainer and output folder.
        conditions: The conditions compared, in order.
    """

    name: str
    arguments: tuple[str, ...]
    conditions: tuple[str, ...]


STUDIES = (
    Study(
        "pendulum",
        ("--scenario", "pendulum", "--steps", "8000"),
        (SAC.name, ORACLE_DISCRETE.name),
    ),
    Study(
        "curvy_loop-truth",
        ("--scenario", "curvy_loop", "--obs", "truth", "--steps", "6000"),
        (SAC.name, STEER_DISCRETE.name),
    ),
)


def sweep_command(study: Study, trainer: str, seeds: int, out: Path) -> list[str]:
    """The ``hfbench run`` command line of one study on one trainer."""
    return [
        sys.executable,
        "-m",
        "hfbench.cli",
        "run",
        *study.arguments,
        "--conditions",
        ",".join(study.conditions),
        "--seeds",
        str(seeds),
        *TRAINERS[trainer],
        "--quiet",
        "--out",
        str(out / study.name / trainer),
    ]


def mean_ci(scores: list[float]) -> tuple[float, float, float]:
    """Mean of per-seed scores and its 95 % percentile bootstrap CI (rliable's).

    Args:
        scores: Per-seed scores, shape ``(n_seeds,)``, n_seeds >= 1.

    Returns:
        ``(mean, low, high)`` [return].
    """
    x = np.asarray(scores, dtype=float)
    if x.size < 2:
        return float(x.mean()), float(x.mean()), float(x.mean())
    points, intervals = statistics.interval_estimates(
        {"x": x[:, None]}, lambda s: np.array([np.mean(s)]), BOOTSTRAP_SEED
    )
    return float(points["x"][0]), float(intervals["x"][0, 0]), float(intervals["x"][1, 0])


def relative_gap(a: float, b: float) -> float:
    """``|a - b|`` as a fraction of ``max(|a|, |b|)`` (0 when both are 0)."""
    scale = max(abs(a), abs(b))
    return abs(a - b) / scale if scale > 0 else 0.0


def scores_entry(scores: list[float]) -> dict[str, Any]:
    """Per-seed scores of one trainer with their mean and its 95 % CI."""
    mean, low, high = mean_ci(scores)
    return {"scores": scores, "mean": mean, "ci95": [low, high], "n": len(scores)}


def compare(scores: list[float], reference: list[float]) -> dict[str, Any]:
    """One trainer's per-seed scores against the reference's: p, gap of means, verdict."""
    p = statistics.mann_whitney_p(scores, reference)
    gap = relative_gap(float(np.mean(scores)), float(np.mean(reference)))
    return {
        "mann_whitney_p": None if math.isnan(p) else p,
        "relative_gap": gap,
        "passes": bool((math.isnan(p) or p > MAX_P) and gap <= MAX_RELATIVE_GAP),
    }


# Per study name, per trainer, per condition: the run records, seeds in order.
StudyRuns = dict[str, dict[str, dict[str, list[RunRecord]]]]


def load_study_runs(out: Path) -> StudyRuns:
    """Every run file of every study and trainer under ``out`` (each invalid one is named on
    stderr, then ``InvalidRunFiles`` is raised)."""
    loaded: StudyRuns = {}
    for study in STUDIES:
        for trainer in TRAINERS:
            records = load_records(
                [out / study.name / trainer], skip_invalid=False, warn=sys.stderr
            )
            by_condition: dict[str, list[RunRecord]] = {}
            for record in sorted(records, key=lambda r: r.seed):
                by_condition.setdefault(record.condition, []).append(record)
            loaded.setdefault(study.name, {})[trainer] = by_condition
    return loaded


def study_seeds(runs: dict[str, dict[str, list[RunRecord]]], study: Study, trainer: str) -> int:
    """Seeds that ``trainer`` has run of every condition of ``study`` (>= 0)."""
    return min(len(runs[trainer].get(c, [])) for c in study.conditions)


def _compared(
    runs: dict[str, dict[str, list[RunRecord]]], study: Study, done: list[str], n: int
) -> dict[str, Any]:
    """Per condition: each trainer's first ``n`` seeds, and each against the reference."""
    conditions = {}
    for condition in study.conditions:
        chosen = {t: runs[t][condition][:n] for t in done}
        scores = {t: train_scores(chosen[t]) for t in done}
        entry: dict[str, Any] = {t: scores_entry(scores[t]) for t in done}
        for t in done:
            entry[t]["steps_per_second_per_run"] = float(
                np.mean([r.steps_per_second or 0.0 for r in chosen[t]])
            )
        entry["against_" + REFERENCE] = {
            t: compare(scores[t], scores[REFERENCE]) for t in done if t != REFERENCE
        }
        conditions[condition] = entry
    return conditions


def summarise(loaded: StudyRuns, seeds: int) -> dict[str, Any]:
    """The JSON document of the study from its run records (``load_study_runs``).

    A study appears once the reference and one batched precision have run every one of its
    conditions at ``seeds`` seeds or more; it then compares the first ``n`` seeds of each, n
    the most seeds all of those trainers have (a study rerun with ``--only NAME --seeds 20``
    is compared at 20). ``complete`` says whether every trainer has at least ``seeds``.
    """
    studies: dict[str, Any] = {}
    complete = True
    commands = [f"python -m hfbench.studies.trainer_equivalence --seeds {seeds}"]
    for study in STUDIES:
        runs = loaded[study.name]
        counts = {t: study_seeds(runs, study, t) for t in TRAINERS}
        done = [t for t in TRAINERS if counts[t] >= seeds]
        complete = complete and len(done) == len(TRAINERS)
        if REFERENCE not in done or len(done) < 2:
            continue
        n = min(counts[t] for t in done)
        if n > seeds:
            commands.append(
                f"python -m hfbench.studies.trainer_equivalence --only {study.name} --seeds {n}"
            )
        studies[study.name] = {
            "command": " ".join(sweep_command(study, REFERENCE, n, Path("OUT"))[3:]),
            "seeds": n,
            "conditions": _compared(runs, study, done, n),
        }
        if n > seeds:  # what the protocol's seeds alone said
            studies[study.name]["at_protocol_seeds"] = _compared(runs, study, done, seeds)
    verdicts = [
        v["passes"]
        for s in studies.values()
        for c in s["conditions"].values()
        for v in c["against_" + REFERENCE].values()
    ]
    return {
        "what": (
            "Equivalence of --trainer batched (bf16 and fp32) and --trainer sb3: per condition, "
            "the per-seed mean training return (the paper's metric) on each trainer, the mean "
            "with its 95 % bootstrap CI, and against sb3 the two-sided Mann-Whitney p and the gap "
            f"of the means; a comparison passes with p > {MAX_P} and a gap <= "
            f"{MAX_RELATIVE_GAP:.0%}"
        ),
        "command": " && ".join(commands),
        "seeds": seeds,
        "studies": studies,
        "complete": complete,
        "all_pass": complete and all(verdicts),
        "machine": machine(),
        "git_commit": git_commit(),
    }


def _cell(entry: dict[str, Any]) -> str:
    low, high = entry["ci95"]
    return f"{entry['mean']:.1f} [{low:.1f}, {high:.1f}]"


def section(document: dict[str, Any]) -> str:
    """The report's Markdown section for a ``trainer_equivalence.json`` document."""
    batched = [t for t in TRAINERS if t != REFERENCE]
    lines = [
        "Per condition the mean training return per seed on each trainer (95 % bootstrap CI) "
        f"and, against {REFERENCE}, the Mann–Whitney p and the gap of the means; a comparison "
        f"passes with p > {MAX_P} and a gap ≤ {MAX_RELATIVE_GAP:.0%}. Made by "
        f"`{document['command']}`.",
        "",
        f"| study | condition | seeds | {REFERENCE} | "
        + " | ".join(f"{t} | p | gap" for t in batched)
        + " | passes |",
        "|---|---|---|---|" + "---|---|---|" * len(batched) + "---|",
    ]
    for name, study in document["studies"].items():
        for condition, entry in study["conditions"].items():
            against = entry["against_" + REFERENCE]
            cells = [name, condition, str(entry[REFERENCE]["n"]), _cell(entry[REFERENCE])]
            for t in batched:
                if t not in against:
                    cells += ["not run", "", ""]
                    continue
                p = against[t]["mann_whitney_p"]
                cells += [
                    _cell(entry[t]),
                    "—" if p is None else f"{p:.2f}",
                    f"{against[t]['relative_gap']:.1%}",
                ]
            cells.append("yes" if all(v["passes"] for v in against.values()) else "**no**")
            lines.append("| " + " | ".join(cells) + " |")
    if not document["complete"]:
        passed = all(
            v["passes"]
            for study in document["studies"].values()
            for entry in study["conditions"].values()
            for v in entry["against_" + REFERENCE].values()
        )
        verdict = (
            f"incomplete (some study has not run on every trainer); every comparison made "
            f"{'passes' if passed else '**does not pass**'}"
        )
    else:
        verdict = "every comparison passes" if document["all_pass"] else "**some comparison fails**"
    lines += ["", f"Verdict: {verdict}.", ""]
    for name, study in document["studies"].items():
        early = study.get("at_protocol_seeds")
        if not early:
            continue
        cells = []
        for condition, entry in early.items():
            for t, v in entry["against_" + REFERENCE].items():
                p = v["mann_whitney_p"]
                means = f"{entry[t]['mean']:.1f} against {entry[REFERENCE]['mean']:.1f}"
                cells.append(
                    f"`{condition}` {t} {means}"
                    f" (gap {v['relative_gap']:.1%}, p {'—' if p is None else f'{p:.2f}'}, "
                    f"{'passes' if v['passes'] else 'fails'})"
                )
        seeds = next(iter(early.values()))[REFERENCE]["n"]
        lines += [
            f"{name} at its first {seeds} seeds only (the protocol's count): "
            + "; ".join(cells)
            + ".",
            "",
        ]
    return "\n".join(lines)


def plot(loaded: StudyRuns, plots: Path) -> list[Path]:
    """Learning curves of every trainer, one panel per (study, condition) that has runs."""
    from hfbench.analysis import curves
    from hfbench.analysis.plots import CURVE_POINTS, _new_figure, _save

    present = [s for s in STUDIES if any(loaded[s.name].values())]
    panels = [(s, c) for s in present for c in s.conditions]
    if not panels:
        return []
    figure = _new_figure(4.2 * len(panels), 3.4)
    axes = figure.subplots(1, len(panels), squeeze=False)[0]
    for ax, (study, condition) in zip(axes, panels, strict=True):
        for trainer, colour in zip(TRAINERS, ("tab:blue", "tab:green", "tab:orange"), strict=True):
            runs = loaded[study.name][trainer].get(condition, [])
            if not runs:
                continue
            budget = runs[0].config.steps
            grid = np.linspace(0, budget, CURVE_POINTS)
            ends = [curves.end_steps(r.episodes.start_steps, r.episodes.lengths) for r in runs]
            returns = [r.episodes.returns for r in runs]
            mean, std = curves.aggregate_by_steps(ends, returns, grid)
            half = 1.96 * std / math.sqrt(len(runs))
            ax.plot(grid, mean, color=colour, label=f"{trainer} ({len(runs)} seeds)")
            ax.fill_between(grid, mean - half, mean + half, color=colour, alpha=0.2)
        ax.set_title(f"{study.name}: {condition}", fontsize=9)
        ax.set_xlabel("env steps")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    axes[0].set_ylabel("return of the latest episode (mean ± 95 % CI)")
    return _save(figure, plots, PLOT_STEM)


def main(argv: list[str] | None = None) -> int:
    """Run the missing sweeps, then summarise, plot and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/trainer-equivalence"))
    parser.add_argument("--json", type=Path, default=Path("results") / JSON_FILE)
    parser.add_argument("--plots", type=Path, default=Path("results/plots"))
    parser.add_argument(
        "--seeds",
        type=int,
        default=PROTOCOL_SEEDS,
        help=f"seeds per condition of the studies run (default {PROTOCOL_SEEDS}; more "
        "for a study whose seeds spread too widely to show a 15 %% gap)",
    )
    parser.add_argument("--only", choices=[s.name for s in STUDIES], action="append")
    parser.add_argument(
        "--trainer", choices=list(TRAINERS), action="append", help="run only these (repeatable)"
    )
    args = parser.parse_args(argv)
    for study in STUDIES:
        if args.only and study.name not in args.only:
            continue
        for trainer in args.trainer or TRAINERS:
            command = sweep_command(study, trainer, args.seeds, args.out)
            print(" ".join(command[2:]), flush=True)
            code = subprocess.run(command, check=False).returncode
            if code != 0:
                print(f"hfbench: error: the sweep exited {code}", file=sys.stderr)
                return code
    loaded = load_study_runs(args.out)
    document = summarise(loaded, min(args.seeds, PROTOCOL_SEEDS))
    write_json_atomic(args.json, document)
    plot(loaded, args.plots)
    print(section(document))
    print(f"figures: {args.json}, {args.plots / PLOT_STEM}.png")
    return 0 if document["all_pass"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
