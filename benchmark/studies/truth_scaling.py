"""Does the truth observation's mix of units hold SAC back? ``truth`` against ``truth_scaled``.

The published driving results had the latent mode ahead of the truth mode in every condition,
backwards for an observation that holds the true state. The plain truth features mix units
(lateral [m], heading error [rad], speed [m/s] about 10, curvature [1/m] about 0.04); the
``truth_scaled`` mode divides each by its typical magnitude
(``scenarios.envs.observations.ScaledTruthObservation``). This study reads sweeps that differ
only in that (same scenario, car, conditions, seeds and budget) and compares them per
condition on the per-seed mean training return, the laps completed in training and the mean
evaluation return: the means with Student-t 95 % intervals, the difference (scaled − plain)
with its Welch interval and p-value (None where both groups are constant), and the minimum
detectable effect at 80 % power.

Usage: ``python -m hfbench.studies.truth_scaling OUT.json LABEL=PLAIN_DIR,SCALED_DIR ...``
(each DIR a sweep folder of ``hfbench run``).
"""

from __future__ import annotations

import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.analysis.statistics import (
    minimum_detectable_effect,
    t_interval,
    welch_interval,
    welch_p,
)
from hfbench.protocol.config import RunConfig
from hfbench.records.provenance import provenance
from hfbench.records.run_files import load_runs
from hfbench.studies.study_output import write_result

MEASURES = ("train_mean_return", "train_laps", "eval_mean_return")


def run_measures(run: dict[str, Any]) -> dict[str, float]:
    """One run's per-seed values of ``MEASURES``: mean training return, laps completed in
    training (count), mean evaluation return (NaN without evaluation episodes)."""
    episodes = run["episodes"]
    evals = run.get("eval_returns") or []
    return {
        "train_mean_return": float(np.mean(episodes["returns"])),
        "train_laps": float(sum(bool(s) for s in episodes.get("successes", []))),
        "eval_mean_return": float(np.mean(evals)) if evals else float("nan"),
    }


def _by_condition(
    folder: Path, obs: str
) -> tuple[dict[str, dict[str, list[float]]], dict[str, Any]]:
    runs = load_runs([folder], skip_invalid=False)
    if not runs:
        raise ValueError(f"no run files in {folder}")
    other = sorted({run["config"]["obs"] for run in runs} - {obs})
    if other:
        raise ValueError(f"{folder} holds runs with --obs {', '.join(other)}, not only {obs}")
    table: dict[str, dict[str, list[float]]] = defaultdict(lambda: defaultdict(list))
    for run in sorted(runs, key=lambda r: (r["condition"], r["seed"])):
        for name, value in run_measures(run).items():
            table[run["condition"]][name].append(value)
    config = RunConfig.from_dict(runs[0]["config"])
    setting = {
        key: getattr(config, key)
        for key in ("scenario", "vehicle", "episodes", "steps", "feedback_steps", "precision")
    }
    return table, setting


def _finite_or_none(value: float) -> float | None:
    """``value``, or None where it is NaN (a p-value of two constant groups)."""
    return None if np.isnan(value) else value


def _summary(values: list[float]) -> dict[str, Any]:
    interval = t_interval(values)
    return {"per_seed": values, "mean": float(np.mean(values)), "ci95": interval}


def compare(plain: Path, scaled: Path) -> dict[str, Any]:
    """Per condition and measure: both modes' summaries and the scaled − plain difference."""
    plain_table, setting = _by_condition(plain, "truth")
    scaled_table, scaled_setting = _by_condition(scaled, "truth_scaled")
    if setting != scaled_setting:
        raise ValueError(f"the sweeps differ beyond the observation: {setting} {scaled_setting}")
    conditions: dict[str, Any] = {}
    for condition in sorted(set(plain_table) & set(scaled_table)):
        cells: dict[str, Any] = {}
        for name in MEASURES:
            x, y = scaled_table[condition][name], plain_table[condition][name]
            if any(np.isnan(x)) or any(np.isnan(y)):
                continue
            cells[name] = {
                "truth": _summary(y),
                "truth_scaled": _summary(x),
                "difference": float(np.mean(x) - np.mean(y)),
                "difference_ci95_welch": welch_interval(x, y),
                "welch_p": _finite_or_none(welch_p(x, y)),
                "mde_80": minimum_detectable_effect(x, y),
            }
        conditions[condition] = cells
    return {"setting": setting, "conditions": conditions}


def main(argv: list[str]) -> int:
    """``OUT.json LABEL=PLAIN_DIR,SCALED_DIR ...``: compare each pair, write OUT.json."""
    if len(argv) < 2:
        print("usage: truth_scaling OUT.json LABEL=PLAIN_DIR,SCALED_DIR ...", file=sys.stderr)
        return 2
    studies = {}
    for pair in argv[1:]:
        label, _, folders = pair.partition("=")
        plain, _, scaled = folders.partition(",")
        studies[label] = compare(Path(plain), Path(scaled))
    result = {
        "what": "truth against truth_scaled: per-seed mean training return, training laps, "
        "mean eval return; scaled - plain with Welch 95 % interval, p and MDE (80 % power)",
        "studies": studies,
        **provenance(),
    }
    return write_result(result, argv[:1])


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
