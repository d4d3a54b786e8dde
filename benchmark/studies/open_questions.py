"""The paper's open questions (its Sec. 9) as sweeps: bins, expert share, window, both
channels together, and the simulated human's quality.

``python -m hfbench.studies.open_questions`` trains, for every question, one ``hfbench run`` sweep
per arm (an arm is a condition with its flags, e.g. ``steer-discrete --bins 5``) into
``--out`` (default ``results/open-questions``; resumable: rerun the command to finish), on
one protocol: ``curvy_loop``, ``--obs`` (default ``truth_scaled``), ``--vehicle`` (default the
friction-limited ``dynamic`` car), ``--precision`` (default ``fp32``, pinned so the sweep runs
alike on every CPU), ``--steps`` (default 8000) per run, 5 seeds, the paper's window (5000
steps, alternate steps) unless the arm changes it. Only an arm's runs of that protocol are
summarised, so a folder that also holds another protocol's runs does not mix them. Arms with the
same flags share their runs (``steer-discrete`` at the defaults is an arm of every
question), and plain SAC, trained once, is every question's reference.

Per arm the paper's metric (mean training return per seed), its mean with a 95 % bootstrap
CI, the improvement over SAC and the Mann–Whitney p against SAC go to ``--json`` (default
``results/open_questions.json``), with one figure per question in ``--plots``
(``open_question_<name>.png``); ``hfbench report`` adds the section of a folder holding the
JSON. The human-quality question also compares, per quality level, the discrete encoding
with the continuous one: the level at which discrete starts to beat continuous is the
answer to "when do the bins matter".
"""

from __future__ import annotations

import argparse
import math
import re
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.analysis import statistics
from hfbench.analysis.leaderboard import train_scores
from hfbench.protocol.conditions import (
    HEAD_CONTINUOUS,
    HEAD_DISCRETE,
    HEAD_STEER_DISCRETE,
    SAC,
    STEER_CONTINUOUS,
    STEER_DISCRETE,
    colour,
)
from hfbench.records.provenance import git_commit, machine
from hfbench.records.run_files import write_json_atomic
from hfbench.records.run_record import RunRecord, load_records
from hfbench.studies.trainer_equivalence import mean_ci

JSON_FILE = "open_questions.json"
PLOT_PREFIX = "open_question_"
SEEDS = 5
STEPS = 8000
SCENARIO = "curvy_loop"
OBSERVATIONS = ("truth", "truth_scaled")
VEHICLES = ("dynamic", "kinematic")
PRECISIONS = ("fp32", "bf16")
BOOTSTRAP_SEED = 0
MAX_P = 0.05


@dataclass(frozen=True)
class Setting:
    """The protocol settings every arm shares (the run config's fields of the same names)."""

    obs: str = "truth_scaled"
    vehicle: str = "dynamic"
    precision: str = "fp32"

    def arguments(self) -> list[str]:
        """The ``hfbench run`` flags of the setting."""
        return ["--scenario", SCENARIO, "--obs", self.obs, "--vehicle", self.vehicle,
                "--precision", self.precision]  # fmt: skip

    def holds(self, record: RunRecord) -> bool:
        """Whether a run was trained at this setting."""
        config = record.config
        return (config.obs, config.vehicle, config.precision) == (
            self.obs,
            self.vehicle,
            self.precision,
        )


@dataclass(frozen=True)
class Arm:
    """One sweep of a question: a condition and the flags that set the studied value.

    Attributes:
        label: Tick label of the arm in the figure and table, e.g. ``"5"``, ``"2 of 3"``.
        condition: The feedback condition trained.
        arguments: Extra ``hfbench run`` flags (e.g. ``("--bins", "5")``).
        profile: ``(channel, {constant: value})`` of a simulated human's channel, written as
            a ``--channel-profile`` file; None = the default human.
        group: Series of the figure the arm belongs to (the quality question draws the
            discrete and the continuous encoding as two series); ``""`` = one series.
    """

    label: str
    condition: str
    arguments: tuple[str, ...] = ()
    profile: tuple[str, dict[str, float]] | None = None
    group: str = ""

    @property
    def folder(self) -> str:
        """Folder of the arm's runs: equal flags, equal folder (so arms share runs)."""
        parts = [self.condition, *self.arguments]
        if self.profile is not None:
            channel, params = self.profile
            parts += [channel, *(f"{k}{v:g}" for k, v in sorted(params.items()))]
        return re.sub(r"[^A-Za-z0-9.]+", "-", "_".join(parts)).strip("-")


