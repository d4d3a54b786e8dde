"""The batched trainer: FeedbackSAC's feedback semantics per run, determinism, a run that
fails alone, resume after kill -9 with identical run files, SB3-loadable policies."""

import errno
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch
from stable_baselines3 import SAC

from hfbench.oracles.controllers.pendulum_lqr import PendulumLQR
from hfbench.oracles.human_model.quantizer import Quantizer
from hfbench.protocol.config import RunConfig, SACConfig
from hfbench.records.run_files import load_run
from hfbench.scenarios.envs.pendulum import make_pendulum_env
from hfbench.sweep.batched_units import sb3_model
from hfbench.sweep.orchestrator import run_sweep
from hfbench.sweep.work_units import SweepOptions
from hfbench.training.batched.trainer import BatchTrainer

SMALL = SACConfig(learning_starts=50, batch_size=32, net_arch=(32, 32))
TIMING_FIELDS = ("wall_seconds", "steps_per_second")


def small_runs(conditions=("sac", "oracle-discrete"), seeds=(0, 1), steps=300, window=200):
    return [
        RunConfig(
            scenario="pendulum",
            condition=c,
            seed=s,
            steps=steps,
            feedback_steps=window,
            eval_episodes=1,
            sac=SMALL,
            trainer="batched",
            precision="fp32",
        )
        for c in conditions
        for s in seeds
    ]


def comparable(folder: Path) -> dict[str, dict]:
    """Every run file of a sweep folder without its wall-clock fields."""
    documents = {}
    for path in sorted((folder / "runs").glob("*.json")):
        document = json.loads(path.read_text())
        for name in TIMING_FIELDS:
            document.pop(name)
        documents[path.name] = document
    return documents


def test_buffer_holds_the_expert_actions_and_counters_add_up():
    configs = small_runs(("oracle-discrete", "oracle-continuous", "sac"), seeds=(3,))
    trainer = BatchTrainer(configs)
    trainer.train()
    oracle = PendulumLQR(make_pendulum_env())
    quantizer = Quantizer(-3.0, 3.0, configs[0].bins)
    agents = trainer.agents
    for i, run in enumerate(trainer.runs):
        window = run.config.feedback_steps
        expected_expert = 0 if run.config.condition == "sac" else window // run.config.period
        assert run.expert_steps == expected_expert
        assert run.policy_steps == run.config.steps - expected_expert
        assert sum(run.log.lengths) <= run.config.steps
        if run.config.condition == "sac":
            continue
        for t in range(0, window, run.config.period):
            expected = oracle.act_on_state(agents.replay_buffer.observations[i, t].numpy())
            if run.config.condition == "oracle-discrete":
                expected = quantizer(expected)
            stored = agents.unscale_action(agents.replay_buffer.actions[i, t]).numpy()
            assert stored == pytest.approx(expected, abs=1e-5)
        # The policy's steps of the window are not the expert's.
        odd = agents.unscale_action(agents.replay_buffer.actions[i, 1:window:2]).numpy()[:, 0]
        if run.config.condition == "oracle-discrete":
            assert not np.isin(odd, quantizer.centres.astype(np.float32)).all()
    trainer.close()


def test_same_seeds_give_identical_run_files(tmp_path):
    configs = small_runs(steps=200, window=100)
    for name in ("a", "b"):
        run_sweep(configs, tmp_path / name, SweepOptions(save_policy=False))
    first, second = comparable(tmp_path / "a"), comparable(tmp_path / "b")
    assert len(first) == 4 and first == second
    returns = {name: d["episodes"]["returns"] for name, d in first.items()}
    assert len({json.dumps(r) for r in returns.values()}) == 4, "seeds and conditions differ"


def test_a_non_finite_policy_stops_only_its_run(tmp_path):
    configs = small_runs(steps=120, window=100)
    trainer = BatchTrainer(configs)
    with np.errstate(all="ignore"):
        trainer.agents.actor_b[-1].data[1] = float("nan")  # agent 1's actor head
    trainer.train()
    assert trainer.runs[1].error is not None
    assert all(r.error is None for i, r in enumerate(trainer.runs) if i != 1)
    assert "not finite" in trainer.runs[1].error
    trainer.close()


