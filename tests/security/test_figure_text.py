"""Figures of run files whose scenario names hold mathtext: drawn, the names as text."""

from __future__ import annotations

import json
import shutil

from hfbench.analysis.plots import _plain
from hfbench.cli.entry import main


def test_a_scenario_name_with_dollars_is_drawn_not_parsed(tiny_sweep, tmp_path):
    folder = tmp_path / "shared-results"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    for path in (folder / "runs").glob("*.json"):
        document = json.loads(path.read_text())
        document["scenario"] = document["config"]["scenario"] = r"road $\foo{$ x"
        path.write_text(json.dumps(document))
    assert main(["plot", str(folder)]) == 0  # mathtext raised ParseFatalException before
    assert any((folder / "plots").glob("improvement_*.png"))


def test_plain_escapes_every_dollar() -> None:
    assert _plain(r"a $x$ $$") == r"a \$x\$ \$\$"