@dataclass(frozen=True)
class Question:
    """One open question: its arms, compared with plain SAC.

    Attributes:
        name: Key in the JSON and ``--only`` value.
        title: The question, as the figure and report ask it.
        x_label: What the arms vary, with its unit.
        arms: The arms, in the figure's order.
        comparisons: ``(label, discrete arm, continuous arm)`` pairs also compared with each
            other (the quality question).
    """

    name: str
    title: str
    x_label: str
    arms: tuple[Arm, ...]
    comparisons: tuple[tuple[str, Arm, Arm], ...] = field(default=())


def _quality_arms() -> tuple[tuple[Arm, ...], tuple[tuple[str, Arm, Arm], ...]]:
    """Per quality level, the discrete and the continuous arm of its channel."""
    levels: list[tuple[str, str, dict[str, float]]] = [
        ("wheel, default (0.01 noise, 0.2 s)", "steer", {}),
        ("wheel, 0.1 noise", "steer", {"noise_std": 0.1}),
        ("wheel, 0.3 noise", "steer", {"noise_std": 0.3}),
        ("wheel, 0.6 s delay", "steer", {"delay": 0.6}),
        ("head, default (0.3 s lag)", "head", {}),
        ("head, 1.0 s lag", "head", {"time_constant": 1.0}),
    ]
    conditions = {
        "steer": (STEER_DISCRETE.name, STEER_CONTINUOUS.name),
        "head": (HEAD_DISCRETE.name, HEAD_CONTINUOUS.name),
    }
    arms: list[Arm] = []
    pairs: list[tuple[str, Arm, Arm]] = []
    for label, channel, params in levels:
        profile = (channel, params) if params else None
        discrete, continuous = conditions[channel]
        d = Arm(label, discrete, profile=profile, group="discrete")
        c = Arm(label, continuous, profile=profile, group="continuous")
        arms += [d, c]
        pairs.append((label, d, c))
    return tuple(arms), tuple(pairs)


_QUALITY_ARMS, _QUALITY_PAIRS = _quality_arms()

QUESTIONS: tuple[Question, ...] = (
    Question(
        "bins",
        "How many bins should the feedback have?",
        "bins of steer-discrete (continuous: steer-continuous)",
        (
            *(Arm(str(b), STEER_DISCRETE.name, ("--bins", str(b))) for b in (2, 3, 5, 10, 25)),
            Arm("50", STEER_DISCRETE.name),
            Arm("continuous", STEER_CONTINUOUS.name),
        ),
    ),
    Question(
        "share",
        "Which share of the window's steps should the expert take?",
        "expert's steps in the window (steer-discrete)",
        (
            Arm("1 of 4", STEER_DISCRETE.name, ("--period", "4")),
            Arm("1 of 3", STEER_DISCRETE.name, ("--period", "3")),
            Arm("1 of 2", STEER_DISCRETE.name),
            Arm("2 of 3", STEER_DISCRETE.name, ("--period", "3", "--expert-acts", "2")),
            Arm("3 of 4", STEER_DISCRETE.name, ("--period", "4", "--expert-acts", "3")),
            Arm("all", STEER_DISCRETE.name, ("--period", "1")),
        ),
    ),
    Question(
        "window",
        "How long should the feedback window be?",
        "feedback window [env steps] (steer-discrete)",
        (
            *(Arm(str(w), STEER_DISCRETE.name, ("--feedback-steps", str(w))) for w in (1000, 2500)),
            Arm("5000", STEER_DISCRETE.name),
            Arm("7500", STEER_DISCRETE.name, ("--feedback-steps", "7500")),
        ),
    ),
    Question(
        "combined",
        "Do head and steering feedback together beat either alone?",
        "channel (discrete, 50 bins)",
        (
            Arm("head", HEAD_DISCRETE.name),
            Arm("steer", STEER_DISCRETE.name),
            Arm("head + steer", HEAD_STEER_DISCRETE.name),
        ),
    ),
    Question(
        "quality",
        "At which quality of the human does the discrete encoding start to matter?",
        "simulated human",
        _QUALITY_ARMS,
        _QUALITY_PAIRS,
    ),
)
BASELINE_ARM = Arm(SAC.name, SAC.name)


def profile_text(profile: tuple[str, dict[str, float]]) -> str:
    """A ``--channel-profile`` TOML file of a simulated human's channel constants."""
    channel, params = profile
    lines = [
        "# A simulated human of the quality sweep (python -m hfbench.studies.open_questions).",
        f'channel = "{channel}"',
        "",
        "[params]",
        *[f"{k} = {v!r}" for k, v in sorted(params.items())],
        "",
    ]
    return "\n".join(lines)


