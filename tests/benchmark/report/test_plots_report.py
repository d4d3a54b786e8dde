"""Figures and report of a sweep folder: files that open, numbers and links that are there."""

from __future__ import annotations

import copy
import hashlib
import json
import re
import shlex
import shutil
from pathlib import Path

import numpy as np
import pytest
from matplotlib import image

from hfbench.analysis.curves import aggregate_by_steps, returns_by_episode, window_end_episode
from hfbench.analysis.plots import load_sweep, plot_title_question, plot_trajectories, title_rows
from hfbench.cli.cmd_run import build_configs
from hfbench.cli.entry import build_parser, main
from hfbench.protocol import conditions
from hfbench.records.run_record import RunRecord, load_records
from hfbench.report import markdown

RESULTS = Path(__file__).resolve().parents[3] / "results"
PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
PAPER_NUMBERS = ("37.9", "91.1", "10.3", "62.9", "43.6", "74.9")
IMAGE_LINK = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")
LINK = re.compile(r"\]\(([^)]+)\)")


@pytest.fixture
def sweep_copy(tiny_sweep, tmp_path) -> Path:
    """The tiny sweep's run files in a folder of its own (plots and report go there)."""
    folder = tmp_path / "sweep"
    shutil.copytree(tiny_sweep / "runs", folder / "runs")
    return folder


def assert_valid_png(path: Path) -> None:
    assert path.read_bytes()[:8] == PNG_SIGNATURE
    height, width, channels = image.imread(path).shape
    assert height >= 300 and width >= 300 and channels in (3, 4)


def assert_valid_svg(path: Path) -> None:
    text = path.read_text()
    assert text.startswith("<?xml") and "<svg" in text and text.rstrip().endswith("</svg>")


def test_returns_by_episode_keeps_the_common_prefix():
    episode, matrix = returns_by_episode([[1.0, 2.0, 3.0, 4.0], [3.0, 6.0, 9.0]])
    np.testing.assert_array_equal(episode, [1, 2, 3])
    np.testing.assert_array_equal(matrix, [[1.0, 2.0, 3.0], [3.0, 6.0, 9.0]])


def test_returns_by_episode_of_one_seed_is_one_row():
    episode, matrix = returns_by_episode([[5.0, 7.0]])
    np.testing.assert_array_equal(episode, [1, 2])
    np.testing.assert_array_equal(matrix, [[5.0, 7.0]])
    with pytest.raises(ValueError, match="at least one seed"):
        returns_by_episode([])


def test_aggregate_by_steps_uses_the_latest_finished_episode():
    grid = np.array([0, 10, 20, 30])
    mean, std = aggregate_by_steps([[10, 30], [20]], [[1.0, 3.0], [5.0]], grid)
    # Seed 0: nan, 1, 1, 3; seed 1: nan, nan, 5, 5 -> only steps where both have finished one.
    np.testing.assert_allclose(mean, [np.nan, np.nan, 3.0, 4.0])
    np.testing.assert_allclose(std, [np.nan, np.nan, np.sqrt(8.0), np.sqrt(2.0)])


def test_window_end_episode_counts_episodes_started_in_the_window():
    assert window_end_episode([0, 100, 250, 400], feedback_steps=300) == 3
    assert window_end_episode([0, 100], feedback_steps=0) is None


def test_plot_writes_png_and_svg(sweep_copy, tmp_path, capsys):
    out = tmp_path / "figures"
    assert main(["plot", str(sweep_copy), "--out", str(out)]) == 0
    printed = capsys.readouterr().out.split()
    names = sorted(p.name for p in out.iterdir())
    assert names == [
        "curves_pendulum.png",
        "curves_pendulum.svg",
        "improvement_pendulum.png",
        "improvement_pendulum.svg",
        "title_question.png",
        "title_question.svg",
    ]  # no trajectories for the pendulum
    assert sorted(Path(p).name for p in printed) == names
    for name in names:
        path = out / name
        assert path.stat().st_size > 1000
        (assert_valid_png if name.endswith(".png") else assert_valid_svg)(path)


def test_plot_defaults_to_dir_plots(sweep_copy):
    assert main(["plot", str(sweep_copy)]) == 0
    assert (sweep_copy / "plots" / "curves_pendulum.png").is_file()