def _sweep_script(out: Path, checkpoint_every: int) -> str:
    return (
        "from pathlib import Path\n"
        "from tests.benchmark.training.test_batched_trainer import small_runs\n"
        "from hfbench.sweep.orchestrator import run_sweep\n"
        "from hfbench.sweep.work_units import SweepOptions\n"
        f"run_sweep(small_runs(steps=300, window=200), Path({str(out)!r}),\n"
        f"    SweepOptions(workers=1, checkpoint_every={checkpoint_every}, save_policy=False))\n"
    )


def test_kill_9_then_rerun_resumes_from_the_checkpoint_with_identical_files(tmp_path, monkeypatch):
    killed, reference = tmp_path / "killed", tmp_path / "reference"
    script = _sweep_script(killed, 100)
    process = subprocess.Popen(
        [sys.executable, "-c", script], start_new_session=True, cwd=Path(__file__).parents[3]
    )
    deadline = time.monotonic() + 300
    checkpoints = killed / "checkpoints"
    while time.monotonic() < deadline and not list(checkpoints.glob("*.pt")):
        time.sleep(0.05)
    os.killpg(process.pid, signal.SIGKILL)
    process.wait()
    assert list(checkpoints.glob("*.pt")), "no checkpoint before the kill"
    assert not list((killed / "runs").glob("*.json")), "the batch must be killed part-way"

    loaded = []
    original = BatchTrainer.load_checkpoint
    monkeypatch.setattr(
        BatchTrainer,
        "load_checkpoint",
        lambda self, path: (loaded.append(path), original(self, path)),
    )
    configs = small_runs(steps=300, window=200)
    # One batch in this process: its checkpoint is the killed sweep's, and the patch sees it.
    options = SweepOptions(workers=1, checkpoint_every=100, save_policy=False)
    result = run_sweep(configs, killed, options)
    assert len(loaded) == 1 and len(result.completed) == 4
    assert not list(checkpoints.glob("*.pt")), "a finished batch leaves no checkpoint"
    monkeypatch.setattr(BatchTrainer, "load_checkpoint", original)
    run_sweep(
        configs, reference, SweepOptions(workers=1, checkpoint_every=10_000, save_policy=False)
    )
    assert comparable(killed) == comparable(reference)


def test_saved_policy_loads_in_sb3_and_runs_an_episode(tmp_path):
    configs = small_runs(("oracle-discrete",), seeds=(0,), steps=120, window=100)
    result = run_sweep(configs, tmp_path)
    (path,) = result.completed
    record = load_run(path)
    assert record is not None and record["config"]["trainer"] == "batched"
    policy = tmp_path / record["policy_file"]
    assert policy.name == path.name.removesuffix(".json") + ".zip"

    model = SAC.load(policy)
    assert model.num_timesteps == 120  # the run's env steps, as an SB3-trained zip says
    env = make_pendulum_env()
    obs, _ = env.reset(seed=0)
    done, total = False, 0.0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, _ = env.step(action)
        total, done = total + reward, terminated or truncated
    assert total >= 1
    # The policy is the trained agent's: its deterministic evaluation return is the record's.
    eval_env = make_pendulum_env()
    eval_env.reset(seed=configs[0].seed + 1_000_003)
    obs, _ = eval_env.reset()
    done, total = False, 0.0
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, _ = eval_env.step(action)
        total, done = total + reward, terminated or truncated
    assert total == pytest.approx(record["eval_returns"][0])


def episode_runs() -> list[RunConfig]:
    """Runs with an episode budget that end at different steps (the expert's runs balance
    longer, so their 25 episodes take more steps)."""
    return [
        RunConfig(
            scenario="pendulum",
            condition=c,
            seed=s,
            steps=2000,
            episodes=25,
            feedback_steps=150,
            eval_episodes=0,
            sac=SMALL,
            trainer="batched",
            precision="fp32",
        )
        for c in ("sac", "oracle-discrete")
        for s in (0, 1)
    ]


def _outcome(trainer: BatchTrainer) -> list:
    return [(r.done_at, r.log.returns, r.expert_steps, r.final[0]) for r in trainer.runs]


def _same(a: list, b: list, atol: float = 0.0) -> bool:
    """Same stops, returns and expert steps; final weights equal within ``atol``."""
    return all(
        x[:3] == y[:3] and all(np.allclose(x[3][k], y[3][k], rtol=0, atol=atol) for k in x[3])
        for x, y in zip(a, b, strict=True)
    )