def arm_command(
    arm: Arm, out: Path, steps: int, seeds: int, setting: Setting | None = None
) -> list[str]:
    """The ``hfbench run`` command of one arm (its profile file under ``out/profiles``)."""
    command = [
        sys.executable,
        "-m",
        "hfbench.cli",
        "run",
        *(setting or Setting()).arguments(),
        "--steps",
        str(steps),
        "--seeds",
        str(seeds),
        "--conditions",
        arm.condition,
        *arm.arguments,
    ]
    if arm.profile is not None:
        command += ["--channel-profile", str(out / "profiles" / f"{arm.folder}.toml")]
    return [*command, "--quiet", "--out", str(out / arm.folder)]


def every_arm(questions: tuple[Question, ...]) -> list[Arm]:
    """The baseline and each distinct arm (by folder) of the questions, in order."""
    arms: dict[str, Arm] = {BASELINE_ARM.folder: BASELINE_ARM}
    for question in questions:
        for arm in question.arms:
            arms.setdefault(arm.folder, arm)
    return list(arms.values())


def run_arms(
    questions: tuple[Question, ...],
    out: Path,
    steps: int,
    seeds: int,
    setting: Setting | None = None,
) -> int:
    """Train every arm that has not finished (each a resumable ``hfbench run``).

    Returns:
        0, or the exit code of the first sweep that failed.
    """
    arms = every_arm(questions)
    for index, arm in enumerate(arms, 1):
        if arm.profile is not None:
            path = out / "profiles" / f"{arm.folder}.toml"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(profile_text(arm.profile))
        command = arm_command(arm, out, steps, seeds, setting)
        print(f"[{index}/{len(arms)}] " + " ".join(command[2:]), flush=True)
        code = subprocess.run(command, check=False).returncode
        if code != 0:
            print(f"hfbench: error: the sweep of arm {arm.folder} exited {code}", file=sys.stderr)
            return code
    return 0


def arm_records(
    out: Path, arm: Arm, steps: int, seeds: int, setting: Setting | None = None
) -> list[RunRecord]:
    """An arm's finished runs at ``setting``, ``steps`` and seeds 0..seeds-1, seeds in order
    (invalid files are named on stderr, then ``InvalidRunFiles`` is raised)."""
    setting = setting or Setting()
    folder = out / arm.folder
    if not folder.is_dir():
        return []
    records = load_records([folder], skip_invalid=False, warn=sys.stderr)
    chosen = [r for r in records if r.config.steps == steps and r.seed < seeds and setting.holds(r)]
    return sorted(chosen, key=lambda r: r.seed)


def after_window_mean(records: list[RunRecord]) -> float | None:
    """Mean over seeds of the return of episodes that started after the window, or None
    where no seed has such an episode."""
    values = [
        r.summary.post_window_mean_return
        for r in records
        if r.summary.post_window_mean_return is not None
    ]
    return float(np.mean(values)) if values else None


def _arm_entry(scores: list[float], baseline: list[float]) -> dict[str, Any]:
    if not scores:
        return {"scores": [], "n": 0, "mean": None, "ci95": None}
    mean, low, high = mean_ci(scores)
    entry: dict[str, Any] = {"scores": scores, "n": len(scores), "mean": mean, "ci95": [low, high]}
    if scores and baseline:
        p = statistics.mann_whitney_p(scores, baseline)
        entry["improvement_pct"] = statistics.improvement_percent(scores, baseline)
        entry["p_vs_sac"] = None if math.isnan(p) else p
    return entry