def test_report_has_paper_numbers_conditions_command_and_live_links(sweep_copy):
    assert main(["report", str(sweep_copy)]) == 0
    text = (sweep_copy / "report.md").read_text()
    for number in PAPER_NUMBERS:
        assert number in text
    for condition in ("sac", "oracle-continuous", "oracle-discrete"):
        assert f"| {condition} |" in text
    assert "pendulum (ideal controller)" in text
    assert "includes the expert's actions" in text
    command = (
        "hfbench run --scenario pendulum --conditions sac,oracle-continuous,oracle-discrete "
        "--seeds 1 --steps 200 --feedback-steps 150 --period 2 --bins 50 --obs truth "
        f"--eval-episodes 1 --trainer sb3 --out {sweep_copy}"
    )
    assert command in text
    images = IMAGE_LINK.findall(text)
    assert len(images) == 3  # the title question's, the curves, the improvement
    for link in LINK.findall(text):
        assert not Path(link).is_absolute()
        assert (sweep_copy / link).is_file(), link
    for name in ("stable-baselines3 ", "torch ", "CPU: "):
        assert name in text


def test_regeneration_command_reproduces_the_run_ids(sweep_copy):
    assert main(["report", str(sweep_copy)]) == 0
    text = (sweep_copy / "report.md").read_text()
    line = next(x for x in text.splitlines() if x.startswith("hfbench run "))
    args = build_parser().parse_args(shlex.split(line)[1:])
    assert {c.run_id() for c in build_configs(args)} == {
        r.run_id for r in load_records([sweep_copy])
    }


