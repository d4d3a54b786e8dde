"""``hfbench --help`` and ``hfbench list`` start fast: they import only the command they run,
and neither torch, SB3, SciPy, the simulators nor the plotting stack (what took seconds)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hfbench.cli.entry import COMMANDS, EVERY, build_parser, command_of

HEAVY = ("torch", "stable_baselines3", "scipy", "rliable", "matplotlib", "pandas", "libsumo",
         "sumolib", "pybullet", "mujoco", "cv2", "pygame", "pyarrow", "minari")  # fmt: skip
PROBE = """
import contextlib, io, json, sys
from hfbench.cli.entry import main
with contextlib.redirect_stdout(io.StringIO()) as out:
    try:
        code = main(sys.argv[1:])
    except SystemExit as stop:
        code = stop.code
print(json.dumps({"code": code, "out": out.getvalue(), "modules": sorted(sys.modules)}))
"""


@pytest.mark.parametrize("argv", [["--help"], ["list"], ["list", "--json"]])
def test_help_and_list_import_nothing_heavy(argv: list[str]) -> None:
    done = subprocess.run(
        [sys.executable, "-c", PROBE, *argv], capture_output=True, text=True, check=True
    )
    result = json.loads(done.stdout.splitlines()[-1])
    assert result["code"] == 0
    loaded = {m.split(".")[0] for m in result["modules"]}
    assert not loaded & set(HEAVY), sorted(loaded & set(HEAVY))
    if argv == ["--help"]:
        assert all(name in result["out"] for name in COMMANDS)  # every command is listed


def test_each_commands_help_line_is_its_own() -> None:
    parser = build_parser(EVERY)
    (sub,) = [a for a in parser._actions if a.dest == "command"]
    full = {a.dest: a.help for a in sub._choices_actions}
    assert full == {name: line for name, (_, line) in COMMANDS.items()}


def test_the_command_is_the_first_word_that_names_one() -> None:
    assert command_of(["run", "--scenario", "list"]) == "run"
    assert command_of(["--help"]) is None and command_of(["nosuch", "run"]) is None