def summarise(out: Path, steps: int, seeds: int, setting: Setting | None = None) -> dict[str, Any]:
    """The JSON document of every question from the run files under ``out`` at ``setting``.

    An arm appears once it has runs; ``complete`` says whether every arm has ``seeds``."""
    setting = setting or Setting()
    loaded: dict[str, list[RunRecord]] = {}  # per folder: arms share folders, load once

    def records_of(arm: Arm) -> list[RunRecord]:
        if arm.folder not in loaded:
            loaded[arm.folder] = arm_records(out, arm, steps, seeds, setting)
        return loaded[arm.folder]

    baseline = train_scores(records_of(BASELINE_ARM))
    complete = len(baseline) == seeds
    questions: dict[str, Any] = {}
    for question in QUESTIONS:
        arms = []
        for arm in question.arms:
            records = records_of(arm)
            scores = train_scores(records)
            complete = complete and len(scores) == seeds
            arms.append(
                {
                    "after_window_mean": after_window_mean(records),
                    "label": arm.label,
                    "group": arm.group,
                    "condition": arm.condition,
                    "flags": list(arm.arguments),
                    "channel_profile": None if arm.profile is None else dict(arm.profile[1]),
                    "folder": arm.folder,
                    **_arm_entry(scores, baseline),
                }
            )
        comparisons = []
        for label, discrete, continuous in question.comparisons:
            d = train_scores(records_of(discrete))
            c = train_scores(records_of(continuous))
            if not d or not c:
                continue
            p = statistics.mann_whitney_p(d, c)
            comparisons.append(
                {
                    "label": label,
                    "discrete_mean": float(np.mean(d)),
                    "continuous_mean": float(np.mean(c)),
                    "discrete_minus_continuous": float(np.mean(d) - np.mean(c)),
                    "p": None if math.isnan(p) else p,
                }
            )
        questions[question.name] = {
            "title": question.title,
            "x_label": question.x_label,
            "arms": arms,
            "discrete_vs_continuous": comparisons,
        }
    return {
        "what": (
            "The paper's open questions as sweeps: per arm the per-seed mean training return "
            "(the paper's metric), its mean with a 95 % bootstrap CI, the improvement over "
            "plain SAC and the two-sided Mann-Whitney p against SAC"
        ),
        "protocol": {
            "scenario": SCENARIO,
            "obs": setting.obs,
            "vehicle": setting.vehicle,
            "precision": setting.precision,
            "steps": steps,
            "seeds": seeds,
            "feedback_steps": 5000,
            "period": 2,
            "bins": 50,
        },
        "command": (
            f"python -m hfbench.studies.open_questions --obs {setting.obs} --vehicle "
            f"{setting.vehicle} --precision {setting.precision} --steps {steps} --seeds {seeds}"
        ),
        "baseline": _arm_entry(baseline, []),
        "questions": questions,
        "complete": complete,
        "machine": machine(),
        "git_commit": git_commit(),
    }


def _car(vehicle: str | None) -> str:
    """The car of a protocol in words (no ``vehicle``: a document from before the friction car,
    whose runs drove the kinematic bicycle)."""
    if vehicle == "dynamic":
        return "the friction-limited car"
    return "the kinematic bicycle (no grip limit)"


def _cell(entry: dict[str, Any]) -> str:
    if not entry["n"]:
        return "not run"
    low, high = entry["ci95"]
    return f"{entry['mean']:.1f} [{low:.1f}, {high:.1f}]"


def _p(value: float | None) -> str:
    return "—" if value is None else f"{value:.3f}"


def section(document: dict[str, Any]) -> str:
    """The report's Markdown section for an ``open_questions.json`` document."""
    protocol = document["protocol"]
    lines = [
        f"`{protocol['scenario']}`, {protocol['obs']} observation, "
        f"{_car(protocol.get('vehicle'))}, {protocol.get('precision', 'bf16')}, "
        f"{protocol['steps']} steps "
        f"per run, {protocol['seeds']} seeds per arm, the paper's window "
        f"({protocol['feedback_steps']} steps, alternate steps, 50 bins) unless the arm "
        "changes it. Per arm the mean training return per seed (95 % bootstrap CI), the "
        "improvement over plain SAC, the Mann–Whitney p against SAC and the mean return of "
        "the episodes that started after the window (what SAC kept of the feedback; "
        f"docs/design-notes.md, Metrics). Plain SAC: {_cell(document['baseline'])}. Made by "
        f"`{document['command']}`.",
        "",
    ]
    if not document["complete"]:
        seeds = protocol["seeds"]
        arms = {a["folder"]: a["n"] for q in document["questions"].values() for a in q["arms"]}
        done = sum(n == seeds for n in arms.values())
        lines += [
            f"**Incomplete**: {done} of {len(arms)} distinct arms have all {seeds} seeds (plain "
            f"SAC: {document['baseline']['n']}); the rows with fewer are still to train (the "
            "same command trains only what is missing).",
            "",
        ]
    for name, question in document["questions"].items():
        lines += [
            f"### {question['title']}",
            "",
            f"![{name}](plots/{PLOT_PREFIX}{name}.png)",
            "",
            "| arm | condition | seeds | return | vs SAC | p | after window |",
            "|---|---|---|---|---|---|---|",
        ]
        for arm in question["arms"]:
            label = f"{arm['label']} ({arm['group']})" if arm["group"] else arm["label"]
            gain = arm.get("improvement_pct")
            after = arm["after_window_mean"]
            lines.append(
                f"| {label} | {arm['condition']} | {arm['n']} | {_cell(arm)} | "
                f"{'—' if gain is None else f'{gain:+.1f} %'} | {_p(arm.get('p_vs_sac'))} | "
                f"{'—' if after is None else f'{after:.1f}'} |"
            )
        if question["discrete_vs_continuous"]:
            lines += [
                "",
                "| human | discrete | continuous | discrete − continuous | p |",
                "|---|---|---|---|---|",
            ]
            for c in question["discrete_vs_continuous"]:
                lines.append(
                    f"| {c['label']} | {c['discrete_mean']:.1f} | {c['continuous_mean']:.1f} | "
                    f"{c['discrete_minus_continuous']:+.1f} | {_p(c['p'])} |"
                )
        lines.append("")
    return "\n".join(lines)


