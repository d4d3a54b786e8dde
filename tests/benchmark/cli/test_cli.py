"""The command line, in process, with tiny budgets; output checked against the schemas."""

import json

import pytest

from hfbench.cli.entry import main
from hfbench.records.run_files import validate
from tests.conftest import TINY_PENDULUM, episode_returns


def test_run_writes_valid_run_files_and_leaderboard(tiny_sweep):
    runs = sorted((tiny_sweep / "runs").glob("*.json"))
    assert len(runs) == 3
    by_condition = {}
    for path in runs:
        document = json.loads(path.read_text())
        validate(document, "run")
        by_condition[document["condition"]] = document
    assert set(by_condition) == {"sac", "oracle-continuous", "oracle-discrete"}
    assert by_condition["sac"]["summary"]["expert_steps"] == 0
    for condition in ("oracle-continuous", "oracle-discrete"):
        assert by_condition[condition]["summary"]["expert_steps"] == 75
    assert by_condition["oracle-discrete"]["versions"]["stable-baselines3"]
    board = json.loads((tiny_sweep / "leaderboard.json").read_text())
    validate(board, "leaderboard")
    entries = {e["condition"]: e for e in board["entries"]}
    assert entries["sac"]["expert_steps"] == 0
    assert entries["oracle-discrete"]["expert_steps"] == 75
    assert entries["sac"]["improvement_pct"] is None
    assert entries["oracle-discrete"]["improvement_pct"] is not None


def test_second_identical_run_does_no_work(tiny_sweep, capsys):
    before = {p: p.stat().st_mtime_ns for p in (tiny_sweep / "runs").glob("*.json")}
    assert main([*TINY_PENDULUM, "--out", str(tiny_sweep)]) == 0
    after = {p: p.stat().st_mtime_ns for p in (tiny_sweep / "runs").glob("*.json")}
    assert before == after


def test_same_command_twice_gives_identical_returns(tiny_sweep, tmp_path):
    assert main([*TINY_PENDULUM, "--out", str(tmp_path)]) == 0
    assert episode_returns(tmp_path) == episode_returns(tiny_sweep)


def test_resume_redoes_only_broken_runs(tiny_sweep, tmp_path):
    out = tmp_path / "resumed"
    (out / "runs").mkdir(parents=True)
    files = sorted((tiny_sweep / "runs").glob("*.json"))
    for path in files[:2]:
        (out / "runs" / path.name).write_bytes(path.read_bytes())
    (out / "runs" / files[2].name).write_text(files[2].read_text()[:100])  # truncated
    partial = out / "runs" / (files[2].name + ".x.partial")
    partial.write_text("{")
    kept = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.json")}
    assert main([*TINY_PENDULUM, "--out", str(out)]) == 0
    assert not partial.exists()
    assert (out / "runs" / files[0].name).stat().st_mtime_ns == kept[files[0].name]
    assert episode_returns(out) == episode_returns(tiny_sweep)


BAD_INPUT = [
    ["run", "--scenario", "no_such_place"],
    ["run", "--scenario", "pendulum", "--conditions", "sac,nonsense"],
    ["run", "--scenario", "pendulum", "--steps", "0"],
    ["run", "--scenario", "pendulum", "--seeds", "-2"],
    ["run", "--scenario", "pendulum", "--steps", "ten"],
    ["run", "--scenario", "pendulum", "--obs", "camera"],
    ["run", "--scenario", "pendulum", "--preset", "huge"],
    ["leaderboard", "/no/such/folder"],
]


@pytest.mark.parametrize("argv", BAD_INPUT, ids=lambda a: " ".join(a[1:3]) + " " + a[-1])
def test_bad_input_is_one_line_exit_2_nothing_written(argv, tmp_path, capsys):
    out = tmp_path / "out"
    extra = ["--out", str(out)] if argv[0] == "run" else []
    with pytest.raises(SystemExit) as exit_info:
        raise SystemExit(main(argv + extra))
    assert exit_info.value.code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and err.startswith("hfbench: error:")
    assert "Traceback" not in err
    assert not out.exists()


def test_output_folder_that_is_a_file(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    code = main(["run", "--scenario", "pendulum", "--steps", "10", "--out", str(blocker / "x")])
    assert code == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "cannot write" in err


def test_list_json_names_scenarios_conditions_presets(capsys):
    assert main(["list", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    names = [s["name"] for s in data["scenarios"]]
    assert "pendulum" in names
    assert {"quick", "paper"} <= set(data["presets"])
    pendulum = next(s for s in data["scenarios"] if s["name"] == "pendulum")
    assert pendulum["conditions"] == ["sac", "oracle-continuous", "oracle-discrete"]


@pytest.mark.parametrize("fmt", ["table", "json", "markdown", "csv"])
def test_leaderboard_formats(tiny_sweep, capsys, fmt):
    assert main(["leaderboard", str(tiny_sweep), "--format", fmt]) == 0
    out = capsys.readouterr().out
    assert "oracle-discrete" in out
    if fmt == "json":
        validate(json.loads(out), "leaderboard")


def test_tensorboard_logs_are_written(tmp_path):
    argv = [*TINY_PENDULUM, "--conditions", "oracle-discrete", "--steps", "200"]
    logs = tmp_path / "tb"
    assert main([*argv, "--out", str(tmp_path / "out"), "--tensorboard", str(logs)]) == 0
    event_files = list(logs.rglob("events.out.tfevents.*"))
    assert len(event_files) == 1 and event_files[0].stat().st_size > 0
