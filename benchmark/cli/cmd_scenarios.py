"""``hfbench scenarios build``: build (or find in the cache) every catalogue network."""

from __future__ import annotations

import argparse
import time


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``scenarios``."""
    p = sub.add_parser("scenarios", help="manage the scenario catalogue's SUMO networks")
    actions = p.add_subparsers(dest="action", required=True)
    build = actions.add_parser("build", help="build every catalogue network with netconvert")
    build.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Build each network (cached by the sources' hash) and print where it is."""
    from hfbench.scenarios.sumo.network import catalogue_scenarios, scenario_network

    for name in catalogue_scenarios():
        start = time.perf_counter()
        path = scenario_network(name)
        print(f"{name:16s} {path}  ({time.perf_counter() - start:.1f} s)")
    return 0
