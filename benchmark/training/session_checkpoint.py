"""The checkpoint of an interrupted sb3 run (a person's session), to resume it later.

When a person stops a session (Esc, closing the window, Ctrl-C), ``sb3_run.train`` saves
the model there before the interruption goes on: ``model.zip`` (SB3's zip: weights,
optimisers, entropy coefficient and ``num_timesteps``), ``replay_buffer.pkl`` (SB3's
``save_replay_buffer``) and ``state.json`` (the feedback counters and the finished
episodes). ``restore`` puts them back into a freshly built model: the run continues at
the step it reached, with the same buffer and schedule. The episode that was running when
the session stopped is lost (the resumed run starts a new one).
"""

from __future__ import annotations

import json
import shutil
from dataclasses import asdict
from pathlib import Path
from typing import Any

from hfbench.records.run_record import EpisodeLog
from hfbench.scenarios.common.errors import UserError

MODEL_FILE = "model.zip"
BUFFER_FILE = "replay_buffer.pkl"
STATE_FILE = "state.json"
COUNTERS = ("expert_steps", "policy_steps", "expert_policy_gap", "_n_updates", "_episode_num")


def save(folder: Path, model: Any, log: EpisodeLog) -> None:
    """Write an interrupted run's model, buffer and counters into ``folder`` (replaced).

    Args:
        folder: The checkpoint folder.
        model: The ``FeedbackSAC`` being trained.
        log: Its finished episodes.
    """
    temp = folder.with_name(folder.name + ".tmp")
    shutil.rmtree(temp, ignore_errors=True)
    temp.mkdir(parents=True)
    model.save(temp / MODEL_FILE)
    model.save_replay_buffer(temp / BUFFER_FILE)
    state = {
        "num_timesteps": int(model.num_timesteps),
        **{name: getattr(model, name) for name in COUNTERS},
        "episodes": asdict(log),
    }
    (temp / STATE_FILE).write_text(json.dumps(state))
    shutil.rmtree(folder, ignore_errors=True)
    temp.rename(folder)


def exists(folder: Path) -> bool:
    """Whether ``folder`` holds a complete checkpoint."""
    return all((folder / name).is_file() for name in (MODEL_FILE, BUFFER_FILE, STATE_FILE))


def steps_of(folder: Path) -> int:
    """The env steps a checkpoint's run had taken [steps]."""
    return int(json.loads((folder / STATE_FILE).read_text())["num_timesteps"])


def restore(folder: Path, model: Any) -> EpisodeLog:
    """Load a checkpoint into a model built as the run builds it; returns the episodes.

    Raises:
        UserError: The checkpoint cannot be read.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    try:
        state = json.loads((folder / STATE_FILE).read_text())
        _, params, variables = load_from_zip_file(
            folder / MODEL_FILE, load_data=False, device=model.device
        )
    except (OSError, ValueError, KeyError) as error:
        raise UserError(f"cannot resume from {folder}: {error}") from None
    model.set_parameters(params, exact_match=True, device=model.device)
    for name, value in (variables or {}).items():  # SAC's log_ent_coef
        getattr(model, name).data.copy_(value.data)
    model.load_replay_buffer(folder / BUFFER_FILE)
    model.num_timesteps = int(state["num_timesteps"])
    for name in COUNTERS:
        setattr(model, name, state[name])
    return EpisodeLog.from_dict(state["episodes"])


def remove(folder: Path) -> None:
    """Delete a checkpoint (its run completed)."""
    shutil.rmtree(folder, ignore_errors=True)