@pytest.mark.parametrize("command", ["plot", "report"])
def test_missing_or_empty_folder_is_one_line_and_exit_2(command, tmp_path, capsys):
    assert main([command, "/nonexistent"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("hfbench: error: no such folder")
    assert main([command, str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no run files" in err


def _driving_run(template: dict, condition: str, seed: int) -> dict:
    """A run document of a driving scenario made from a pendulum run (no SUMO needed)."""
    run = copy.deepcopy(template)
    n = 6 + seed
    circle = [[round(50 * np.cos(t), 2), round(50 * np.sin(t), 2)] for t in np.linspace(0, 3, 20)]
    run.update(scenario="curvy_loop", condition=condition, seed=seed)
    run["run_id"] = hashlib.sha256(f"{condition}{seed}".encode()).hexdigest()[:16]
    run["protocol_id"] = "d" * 16
    run["config"].update(scenario="curvy_loop", condition=condition, seed=seed)
    bonus = 0.0 if condition == "sac" else 50.0
    run["episodes"] = {
        "returns": [10.0 * i + bonus + seed for i in range(n)],
        "lengths": [40] * n,
        "start_steps": [40 * i for i in range(n)],
        "expert_steps": [0] * n,
        "successes": [False] * n,
        "trajectories": [[[x + i, y] for x, y in circle] for i in range(n)],
    }
    run["summary"]["train_mean_return"] = float(np.mean(run["episodes"]["returns"]))
    return run


def test_driving_folder_gets_trajectories_and_steer_head_columns(sweep_copy, tmp_path):
    template = json.loads(next((sweep_copy / "runs").glob("pendulum__sac__*.json")).read_text())
    folder = tmp_path / "driving"
    (folder / "runs").mkdir(parents=True)
    for condition in ("sac", "steer-discrete", "head-continuous"):
        for seed in (0, 1):
            run = _driving_run(template, condition, seed)
            path = folder / "runs" / f"curvy_loop__{condition}__seed{seed}.json"
            path.write_text(json.dumps(run))
    assert main(["report", str(folder)]) == 0
    text = (folder / "report.md").read_text()
    assert "curvy_loop: steer" in text and "curvy_loop: head" in text
    assert "not run" in text  # steer-continuous and head-discrete are absent
    links = IMAGE_LINK.findall(text)
    trajectories = [link for link in links if "trajectories_" in link]
    assert len(trajectories) == 3
    assert "plots/aggregate_driving.png" in links and "plots/profiles_driving.png" in links
    for link in links:
        assert_valid_png(folder / link)
    assert "## Across driving scenarios (rliable)" in text
    # steer-discrete beats sac on every seed: its normalised IQM is above sac's.
    summary = json.loads(json.dumps(load_sweep(folder)[1]["aggregates"]))
    iqm = {a["condition"]: a["iqm"] for a in summary["conditions"]}
    assert iqm["steer-discrete"] > iqm["sac"]


def test_a_report_lists_its_figures_alike_whether_it_drew_them_or_found_them(sweep_copy, tmp_path):
    template = json.loads(next((sweep_copy / "runs").glob("pendulum__sac__*.json")).read_text())
    folder = tmp_path / "driving"
    (folder / "runs").mkdir(parents=True)
    for condition in ("sac", "head-continuous"):  # drawn sac first, head-continuous sorts first
        path = folder / "runs" / f"curvy_loop__{condition}__seed0.json"
        path.write_text(json.dumps(_driving_run(template, condition, 0)))
    assert main(["report", str(folder)]) == 0  # no plots yet: it draws them
    drawn = (folder / "report.md").read_text()
    assert main(["report", str(folder)]) == 0  # plots newer than the runs: it keeps them
    assert (folder / "report.md").read_text() == drawn


def test_trajectories_take_a_road_and_skip_the_pendulum(sweep_copy, tmp_path):
    template = json.loads(next((sweep_copy / "runs").glob("pendulum__sac__*.json")).read_text())
    assert plot_trajectories(RunRecord.from_dict(template), tmp_path, "pendulum") == []
    road = np.c_[np.linspace(0, 60, 30), np.zeros(30)]
    driving = RunRecord.from_dict(_driving_run(template, "steer-discrete", 0))
    paths = plot_trajectories(driving, tmp_path, "road", [1, 3], road)
    assert [p.name for p in paths] == ["road.png", "road.svg"]
    assert_valid_png(paths[0])


def test_discrete_is_set_against_continuous_per_channel_where_both_ran(sweep_copy, tmp_path):
    template = json.loads(next((sweep_copy / "runs").glob("pendulum__sac__*.json")).read_text())
    folder = tmp_path / "driving"
    (folder / "runs").mkdir(parents=True)
    for condition in ("sac", "steer-discrete", "steer-continuous", "head-discrete"):
        for seed in range(4):
            run = _driving_run(template, condition, seed)
            if condition == "steer-discrete":  # 30 above steer-continuous on every seed
                run["episodes"]["returns"] = [r + 30.0 for r in run["episodes"]["returns"]]
                run["summary"]["train_mean_return"] += 30.0
            path = folder / "runs" / f"curvy_loop__{condition}__seed{seed}.json"
            path.write_text(json.dumps(run))
    (steer,) = load_sweep(folder)[1]["encodings"]  # head ran with one encoding only
    assert (steer["channel"], steer["n_discrete"], steer["n_continuous"]) == ("steer", 4, 4)
    assert steer["discrete_mean"] - steer["continuous_mean"] == pytest.approx(30.0)
    assert steer["difference_pct"] > 0 and steer["mann_whitney_p"] < 0.05
    assert steer["prob_discrete_higher"] == 1.0
    assert main(["report", str(folder)]) == 0
    text = (folder / "report.md").read_text()
    section = text.split("## Discrete against continuous")[1].split("##")[0]
    assert "| curvy_loop | steer | 4 / 4 |" in section and "| head |" not in section
    against = text.split("### Against the paper")[1].split("##")[0]
    assert "| curvy_loop | steer |" in against and "| reproduced, significant |" in against
    # Each feedback condition's gain against the paper's 37.9 / 91.1 / 62.9 %.
    assert against.count("| curvy_loop | steer-") == 2 and "| 62.9 % |" in against
    answer = text.split("## The title question")[1].split("\n## ")[0]
    (row,) = [line for line in answer.splitlines() if line.startswith("| curvy_loop |")]
    assert "| steer | 4 / 4 |" in row and "| +38.6 % |" in row  # the paper's 1.911 / 1.379
    assert row.endswith("| discrete trains better (shown) |")
    assert "![title_question](plots/title_question.png)" in answer


def test_the_title_answer_adjusts_within_a_scenario_and_says_what_was_not_shown():
    def comparison(channel: str, p: float, difference: float) -> dict:
        return {
            "scenario": "pendulum" if channel == "oracle" else "curvy_loop",
            "protocol_id": "p",
            "channel": channel,
            "n_discrete": 10,
            "n_continuous": 10,
            "difference_pct": difference,
            "difference_ci_low": difference - 5.0,
            "difference_ci_high": difference + 5.0,
            "welch_p": p,
            "mde_pct": 12.5,
        }

    document = {
        "entries": [],
        "encodings": [
            comparison("steer", 0.03, -20.0),  # Holm over the two: 2 x 0.03, not shown
            comparison("head", 0.5, 20.0),  # 0.5: not shown either
            comparison("oracle", 0.03, 21.0),  # a family of its own: shown
        ],
    }
    rows = markdown.title_answer(document).splitlines()[2:]
    assert rows[0].endswith(
        "| 0.060 | 12.5 % | +38.6 % | above it | not shown (80 % power only from ±12.5 %) |"
    )
    assert "| 0.500 | 0.500 |" in rows[1] and "not shown" in rows[1]
    assert "| 0.030 |" in rows[2] and "| +21.8 % | inside it |" in rows[2]
    assert rows[2].endswith("| discrete trains better (shown) |")
    assert conditions.paper_encoding_gap("driving", "head") == pytest.approx(47.688, abs=1e-3)
    # The figure draws the same answer: the pendulum's shown in red, the Holm-adjusted not.
    figure_rows = title_rows(document)
    assert [r.shown for r in figure_rows] == [False, False, True]
    assert figure_rows[0].label == "curvy_loop: steer (10/10)"
    assert figure_rows[0].paper == pytest.approx(38.6, abs=0.05)
    assert (figure_rows[2].difference, figure_rows[2].low, figure_rows[2].mde) == (21.0, 16.0, 12.5)


def test_the_title_question_figure_is_drawn_and_shown_beside_its_table(tmp_path):
    document = json.loads((RESULTS / "leaderboard.json").read_text())
    paths = plot_title_question(document, tmp_path, "title_question")
    assert [p.name for p in paths] == ["title_question.png", "title_question.svg"]
    assert_valid_png(paths[0])
    assert plot_title_question({**document, "encodings": []}, tmp_path / "none", "t") == []


def test_a_scenario_with_several_protocols_is_labelled_by_its_observation_where_that_differs():
    from hfbench.report.markdown import _labels

    groups = {
        ("curvy_loop", "a" * 16): {"sac": {"obs": "truth"}},
        ("curvy_loop", "b" * 16): {"sac": {"obs": "latent"}},
        ("hairpin", "c" * 16): {"sac": {"obs": "latent"}},
        ("s_bends", "d" * 16): {"sac": {"obs": "latent"}},
        ("s_bends", "e" * 16): {"sac": {"obs": "latent"}},
    }
    assert list(_labels(groups).values()) == [
        "curvy_loop truth",
        "curvy_loop latent",
        "hairpin",
        "s_bends (dddddddd)",
        "s_bends (eeeeeeee)",
    ]


def test_figure_names_tell_a_scenarios_protocols_apart_by_observation_where_that_differs():
    from hfbench.analysis.plots import _stem
    from hfbench.analysis.protocol_labels import protocol_tags, settings_from_entries

    entries = [
        {"scenario": s, "protocol_id": p * 16, "condition": "sac", "obs": obs}
        for s, p, obs in [
            ("curvy_loop", "a", "truth"),
            ("curvy_loop", "b", "latent"),
            ("hairpin", "c", "latent"),
            ("s_bends", "d", "latent"),
            ("s_bends", "e", "latent"),
        ]
    ]
    entries.append(dict(entries[3]))  # another entry of the same protocol
    tags = protocol_tags(settings_from_entries(entries))
    stems = {key: _stem("curves", key[0], tag) for key, tag in tags.items()}
    assert list(stems.values()) == [
        "curves_curvy_loop_truth",
        "curves_curvy_loop_latent",
        "curves_hairpin",
        "curves_s_bends_dddddddd",
        "curves_s_bends_eeeeeeee",
    ]


def test_table_2_heads_each_pendulum_protocol_with_its_settings():
    def entry(protocol: str, condition: str, precision: str, level: str | None) -> dict:
        stats = {"improvement_ci_low": 1.0, "improvement_ci_high": 3.0}
        return {
            "scenario": "pendulum",
            "protocol_id": protocol,
            "condition": condition,
            "obs": "truth",
            "precision": precision,
            "human_level": level,
            "improvement_pct": 2.0,
            "train_return": stats,
        }

    one = {"entries": [entry("a" * 16, "oracle-discrete", "fp32", "expert")]}
    assert "| feedback | pendulum (ideal controller) | paper (pendulum) |" in markdown.table_2(one)
    two = {
        "entries": [
            entry("a" * 16, "oracle-discrete", "bf16", "expert"),
            entry("b" * 16, "oracle-discrete", "fp32", "expert"),
            entry("c" * 16, "oracle-discrete", "fp32", "typical"),
        ]
    }
    head = markdown.table_2(two).splitlines()[0]
    assert head == (
        "| feedback | pendulum bf16, expert | paper (pendulum) | pendulum fp32, expert "
        "| paper (pendulum) | pendulum fp32, typical | paper (pendulum) |"
    )