GROUP_COLOURS = {"": "tab:green", "discrete": "tab:green", "continuous": "tab:orange"}


def plot(document: dict[str, Any], plots: Path) -> list[Path]:
    """One figure per question: each arm's mean return with its 95 % CI, SAC's as a band."""
    import textwrap

    from hfbench.analysis.plots import _new_figure, _save

    written: list[Path] = []
    sac = document["baseline"]
    for name, question in document["questions"].items():
        arms = [a for a in question["arms"] if a["n"]]
        if not arms:
            continue
        groups = list(dict.fromkeys(a["group"] for a in arms))
        labels = list(dict.fromkeys(a["label"] for a in arms))
        figure = _new_figure(max(5.0, 0.9 * len(labels) + 2.0), 3.8)
        ax = figure.subplots()
        offset = 0.12 if len(groups) > 1 else 0.0
        for g, group in enumerate(groups):
            members = [a for a in arms if a["group"] == group]
            x = np.array([labels.index(a["label"]) for a in members], dtype=float)
            x += (g - (len(groups) - 1) / 2) * 2 * offset
            means = np.array([a["mean"] for a in members])
            low = means - np.array([a["ci95"][0] for a in members])
            high = np.array([a["ci95"][1] for a in members]) - means
            ax.errorbar(
                x,
                means,
                yerr=[low, high],
                fmt="o",
                color=GROUP_COLOURS.get(group, "tab:gray"),
                capsize=3,
                label=group or f"feedback ({members[0]['n']} seeds)",
            )
        if sac["n"]:
            ax.axhspan(sac["ci95"][0], sac["ci95"][1], color=colour(SAC.name), alpha=0.15)
            ax.axhline(sac["mean"], color=colour(SAC.name), lw=1.2, label=f"sac ({sac['n']} seeds)")
        tilted = len(labels) > 6
        ax.set_xticks(
            range(len(labels)),
            [textwrap.fill(label, 16) for label in labels],
            rotation=30 if tilted else 0,
            ha="right" if tilted else "center",
            fontsize=8,
        )
        ax.set_xlabel(question["x_label"])
        ax.set_ylabel("mean training return (95 % CI)")
        ax.set_title(textwrap.fill(question["title"], 70), fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
        written += _save(figure, plots, PLOT_PREFIX + name)
    return written


def main(argv: list[str] | None = None) -> int:
    """Train the missing arms, then summarise, plot and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/open-questions"))
    parser.add_argument("--json", type=Path, default=Path("results") / JSON_FILE)
    parser.add_argument("--plots", type=Path, default=Path("results/plots"))
    parser.add_argument("--steps", type=int, default=STEPS)
    parser.add_argument("--seeds", type=int, default=SEEDS)
    parser.add_argument("--obs", choices=OBSERVATIONS, default=Setting.obs)
    parser.add_argument("--vehicle", choices=VEHICLES, default=Setting.vehicle)
    parser.add_argument("--precision", choices=PRECISIONS, default=Setting.precision)
    parser.add_argument("--only", choices=[q.name for q in QUESTIONS], action="append")
    parser.add_argument(
        "--summarise-only", action="store_true", help="train nothing; summarise the runs there"
    )
    args = parser.parse_args(argv)
    if args.steps < 1 or args.seeds < 1:
        parser.error("--steps and --seeds must be >= 1")
    chosen = tuple(q for q in QUESTIONS if not args.only or q.name in args.only)
    setting = Setting(args.obs, args.vehicle, args.precision)
    if not args.summarise_only:
        code = run_arms(chosen, args.out, args.steps, args.seeds, setting)
        if code != 0:
            return code
    document = summarise(args.out, args.steps, args.seeds, setting)
    write_json_atomic(args.json, document)
    plot(document, args.plots)
    print(section(document))
    print(f"figures: {args.json}, {args.plots}/{PLOT_PREFIX}*.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
