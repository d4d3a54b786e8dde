"""Episode budgets (``--episodes``) and the encoder's identity in the run config."""

import json

import pytest

from hfbench.analysis.plots import _step_horizon, load_sweep
from hfbench.cli.entry import main
from hfbench.protocol.config import RunConfig
from hfbench.report.markdown import regenerate_command as runs_command


def _runs(folder):
    return [json.loads(p.read_text()) for p in sorted((folder / "runs").glob("*.json"))]


def test_episode_budget_trains_exactly_that_many_episodes(tmp_path):
    # The untrained pendulum falls within ~10 steps, so 12 episodes take ~100-200 steps.
    args = ["run", "--scenario", "pendulum", "--conditions", "sac,oracle-discrete"]
    args += ["--seeds", "1", "--episodes", "12", "--feedback-steps", "50", "--eval-episodes", "0"]
    assert main([*args, "--workers", "2", "--quiet", "--out", str(tmp_path)]) == 0
    for run in _runs(tmp_path):
        assert run["config"]["episodes"] == 12
        assert run["summary"]["episodes"] == 12
        assert len(run["episodes"]["returns"]) == 12
        trained = run["summary"]["expert_steps"] + run["summary"]["policy_steps"]
        assert trained == sum(run["episodes"]["lengths"])  # stopped at the 12th episode's end
        assert trained < run["config"]["steps"]  # the step cap was not what stopped it
    # Its figures and leaderboard speak of episodes, and the step axis ends with the runs.
    runs, document = load_sweep(tmp_path)
    longest = max(sum(r.episodes.lengths) for r in runs)
    by_condition = {r.condition: [r] for r in runs}
    assert _step_horizon(by_condition) == longest < runs[0].config.steps
    assert {e["episodes"] for e in document["entries"]} == {12}
    assert "--episodes 12" in runs_command(runs, tmp_path)


def test_steps_and_episodes_are_exclusive(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["run", "--scenario", "pendulum", "--steps", "10", "--episodes", "2"])
    assert exit_info.value.code == 2
    assert "not allowed with argument" in capsys.readouterr().err


def test_paper_preset_uses_episode_budget_and_plain_encoder():
    from hfbench.cli.cmd_run import build_configs
    from hfbench.cli.entry import build_parser

    args = build_parser().parse_args(["run", "--scenario", "curvy_loop", "--conditions", "sac"])
    configs = build_configs(args)
    assert len(configs) == 10
    config = configs[0]
    assert config.episodes == 90 and config.obs == "latent" and config.encoder == "plain"
    assert len(config.encoder_sha256) == 64
    assert config.steps == 90 * 1500  # the cap: episodes x curvy_loop's step limit


def test_encoder_is_part_of_the_protocol():
    plain = RunConfig("curvy_loop", "sac", 0, 100, obs="latent", encoder="plain")
    readout = RunConfig("curvy_loop", "sac", 0, 100, obs="latent", encoder="readout")
    assert plain.protocol_id() != readout.protocol_id()
    same_name = RunConfig(
        "curvy_loop", "sac", 0, 100, obs="latent", encoder="plain", encoder_sha256="0" * 64
    )
    assert same_name.protocol_id() != plain.protocol_id()


def test_encoder_flag_is_checked(capsys):
    assert main(["run", "--scenario", "curvy_loop", "--obs", "truth", "--encoder", "plain"]) == 2
    assert "--encoder applies to the latent observation" in capsys.readouterr().err
