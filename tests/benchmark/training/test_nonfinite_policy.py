"""The sb3 trainer stops a run whose policy diverged to NaN with one line naming the run."""

from __future__ import annotations

import pytest

from hfbench.protocol.config import RunConfig
from hfbench.sweep.work_units import RunFailed, train_run
from hfbench.training.feedback_sac import FeedbackSAC


def test_nan_policy_fails_its_run_in_one_line(tmp_path, monkeypatch):
    setup = FeedbackSAC._setup_model

    def poisoned(self):  # the mutation: a policy whose actor outputs NaN
        setup(self)
        self.actor.mu.bias.data[:] = float("nan")

    monkeypatch.setattr(FeedbackSAC, "_setup_model", poisoned)
    config = RunConfig("pendulum", "sac", 0, steps=150, eval_episodes=0)
    config = RunConfig(**{**config.__dict__, "sac": config.sac.__class__(learning_starts=10)})
    with pytest.raises(RunFailed) as failure:
        train_run(config, tmp_path, save_policy=False)
    message = str(failure.value)
    assert config.file_name().removesuffix(".json") in message and "not finite" in message
    assert len(message.splitlines()) == 1
    assert not list(tmp_path.rglob("*.json"))  # nothing half-written that looks complete
