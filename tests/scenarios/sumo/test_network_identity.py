"""Content-addressed user networks: an edited network file never reuses old runs."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pytest

from hfbench.cli.cmd_run import build_configs
from hfbench.cli.entry import build_parser, main
from hfbench.protocol.builders import spec_for
from hfbench.scenarios.common.errors import InvalidNetwork
from hfbench.scenarios.sumo.network import network_digest, sumo_binary


@pytest.fixture
def net(tmp_path: Path) -> Path:
    out = tmp_path / "town.net.xml"
    subprocess.run(
        [
            str(sumo_binary("netgenerate")),
            "--grid",
            "--grid.number",
            "2",
            "--grid.length",
            "100",
            "--output-file",
            str(out),
        ],
        check=True,
        capture_output=True,
    )
    return out


def _edit(path: Path) -> None:
    """Change the file's content, not its network: the id must still change."""
    with path.open("a") as f:
        f.write("<!-- edited -->\n")


def _configs(net: Path):
    argv = ["run", "--net", str(net), "--obs", "truth", "--conditions", "sac", "--seeds", "2"]
    return build_configs(build_parser().parse_args(argv))


def test_run_and_protocol_ids_hash_the_file_content(net: Path) -> None:
    before = _configs(net)
    assert before[0].net_sha256 == network_digest(net)
    assert [c.run_id() for c in _configs(net)] == [c.run_id() for c in before]
    _edit(net)
    after = _configs(net)
    assert {c.run_id() for c in after}.isdisjoint(c.run_id() for c in before)
    assert after[0].protocol_id() != before[0].protocol_id()


def test_a_network_edited_after_planning_is_refused(net: Path) -> None:
    config = _configs(net)[0]
    spec_for(config)
    _edit(net)
    with pytest.raises(InvalidNetwork, match="changed since the sweep was planned"):
        spec_for(config)


def test_edited_network_retrains(net: Path, tmp_path: Path) -> None:
    out = tmp_path / "sweep"
    argv = [
        "run",
        "--net",
        str(net),
        "--obs",
        "truth",
        "--conditions",
        "sac",
        "--seeds",
        "1",
        "--steps",
        "120",
        "--eval-episodes",
        "0",
        "--workers",
        "1",
        "--quiet",
        "--out",
        str(out),
    ]
    assert main(argv) == 0
    first = {p.name for p in (out / "runs").glob("*.json")}
    assert main(argv) == 0  # unchanged network: the finished run is reused
    assert {p.name for p in (out / "runs").glob("*.json")} == first and len(first) == 1
    _edit(net)
    assert main(argv) == 0
    runs = {p.name for p in (out / "runs").glob("*.json")}
    assert len(runs) == 2 and first < runs  # a new run for the new content
