"""Per-step transition records and their Minari export, round-tripped through a real run."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hfbench.cli.entry import main
from hfbench.records.transitions import read_transitions

STEPS = 300
FEEDBACK = 200


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """One pendulum run (oracle-discrete, 1 seed) made with --record-transitions."""
    out = tmp_path_factory.mktemp("recorded")
    argv = ["run", "--scenario", "pendulum", "--conditions", "oracle-discrete",
            "--seeds", "1", "--steps", str(STEPS), "--feedback-steps", str(FEEDBACK),
            "--eval-episodes", "0", "--workers", "2", "--quiet", "--record-transitions",
            "--trainer", "sb3", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    return out


def _run(folder, condition):
    path = next((folder / "runs").glob(f"pendulum__{condition}__*.json"))
    return path, json.loads(path.read_text())


def test_every_step_is_kept_with_who_acted(recorded):
    path, run = _run(recorded, "oracle-discrete")
    assert run["transitions_file"] == f"transitions/{path.stem}.npz"
    data = read_transitions(recorded / run["transitions_file"], recorded)
    n = data["rewards"].size
    assert n == STEPS
    assert data["observations"].shape == (n + data["episode_lengths"].size, 4)
    assert int(data["episode_lengths"].sum()) == n
    # The run file's episodes are the finished ones; their lengths lead the recorded ones.
    lengths = run["episodes"]["lengths"]
    assert data["episode_lengths"][: len(lengths)].tolist() == lengths
    assert int(data["terminations"].sum() + data["truncations"].sum()) == len(lengths)
    # Per-episode returns are the rewards summed within each episode.
    ends = np.cumsum(data["episode_lengths"])[: len(lengths)]
    sums = [data["rewards"][e - n_ : e].sum() for e, n_ in zip(ends, lengths, strict=True)]
    np.testing.assert_allclose(sums, run["episodes"]["returns"], rtol=1e-6)
    # The expert acts on every second step of the window, never after it.
    acted = data["expert_acted"]
    assert int(acted.sum()) == run["summary"]["expert_steps"] > 0
    assert not acted[FEEDBACK:].any()
    # On the expert's steps the executed action is its encoded command (a bin centre);
    # the raw command is the LQR's own output, which the 50-bin quantiser moves a little.
    np.testing.assert_allclose(data["actions"][acted], data["expert_encoded"][acted], atol=1e-6)
    assert np.isfinite(data["expert_raw"][acted]).all()
    assert not np.array_equal(data["expert_raw"][acted], data["expert_encoded"][acted])
    assert np.isnan(data["expert_raw"][~acted]).all()


def test_plain_runs_keep_no_transitions(tiny_sweep):
    assert not (tiny_sweep / "transitions").exists()
    run = json.loads(next((tiny_sweep / "runs").glob("*.json")).read_text())
    assert "transitions_file" not in run


def test_minari_round_trip(recorded, tmp_path, monkeypatch, capsys):
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    assert main(["export", str(recorded), "--minari", "hfbench/test-v0"]) == 0
    assert "hfbench/test-v0:" in capsys.readouterr().out
    dataset = minari.load_dataset("hfbench/test-v0")
    _, run = _run(recorded, "oracle-discrete")
    data = read_transitions(recorded / run["transitions_file"], recorded)
    assert dataset.total_steps == STEPS
    episodes = list(dataset.iterate_episodes())
    acted = np.concatenate([e.infos["expert_acted"][1:] for e in episodes])
    assert int(acted.sum()) == run["summary"]["expert_steps"]
    # The first episode of the dataset is the run's first, step for step.
    first = episodes[0]
    assert (first.infos["run_index"] == 0).all()
    n = int(data["episode_lengths"][0])
    np.testing.assert_allclose(first.observations, data["observations"][: n + 1], rtol=1e-6)
    np.testing.assert_allclose(first.actions, data["actions"][:n], rtol=1e-6)
    np.testing.assert_array_equal(first.infos["expert_acted"][1:], data["expert_acted"][:n])
    assert not first.infos["expert_acted"][0]
    # Exporting twice under one id is refused with one line and exit 2.
    assert main(["export", str(recorded), "--minari", "hfbench/test-v0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "exists already" in err


def test_export_without_recordings_is_one_line_and_exit_2(tiny_sweep, tmp_path, monkeypatch,
                                                          capsys):  # fmt: skip
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    assert main(["export", str(tiny_sweep), "--minari", "hfbench/none-v0"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--record-transitions" in err
    assert main(["export", str(tiny_sweep), "--minari", "not a valid id"]) == 2


def test_batched_trainer_with_transitions_is_refused_in_one_line(tmp_path, capsys):
    # The batched trainer (the default) keeps no transitions: refused before any run starts.
    out = tmp_path / "refused"
    argv = ["run", "--scenario", "pendulum", "--conditions", "oracle-discrete", "--seeds", "1",
            "--steps", "300", "--quiet", "--record-transitions", "--out", str(out)]  # fmt: skip
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--trainer sb3" in err
    assert not (out / "runs").exists() or not any((out / "runs").iterdir())


def test_minari_recovers_the_env_and_ends_the_budget_cut_episode(recorded, tmp_path,
                                                                  monkeypatch):  # fmt: skip
    import minari

    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    assert main(["export", str(recorded), "--minari", "hfbench/pendulum-env-v0"]) == 0
    dataset = minari.load_dataset("hfbench/pendulum-env-v0")
    assert dataset.spec.env_spec is not None and dataset.spec.env_spec.id == "InvertedPendulum-v5"
    env = dataset.recover_environment()
    try:
        obs, _ = env.reset(seed=0)
        assert env.observation_space == dataset.observation_space and obs.shape == (4,)
        env.step(env.action_space.sample())
    finally:
        env.close()
    episodes = list(dataset.iterate_episodes())
    for episode in episodes:  # every episode ends, the budget's cut one as a truncation
        assert bool(episode.terminations[-1]) or bool(episode.truncations[-1])
        # Minari's layout: infos, like observations, have one row more than steps.
        assert len(episode.infos["expert_acted"]) == len(episode.observations)
        assert len(episode.infos["expert_acted"]) == len(episode.rewards) + 1
        assert set(episode.infos["condition"]) == {"oracle-discrete"}
    assert bool(episodes[-1].truncations[-1]) and not bool(episodes[-1].terminations[-1])


def test_minari_export_of_two_driving_conditions(tmp_path, monkeypatch):
    """Two conditions in one dataset: each episode says its condition; the env comes back
    with the runs' driving config (a plain dict in the env spec)."""
    import minari

    out = tmp_path / "driving"
    argv = ["run", "--scenario", "curvy_loop", "--obs", "truth", "--conditions",
            "sac,steer-discrete", "--seeds", "1", "--steps", "105", "--feedback-steps", "60",
            "--eval-episodes", "0", "--trainer", "sb3", "--record-transitions", "--quiet",
            "--no-save-policy", "--workers", "1", "--out", str(out)]  # fmt: skip
    assert main(argv) == 0
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "datasets"))
    assert main(["export", str(out), "--minari", "hfbench/curvy-two-v0"]) == 0
    dataset = minari.load_dataset("hfbench/curvy-two-v0")
    conditions = {e.infos["condition"][0] for e in dataset.iterate_episodes()}
    assert conditions == {"sac", "steer-discrete"}
    sac = dataset.filter_episodes(lambda e: e.infos["condition"][0] == "sac")
    assert 0 < sac.total_episodes < dataset.total_episodes
    env = dataset.recover_environment()
    try:
        assert env.unwrapped.config.obs == "truth" and env.spec.id == "hfbench/CurvyLoop-v2"
        obs, _ = env.reset(seed=1)
        assert dataset.observation_space.contains(obs)
    finally:
        env.close()
