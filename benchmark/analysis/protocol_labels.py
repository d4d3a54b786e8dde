"""Names for a scenario's protocols that say how they differ (``latent, dynamic, typical``).

A folder of runs may hold several protocols of one scenario: the published kinematic-car
sweeps beside the friction-limited car's, the truth and latent modes, a simulated-human
level's runs beside the expert's, a bf16 sweep beside an fp32 one. Tables and figure files
tell them apart by the settings that differ among them, in the order of ``SETTING_FIELDS``;
the protocol id's first 8 hex digits are added only where those settings do not tell two
apart.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Mapping
from typing import Any

from hfbench.protocol.conditions import get_condition

# The settings a label may name, in the order it names them; then the feedback channels of
# the protocol's conditions, named only where the settings leave two protocols alike (a
# level's steer runs and head runs are two protocols: their channels' constants differ).
SETTING_FIELDS = ("obs", "vehicle", "friction", "precision", "human_level", "episodes", "steps")
TIEBREAK_FIELD = "channels"


def _text(field: str, value: Any) -> str:
    if field == "friction":
        return f"μ {value:g}"
    if field in ("episodes", "steps"):
        return f"{value} {field}" if value is not None else f"no {field} budget"
    if field == "channels":
        return "+".join(value)
    return str(value)


def protocol_tags(
    settings: Mapping[tuple[str, str], Mapping[str, Any]],
) -> dict[tuple[str, str], str]:
    """A tag per (scenario, protocol id): empty where the scenario has one protocol, else the
    settings that differ among the scenario's protocols, comma-separated.

    Args:
        settings: Per (scenario, protocol id) the values of ``SETTING_FIELDS`` and
            ``TIEBREAK_FIELD`` (a tuple of channel names); missing or None values are left
            out of a tag (``human_level`` of a ``sac``-only protocol).

    Returns:
        E.g. ``{("curvy_loop", "ab12..."): "latent, dynamic"}``; where two protocols would
        get the same tag, each gets its protocol id's first 8 hex digits after it.
    """
    by_scenario: dict[str, list[str]] = defaultdict(list)
    for scenario, protocol in settings:
        by_scenario[scenario].append(protocol)
    tags: dict[tuple[str, str], str] = {}
    for scenario, protocols in by_scenario.items():
        if len(protocols) == 1:
            tags[(scenario, protocols[0])] = ""
            continue
        rows = [settings[(scenario, p)] for p in protocols]
        differing = [f for f in SETTING_FIELDS if len({repr(row.get(f)) for row in rows}) > 1]
        texts = {p: _tag(row, differing) for p, row in zip(protocols, rows, strict=True)}
        first = list(texts.values())
        for p, row in zip(protocols, rows, strict=True):
            if first.count(texts[p]) > 1 and row.get(TIEBREAK_FIELD):
                texts[p] = _tag(row, [*differing, TIEBREAK_FIELD])
        counts = list(texts.values())
        for p, text in texts.items():
            unique = counts.count(text) == 1 and text
            tags[(scenario, p)] = text if unique else f"{text} ({p[:8]})".lstrip()
    return tags


def _tag(row: Mapping[str, Any], fields: list[str]) -> str:
    return ", ".join(_text(f, row[f]) for f in fields if row.get(f) is not None)


def settings_from_entries(
    entries: list[dict[str, Any]],
) -> dict[tuple[str, str], dict[str, Any]]:
    """``protocol_tags``'s input from leaderboard entries (``settings_of_groups`` of them
    grouped by scenario and protocol id)."""
    groups: dict[tuple[str, str], dict[str, dict[str, Any]]] = defaultdict(dict)
    for entry in entries:
        groups[(entry["scenario"], entry["protocol_id"])][entry["condition"]] = entry
    return settings_of_groups(groups)


def settings_of_groups(
    groups: Mapping[tuple[str, str], Mapping[str, Mapping[str, Any]]],
) -> dict[tuple[str, str], dict[str, Any]]:
    """``protocol_tags``'s input from leaderboard entries by (scenario, protocol id) and
    condition: the settings of the group's first entry with an expert (else its first) and
    the channels of its conditions."""
    settings = {}
    for key, by_condition in groups.items():
        channels = sorted(
            {c for name in by_condition if (c := get_condition(name).channel) is not None}
        )
        group = list(by_condition.values())
        first = next((e for e in group if e.get("human_level") is not None), group[0])
        row = {f: first.get(f) for f in SETTING_FIELDS}
        settings[key] = {**row, TIEBREAK_FIELD: tuple(channels)}
    return settings
