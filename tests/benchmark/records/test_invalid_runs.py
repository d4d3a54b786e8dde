"""Nothing disappears silently: unreadable and wrong-schema run files are named, one line
each; readers stop unless --skip-invalid; resume trains a corrupt run again with a notice;
tables tell protocols apart."""

from __future__ import annotations

import ast
import json
import shutil
from dataclasses import replace
from pathlib import Path

import pytest

from hfbench.analysis import leaderboard
from hfbench.cli.entry import main
from hfbench.records.run_files import load_runs
from hfbench.records.run_record import load_records
from tests.conftest import TINY_PENDULUM

PACKAGE = Path(__file__).resolve().parents[3] / "benchmark"


@pytest.fixture
def broken_sweep(tiny_sweep: Path, tmp_path: Path) -> tuple[Path, list[str]]:
    """A copy of the tiny sweep with one truncated and one wrong-schema run file."""
    folder = tmp_path / "sweep"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    files = sorted((folder / "runs").glob("*.json"))
    files[0].write_text(files[0].read_text()[:200])
    document = json.loads(files[1].read_text())
    del document["summary"]
    files[1].write_text(json.dumps(document))
    return folder, [files[0].name, files[1].name]


@pytest.mark.parametrize(
    "argv",
    [["leaderboard", "{dir}"], ["plot", "{dir}", "--out", "{dir}/figs"], ["report", "{dir}"]],
    ids=lambda a: a[0],
)
def test_readers_name_every_invalid_file_and_stop(broken_sweep, argv, capfd) -> None:
    folder, names = broken_sweep
    argv = [a.replace("{dir}", str(folder)) for a in argv]
    assert main(argv) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == len(names) + 1, err
    for name, line in zip(names, err, strict=False):
        assert line.startswith("hfbench: error: invalid run file") and name in line
    assert "not valid JSON" in err[0] and "run schema" in err[1]
    assert "--skip-invalid" in err[-1]
    assert not (folder / "report.md").exists() and not list(folder.rglob("*.png"))

    assert main([*argv, "--skip-invalid"]) == 0
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == len(names) and all("warning: invalid run file" in line for line in err)


def test_resume_trains_a_corrupt_run_again_with_a_notice(broken_sweep, capfd) -> None:
    folder, names = broken_sweep
    assert main([*TINY_PENDULUM, "--out", str(folder)]) == 0
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 2, err
    for name, line in zip(names, err, strict=False):
        assert "warning: invalid run file" in line and name in line and "training it again" in line
    assert len(load_runs([folder], skip_invalid=False)) == 3


def test_tables_show_the_protocol_when_a_folder_holds_several(tiny_sweep: Path) -> None:
    runs = load_records([tiny_sweep], skip_invalid=False)
    assert "protocol" not in leaderboard.columns(leaderboard.build(runs))
    other = [replace(r, run_id=r.run_id[::-1], protocol_id="f" * len(r.protocol_id)) for r in runs]
    document = leaderboard.build(runs + other)
    header = leaderboard.columns(document)
    assert header[1] == "protocol"
    table = leaderboard.rows(document)
    assert {row[1] for row in table} == {runs[0].protocol_id[:8], "f" * 8}
    assert all(len(row) == len(header) for row in table)
    assert "| protocol |" in leaderboard.to_markdown(document)


def _imports(path: Path) -> set[str]:
    tree = ast.parse(path.read_text())
    names = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.module:
            names.add(node.module)
        elif isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
    return names


def test_library_imports_no_command_module_and_backends_no_cycle() -> None:
    for path in PACKAGE.rglob("*.py"):
        if path.parent.name == "cli":
            continue  # the dispatcher imports the commands by name
        commands = {m for m in _imports(path) if m.startswith("hfbench.cli")}
        assert not commands, f"{path.name} imports {commands}"
    sweep = PACKAGE / "sweep"
    assert "hfbench.sweep.orchestrator" not in _imports(sweep / "ray_backend.py")
    assert "hfbench.sweep.orchestrator" not in _imports(sweep / "work_units.py")
    assert "hfbench.sweep.ray_backend" not in _imports(sweep / "work_units.py")