def test_runs_that_end_leave_the_batch_and_the_others_learn_on_unchanged(monkeypatch):
    shrinking = BatchTrainer(episode_runs())
    sizes = []
    original = shrinking.agents.update
    monkeypatch.setattr(
        shrinking.agents, "update", lambda: (sizes.append(shrinking.agents.n), original())[1]
    )
    shrinking.train()
    stops = sorted(r.done_at for r in shrinking.runs)
    assert len(set(stops)) > 1, "the runs must end at different steps for this test"
    assert sizes[0] == 4 and sizes[-1] == 1 and sum(sizes) < 4 * len(sizes)
    assert shrinking.live == []
    shrinking.live = [0, 2, 3]
    assert [shrinking.agent_of(r) for r in (0, 2, 3)] == [0, 1, 2]
    keeping = BatchTrainer(episode_runs())
    monkeypatch.setattr(keeping, "_drop_stopped", lambda: None)  # every agent to the end
    keeping.train()
    # Fused Adam's vector loops split a smaller tensor differently: the last bits may differ
    # (measured: at most 6e-8), a wrong agent or moment would differ by 1e-2 and more.
    assert _same(_outcome(shrinking), _outcome(keeping), atol=1e-6)
    shrinking.close()
    keeping.close()


def test_a_resume_after_a_run_ended_restores_the_smaller_batch(tmp_path):
    reference = BatchTrainer(episode_runs())
    reference.train()
    stops = sorted(r.done_at for r in reference.runs)
    checkpoint = tmp_path / "batch.pt"
    interrupted = BatchTrainer(episode_runs())
    while interrupted.step < (stops[0] + stops[-1]) // 2:
        interrupted.train_step()
    assert 0 < len(interrupted.live) < 4, "the checkpoint must fall between the runs' ends"
    interrupted.save_checkpoint(checkpoint)
    interrupted.close()
    resumed = BatchTrainer(episode_runs())
    resumed.train(checkpoint=checkpoint)
    assert resumed.live == [] and _same(_outcome(resumed), _outcome(reference))
    reference.close()
    resumed.close()


@pytest.mark.parametrize(("seconds", "expected"), [(1e9, [120]), (0.0, list(range(1, 121)))])
def test_without_a_step_interval_a_batch_checkpoints_by_training_time(
    tmp_path, monkeypatch, seconds, expected
):
    import hfbench.training.batched.trainer as bt

    monkeypatch.setattr(bt, "CHECKPOINT_SECONDS", seconds)
    trainer = BatchTrainer(small_runs(steps=120, window=100))
    saves = []
    monkeypatch.setattr(trainer, "save_checkpoint", lambda path: saves.append(trainer.step))
    trainer.train(checkpoint=tmp_path / "batch.pt")
    assert saves == expected  # at 0 s after every step; at 1e9 s only when training ends
    trainer.close()


def test_a_batch_that_finished_training_resumes_straight_to_its_evaluation(tmp_path, monkeypatch):
    checkpoint = tmp_path / "batch.pt"
    first = BatchTrainer(small_runs(steps=150))
    first.train(checkpoint=checkpoint, checkpoint_every=100)  # then stopped before its eval
    resumed = BatchTrainer(small_runs(steps=150))
    monkeypatch.setattr(resumed, "train_step", lambda: pytest.fail("trained again"))
    resumed.train(checkpoint=checkpoint, checkpoint_every=100)
    assert resumed.step == 150
    for i, (a, b) in enumerate(zip(first.runs, resumed.runs, strict=True)):
        assert (a.log.returns, a.expert_steps, a.train_seconds) == (
            b.log.returns,
            b.expert_steps,
            b.train_seconds,
        )
        weights, again = sb3_model(first, i).policy.state_dict(), sb3_model(resumed, i)
        assert all(torch.equal(w, again.policy.state_dict()[k]) for k, w in weights.items())
    first.close()
    resumed.close()


def test_a_final_checkpoint_that_cannot_be_written_is_a_warning(tmp_path, monkeypatch, capsys):
    checkpoint = tmp_path / "batch.pt"
    trainer = BatchTrainer(small_runs(steps=150))
    original = trainer.save_checkpoint

    def disk_full_at_the_end(path):
        if trainer.step == 150:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        original(path)

    monkeypatch.setattr(trainer, "save_checkpoint", disk_full_at_the_end)
    trainer.train(checkpoint=checkpoint, checkpoint_every=100)
    assert trainer.step == 150 and all(r.error is None for r in trainer.runs)
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hfbench: warning: the final checkpoint")
    assert "No space left on device" in err[0] and "from step 100" in err[0]
    assert torch.load(checkpoint, weights_only=False)["step"] == 100  # the last whole one
    trainer.close()
