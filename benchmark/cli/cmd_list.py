"""``hfbench list``: scenarios, conditions, presets and simulated-human profiles."""

from __future__ import annotations

import argparse
import json

from rich.console import Console
from rich.table import Table

from hfbench.oracles.human_model.levels import level_names, load_level
from hfbench.protocol.conditions import CONDITIONS, conditions_of
from hfbench.protocol.presets import describe, preset_names
from hfbench.scenarios.envs.registry import list_scenarios


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``list``."""
    p = sub.add_parser("list", help="list scenarios, conditions, presets and simulated humans")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(handler=main)


def catalogue() -> dict:
    """Everything ``list`` shows, as a JSON-ready dict."""
    return {
        "scenarios": [
            {
                "name": s.name,
                "kind": s.kind,
                "env_id": s.env_id,
                "description": s.description,
                "conditions": [c.name for c in conditions_of(s.kind, every=True)],
                "observations": list(s.observations),
            }
            for s in list_scenarios()
        ],
        "conditions": {c.name: c.help for c in CONDITIONS},
        "presets": {name: describe(name) for name in preset_names()},
        "human_profiles": {name: load_level(name).description for name in level_names()},
    }


def wide_console() -> Console:
    """The terminal's width, or 200 columns when piped (as the leaderboard's tables; the
    leaderboard module itself, with SciPy and rliable behind it, is not imported here)."""
    console = Console()
    return console if console.is_terminal else Console(width=200)


def main(args: argparse.Namespace) -> int:
    """Print the catalogue."""
    data = catalogue()
    if args.json:
        print(json.dumps(data, indent=1))
        return 0
    console = wide_console()
    table = Table(title="scenarios")
    for column in ("name", "kind", "env id", "observations", "description"):
        table.add_column(column)
    for s in data["scenarios"]:
        table.add_row(
            s["name"], s["kind"], s["env_id"], ", ".join(s["observations"]), s["description"]
        )
    console.print(table)
    conditions = Table(title="conditions")
    conditions.add_column("name")
    conditions.add_column("feedback")
    for name, text in data["conditions"].items():
        conditions.add_row(name, text)
    console.print(conditions)
    for name, text in data["presets"].items():
        console.print(f"preset [bold]{name}[/bold]: {text}")
    for name, text in data["human_profiles"].items():
        console.print(f"simulated human [bold]{name}[/bold] (--channel-profile {name}): {text}")
    return 0
