"""Traffic runs in the batched trainer: each run's SUMO world beyond the first in a process of
its own. A run alone equals the same run in a batch of two, a resumed traffic batch equals an
uninterrupted one, the default command trains highway_traffic, and a Ctrl-C of it leaves no
SUMO process behind."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

from hfbench.cli.entry import main
from hfbench.protocol.config import RunConfig, SACConfig
from hfbench.scenarios.sumo.traffic import TrafficSim
from hfbench.scenarios.sumo.traffic_process import TrafficProcess
from hfbench.training.batched.trainer import BatchTrainer
from tests.scenarios.sumo.test_traffic_process import gone_within

SMALL = SACConfig(learning_starts=50, batch_size=32, net_arch=(32, 32))
REPO = Path(__file__).parents[3]
SERVE = "traffic_process import serve"  # in the command line of every SUMO child


def traffic_run(condition: str, seed: int, steps: int = 150) -> RunConfig:
    return RunConfig(
        scenario="highway_traffic",
        condition=condition,
        seed=seed,
        steps=steps,
        feedback_steps=100,
        eval_episodes=1,
        obs="truth",
        sac=SMALL,
        trainer="batched",
        precision="fp32",
    )


def outcome(trainer: BatchTrainer, index: int) -> tuple:
    """What a run leaves: its episodes, expert counters and every executed action."""
    run = trainer.runs[index]
    log = run.log
    return (
        log.returns,
        log.lengths,
        log.trajectories,
        run.expert_steps,
        run.episode_return,
        trainer.executed[index].tobytes(),
    )


def test_a_traffic_run_alone_equals_it_in_a_batch_of_two():
    run = traffic_run("steer-discrete", 3)
    alone = BatchTrainer([run])
    alone.train()
    assert isinstance(alone.runs[0].env.unwrapped.traffic, TrafficSim)
    expected = outcome(alone, 0)
    alone.close()
    pair = BatchTrainer([traffic_run("sac", 1), run])  # ours second: its world in a child
    assert isinstance(pair.runs[1].env.unwrapped.traffic, TrafficProcess)
    pair.train()
    assert outcome(pair, 1) == expected
    assert pair.runs[1].expert_steps == 50 and len(pair.runs[1].log.returns) >= 1
    pair.close()


def test_a_resumed_traffic_batch_equals_an_uninterrupted_one(tmp_path):
    configs = [traffic_run("sac", 0), traffic_run("steer-continuous", 1)]
    reference = BatchTrainer(configs)
    reference.train()
    expected = [outcome(reference, i) for i in range(2)]
    reference.close()
    interrupted = BatchTrainer(configs)
    while interrupted.step < 90:  # inside the feedback window, after the first updates
        interrupted.train_step()
    checkpoint = tmp_path / "batch.pt"
    interrupted.save_checkpoint(checkpoint)
    interrupted.close()
    resumed = BatchTrainer(configs)
    resumed.train(checkpoint=checkpoint)  # replays 90 steps through both SUMO worlds
    assert [outcome(resumed, i) for i in range(2)] == expected
    resumed.close()


def test_the_default_trainer_trains_highway_traffic_and_prints_a_leaderboard(tmp_path, capsys):
    argv = ["run", "--scenario", "highway_traffic", "--obs", "truth"]
    argv += ["--conditions", "sac,steer-discrete", "--seeds", "1", "--steps", "120"]
    assert main([*argv, "--eval-episodes", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "leaderboard" in out and "steer-discrete" in out
    runs = [json.loads(p.read_text()) for p in (tmp_path / "runs").glob("*.json")]
    assert len(runs) == 2 and {r["config"]["trainer"] for r in runs} == {"batched"}
    assert all(len(r["eval_returns"]) == 1 for r in runs)


def sumo_children(parent: int) -> list[int]:
    """Process ids of the SUMO worlds whose parent is ``parent``."""
    found = []
    for entry in os.listdir("/proc"):
        if not entry.isdigit():
            continue
        try:
            with open(f"/proc/{entry}/cmdline", "rb") as f:
                command = f.read().decode(errors="replace")
            with open(f"/proc/{entry}/stat") as f:
                ppid = int(f.read().rsplit(")", 1)[1].split()[1])
        except (FileNotFoundError, ProcessLookupError, IndexError, ValueError):
            continue
        if SERVE in command and ppid == parent:
            found.append(int(entry))
    return found


def test_ctrl_c_of_a_traffic_batch_leaves_no_sumo_process(tmp_path):
    argv = ["run", "--scenario", "highway_traffic", "--obs", "truth", "--conditions", "sac"]
    argv += ["--seeds", "3", "--steps", "5000", "--workers", "1", "--quiet", "--out", str(tmp_path)]
    command = [
        sys.executable,
        "-c",
        f"import sys; from hfbench.cli.entry import main; sys.exit(main({argv!r}))",
    ]
    sweep = subprocess.Popen(
        command, start_new_session=True, cwd=REPO, stderr=subprocess.PIPE, text=True
    )
    try:
        deadline = time.monotonic() + 120
        children: list[int] = []
        while time.monotonic() < deadline and len(children) < 2 and sweep.poll() is None:
            time.sleep(0.1)
            children = sumo_children(sweep.pid)
        assert len(children) == 2, "three traffic runs: two SUMO worlds in child processes"
        time.sleep(1.0)  # training
        os.killpg(sweep.pid, signal.SIGINT)  # as a terminal's Ctrl-C: the whole group
        assert sweep.wait(60) == 130
        assert all(gone_within(c, 5.0) for c in children), "a SUMO world outlived its sweep"
        assert "Traceback" not in sweep.stderr.read()
    finally:
        if sweep.poll() is None:
            os.killpg(sweep.pid, signal.SIGKILL)
            sweep.wait()
