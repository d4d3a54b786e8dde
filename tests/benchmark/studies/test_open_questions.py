"""The open-questions sweeps (``python -m hfbench.studies.open_questions``): arms, runs, summary."""

from __future__ import annotations

import json
from pathlib import Path

from hfbench.human.calibrate import load_channel_profile
from hfbench.protocol.conditions import HEAD_STEER_DISCRETE, STEER_DISCRETE, get_condition
from hfbench.studies import open_questions
from hfbench.studies.open_questions import (
    BASELINE_ARM,
    QUESTIONS,
    Arm,
    Question,
    Setting,
    every_arm,
)


def test_arms_with_equal_flags_share_a_folder_and_others_do_not() -> None:
    arms = every_arm(QUESTIONS)
    keys = {
        (a.condition, a.arguments, None if a.profile is None else repr(a.profile)) for a in arms
    }
    assert len(keys) == len(arms) == len({a.folder for a in arms})
    shared = [a for q in QUESTIONS for a in q.arms if a.folder == STEER_DISCRETE.name]
    assert {q.name for q in QUESTIONS for a in q.arms if a in shared} == {
        "bins",
        "share",
        "window",
        "combined",
        "quality",
    }
    for arm in arms:
        get_condition(arm.condition)  # every arm names a known condition


def test_quality_pairs_compare_the_two_encodings_of_one_human() -> None:
    quality = next(q for q in QUESTIONS if q.name == "quality")
    assert quality.comparisons
    for _, discrete, continuous in quality.comparisons:
        assert get_condition(discrete.condition).encoding == "discrete"
        assert get_condition(continuous.condition).encoding == "continuous"
        assert (
            get_condition(discrete.condition).channel == get_condition(continuous.condition).channel
        )
        assert discrete.profile == continuous.profile


def test_profiles_are_valid_channel_profiles(tmp_path: Path) -> None:
    for arm in every_arm(QUESTIONS):
        if arm.profile is None:
            continue
        path = tmp_path / f"{arm.folder}.toml"
        path.write_text(open_questions.profile_text(arm.profile))
        assert load_channel_profile(path) == (arm.profile[0], arm.profile[1])


def test_combined_question_trains_summarises_and_draws(tmp_path: Path, capsys) -> None:
    out, document_path, plots = tmp_path / "oq", tmp_path / "oq.json", tmp_path / "plots"
    argv = ["--only", "combined", "--steps", "150", "--seeds", "1", "--out", str(out)]
    argv += ["--json", str(document_path), "--plots", str(plots)]
    assert open_questions.main(argv) == 0
    document = json.loads(document_path.read_text())
    assert document["complete"] is False  # the other questions have not run
    arms = document["questions"]["combined"]["arms"]
    assert [a["label"] for a in arms] == ["head", "steer", "head + steer"]
    assert all(a["n"] == 1 and a["p_vs_sac"] is not None for a in arms)
    assert document["baseline"]["n"] == 1
    assert (plots / "open_question_combined.png").is_file()
    assert "head + steer" in capsys.readouterr().out
    assert (out / HEAD_STEER_DISCRETE.name).is_dir()


def test_a_quality_arm_runs_with_its_channel_profile(tmp_path: Path) -> None:
    arm = Arm("noisy", STEER_DISCRETE.name, profile=("steer", {"noise_std": 0.3}))
    question = Question("q", "?", "x", (arm,))
    assert open_questions.run_arms((question,), tmp_path, 150, 1) == 0
    (run,) = (tmp_path / arm.folder / "runs").glob("*.json")
    config = json.loads(run.read_text())["config"]
    assert dict(config["channel_params"]) == {"noise_std": 0.3}


def test_an_arm_summarises_only_its_protocols_runs() -> None:
    """The published sweep (truth, kinematic bicycle, bf16) is not read as the default
    protocol's (truth_scaled, friction car, fp32), and its own flags find all its seeds."""
    published = Path(__file__).resolve().parents[3] / "results" / "open-questions"
    assert open_questions.arm_records(published, BASELINE_ARM, 8000, 5) == []
    legacy = Setting("truth", "kinematic", "bf16")
    records = open_questions.arm_records(published, BASELINE_ARM, 8000, 5, legacy)
    assert [r.seed for r in records] == [0, 1, 2, 3, 4]
    command = open_questions.arm_command(BASELINE_ARM, published, 8000, 5)
    assert command[command.index("--obs") + 1] == "truth_scaled"
    assert command[command.index("--vehicle") + 1] == "dynamic"
    assert command[command.index("--precision") + 1] == "fp32"
