"""The report's highway-env cross-check: each highway-env protocol's findings set beside every
SUMO driving protocol's, comparison by comparison, and whether the two point the same way.

A *comparison* is a feedback condition's improvement over ``sac`` (the paper's metric with the
leaderboard's 95 % interval) or a channel's discrete − continuous (the leaderboard's
``encodings``, same unit). Two findings point the *same way* when their estimates have the
same sign; a finding is *shown* where its interval excludes 0. highway-env's car, roads and
traffic are not ours, so a SUMO finding that highway-env shows the other way is one of our
simulator's, not of the feedback's.
"""

from __future__ import annotations

from typing import Any, NamedTuple

from hfbench.analysis import leaderboard
from hfbench.analysis.markdown_text import md_text
from hfbench.scenarios.envs.highway_tracks import is_highway

HEADING = "## highway-env against the SUMO tracks"
Protocol = tuple[str, str]  # (scenario, protocol id)


class Finding(NamedTuple):
    """One comparison's estimate [%] and its 95 % interval (None where there is none)."""

    value: float | None
    low: float | None
    high: float | None

    @property
    def shown(self) -> bool:
        """The interval excludes 0."""
        return self.low is not None and self.high is not None and (self.low > 0 or self.high < 0)


def findings(document: dict[str, Any]) -> dict[Protocol, dict[str, Finding]]:
    """Per driving (scenario, protocol) its findings by comparison name (``steer-discrete
    over sac``, ``steer: discrete − continuous``); the pendulum is left out."""
    out: dict[Protocol, dict[str, Finding]] = {}
    for e in document["entries"]:
        if e["scenario"] == leaderboard.PENDULUM_SCENARIO or e["condition"] == leaderboard.BASELINE:
            continue
        t = e["train_return"]
        finding = Finding(e["improvement_pct"], t["improvement_ci_low"], t["improvement_ci_high"])
        out.setdefault((e["scenario"], e["protocol_id"]), {})[f"{e['condition']} over sac"] = (
            finding
        )
    for c in document.get("encodings") or []:
        if c["scenario"] == leaderboard.PENDULUM_SCENARIO:
            continue
        finding = Finding(c["difference_pct"], c["difference_ci_low"], c["difference_ci_high"])
        out.setdefault((c["scenario"], c["protocol_id"]), {})[
            f"{c['channel']}: discrete − continuous"
        ] = finding
    return out


def direction(ours: Finding, theirs: Finding) -> str | None:
    """``same``/``opposite`` and which of the two is shown (``both shown``, ``highway-env's
    shown``, ``SUMO's shown``, ``neither shown``); None where either estimate is missing or
    0 (no direction to compare). ``theirs`` is highway-env's."""
    if not ours.value or not theirs.value:
        return None
    way = "same" if (ours.value > 0) == (theirs.value > 0) else "opposite"
    if ours.shown and theirs.shown:
        which = "both shown"
    elif theirs.shown:
        which = "highway-env's shown"
    elif ours.shown:
        which = "SUMO's shown"
    else:
        which = "neither shown"
    return f"{way}, {which}"


def _cell(f: Finding) -> str:
    if f.value is None:
        return "—"
    if f.low is None or f.high is None:
        return f"{f.value:+.1f} %"
    return f"{f.value:+.1f} % [{f.low:+.1f}, {f.high:+.1f}]"


def cross_check_section(document: dict[str, Any], labels: dict[Protocol, str]) -> list[str]:
    """The report's lines of the cross-check, or none where no highway-env protocol ran
    beside a SUMO driving one.

    Args:
        document: The leaderboard document.
        labels: Per (scenario, protocol) the name tables use for it (``curvy_loop latent``),
            as Markdown text; a protocol it lacks is named by its escaped scenario.
    """
    found = findings(document)
    highway = [k for k in found if is_highway(k[0])]
    sumo = [k for k in found if not is_highway(k[0])]
    if not highway or not sumo:
        return []
    lines = [
        HEADING,
        "",
        "Each comparison of a highway-env protocol beside the same comparison on every SUMO "
        "driving protocol: the paper's metric, improvement over `sac` or discrete − "
        "continuous [%], with 95 % CIs (Welch below 10 seeds, else bootstrap). *Same* means "
        "the two estimates have the same sign; a finding is *shown* where its interval "
        "excludes 0. highway-env's car is kinematic (no grip limit) and its roads and traffic "
        "are not ours.",
        "",
        "| comparison | highway-env | its value [95 % CI] | SUMO | its value [95 % CI] "
        "| direction |",
        "|---|---|---|---|---|---|",
    ]
    counts: dict[str, int] = {}
    for h in highway:
        for s in sumo:
            for name, theirs in found[h].items():
                ours = found[s].get(name)
                if ours is None:
                    continue
                way = direction(ours, theirs)
                if way is not None:
                    counts[way] = counts.get(way, 0) + 1
                lines.append(
                    f"| {name} | {labels.get(h, md_text(h[0]))} | {_cell(theirs)} "
                    f"| {labels.get(s, md_text(s[0]))} | {_cell(ours)} | {way or '—'} |"
                )
    total = sum(counts.values())
    same = sum(n for way, n in counts.items() if way.startswith("same"))
    both = counts.get("same, both shown", 0)
    against = counts.get("opposite, both shown", 0)
    lines += [
        "",
        f"Of {total} pairs with a direction, {same} point the same way ({both} shown on both "
        f"tracks) and {total - same} the opposite way ({against} shown on both).",
        "",
    ]
    return lines
