"""Run files from a shared folder that would crash a reader or pass as numbers they are not:
each is one invalid file, named in one line; ``--skip-invalid`` goes on without it, otherwise
exit 2."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from hfbench.cli.entry import main
from tests.conftest import TINY_PENDULUM

DEEP = "[" * 200_000 + "]" * 200_000


def _deep_in(document: dict) -> str:
    nested: object = 1
    for _ in range(100):
        nested = {"a": nested}
    return json.dumps({**document, "extra": nested})


def _number(document: dict, text: str) -> str:
    document["summary"]["train_mean_return"] = 12345.678
    return json.dumps(document).replace("12345.678", text)


CASES = {
    "200k brackets": (lambda d: DEEP, "nested deeper than"),
    "100 levels": (_deep_in, "nested deeper than 64 levels"),
    "NaN": (lambda d: _number(d, "NaN"), "NaN is not a finite number"),
    "Infinity": (lambda d: _number(d, "-Infinity"), "-Infinity is not a finite number"),
    "1e400": (lambda d: _number(d, "1e400"), "number 1e400 is not finite"),
    "huge integer": (lambda d: _number(d, "9" * 30), "is out of range"),
    "unknown condition": (lambda d: json.dumps({**d, "condition": "sac-pro"}), "'sac-pro'"),
    "unknown config condition": (
        lambda d: json.dumps({**d, "config": {**d["config"], "condition": "<b>x</b>"}}),
        "unknown condition '<b>x</b>' at config/condition",
    ),
}


@pytest.fixture
def folder(tiny_sweep: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "shared-results"
    shutil.copytree(tiny_sweep, copy)
    return copy


def _poison(folder: Path, case: str) -> Path:
    path = sorted((folder / "runs").glob("*.json"))[0]
    make, _ = CASES[case]
    path.write_text(make(json.loads(path.read_text())))
    return path


def _lines(capfd) -> list[str]:
    return capfd.readouterr().err.strip().splitlines()


@pytest.mark.parametrize("case", sorted(CASES))
def test_leaderboard_names_the_file_and_goes_on_or_stops(folder, case, capfd):
    path = _poison(folder, case)
    capfd.readouterr()
    assert main(["leaderboard", str(folder), "--format", "json", "--skip-invalid"]) == 0
    err = _lines(capfd)
    assert len(err) == 1 and err[0].startswith("hfbench: warning: invalid run file"), err
    assert path.name in err[0] and CASES[case][1] in err[0], err
    assert main(["leaderboard", str(folder)]) == 2
    err = _lines(capfd)
    assert len(err) == 1 and path.name in err[0] and "--skip-invalid" in err[0], err


@pytest.mark.parametrize(
    "argv",
    [["plot", "{dir}", "--out", "{dir}/figs"], ["report", "{dir}"], ["report", "{dir}", "--html"]],
    ids=" ".join,
)
def test_plot_and_report_skip_a_200k_bracket_file(folder, argv, capfd):
    path = _poison(folder, "200k brackets")
    argv = [a.replace("{dir}", str(folder)) for a in argv]
    capfd.readouterr()
    assert main(argv) == 2
    assert len(err := _lines(capfd)) == 1 and path.name in err[0], err
    assert main([*argv, "--skip-invalid"]) == 0
    err = _lines(capfd)
    assert len(err) == 1 and "warning" in err[0] and path.name in err[0], err


def test_watch_refuses_a_200k_bracket_file_in_one_line(folder, capfd):
    path = _poison(folder, "200k brackets")
    capfd.readouterr()
    assert main(["watch", str(path)]) == 2
    err = _lines(capfd)
    assert len(err) == 1 and "not a valid hfbench run file" in err[0], err
    assert "nested deeper than" in err[0]


def test_run_trains_a_200k_bracket_file_again_with_a_notice(folder, capfd):
    path = _poison(folder, "200k brackets")
    capfd.readouterr()
    assert main([*TINY_PENDULUM, "--out", str(folder)]) == 0
    err = _lines(capfd)
    assert len(err) == 1 and path.name in err[0] and "training it again" in err[0], err
    assert json.loads(path.read_text())["schema_version"] == 1
