"""The checkpoint of an interrupted sb3 run (a person's session), to resume it later.

When a person stops a session (Esc, closing the window, Ctrl-C), ``sb3_run.train`` saves
the model there before the interruption goes on: ``model.zip`` (SB3's zip: weights,
optimisers, entropy coefficient and ``num_timesteps``), ``replay_buffer.npz`` (the filled
part of the replay buffer's arrays, its position and whether it wrapped) and ``state.json``
(the feedback counters and the finished episodes). ``restore`` puts them back into a
freshly built model: the run continues at the step it reached, with the same buffer and
schedule. The episode that was running when the session stopped is lost (the resumed run
starts a new one).

A checkpoint lies in a results folder, so it is read as untrusted (``SECURITY.md``):
nothing of it is unpickled. SB3's ``save_replay_buffer`` pickles the buffer object, and
its ``load_replay_buffer`` would run whatever a crafted pickle holds, so the buffer is kept
as plain arrays (``np.load(..., allow_pickle=False)``), each checked against the buffer the
resumed model built; the model zip is read without its pickled ``data`` member
(``load_data=False``; the weights with ``weights_only=True``) and ``state.json`` as strict
JSON. A checkpoint of an older hfbench, with ``replay_buffer.pkl``, is refused, not read.
"""

from __future__ import annotations

import json
import shutil
import zipfile
import zlib
from dataclasses import asdict
from pathlib import Path
from typing import Any

import jsonschema
import numpy as np

from hfbench.records.run_files import schema
from hfbench.records.run_record import EpisodeLog
from hfbench.records.untrusted_files import checked_file, read_text
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.common.strict_json import parse_json

MODEL_FILE = "model.zip"
BUFFER_FILE = "replay_buffer.npz"
LEGACY_BUFFER_FILE = "replay_buffer.pkl"  # SB3's pickle: an older hfbench's checkpoint
STATE_FILE = "state.json"
COUNTERS = ("expert_steps", "policy_steps", "expert_policy_gap", "_n_updates", "_episode_num")
BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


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
    save_buffer(temp / BUFFER_FILE, model.replay_buffer)
    state = {
        "num_timesteps": int(model.num_timesteps),
        **{name: getattr(model, name) for name in COUNTERS},
        "episodes": asdict(log),
    }
    (temp / STATE_FILE).write_text(json.dumps(state))
    shutil.rmtree(folder, ignore_errors=True)
    temp.rename(folder)


def save_buffer(path: Path, buffer: Any) -> None:
    """Write the filled part of an SB3 ``ReplayBuffer`` as plain arrays (no pickle).

    Args:
        path: The ``.npz`` file.
        buffer: The model's ``ReplayBuffer`` (array observations, one env).
    """
    filled = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {name: getattr(buffer, name)[:filled] for name in BUFFER_ARRAYS}
    with path.open("wb") as f:
        np.savez(f, pos=np.int64(buffer.pos), full=np.bool_(buffer.full), **arrays)


def load_buffer(path: Path, root: Path, buffer: Any) -> None:
    """Fill a freshly built SB3 ``ReplayBuffer`` from ``save_buffer``'s file.

    Args:
        path: The ``.npz`` file, found inside ``root``.
        root: The checkpoint folder.
        buffer: The resumed model's buffer, built as the interrupted run built it.

    Raises:
        UserError: The file is unreadable, holds object arrays, or an array's length,
            shape or dtype does not fit ``buffer``.
    """
    try:
        with np.load(checked_file(path, root), allow_pickle=False) as data:
            saved = {name: data[name] for name in ("pos", "full", *BUFFER_ARRAYS)}
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as error:
        reason = " ".join(str(error).split())[:120] or type(error).__name__
        raise UserError(f"{path}: not a replay buffer of hfbench ({reason})") from None
    pos, full = saved["pos"], saved["full"]
    if pos.shape != () or pos.dtype != np.int64 or full.shape != () or full.dtype != np.bool_:
        raise UserError(f"{path}: its position is not one integer and one flag")
    if not 0 <= int(pos) < buffer.buffer_size:
        raise UserError(f"{path}: position {int(pos)} is not in 0..{buffer.buffer_size - 1}")
    filled = buffer.buffer_size if bool(full) else int(pos)
    for name in BUFFER_ARRAYS:
        target, array = getattr(buffer, name), saved[name]
        if array.dtype != target.dtype or array.shape != (filled, *target.shape[1:]):
            raise UserError(
                f"{path}: {name} is {array.dtype} {array.shape}, "
                f"not the buffer's {target.dtype} {(filled, *target.shape[1:])}"
            )
        target[:filled] = array
    buffer.pos, buffer.full = int(pos), bool(full)


def exists(folder: Path) -> bool:
    """Whether ``folder`` holds a complete checkpoint.

    Raises:
        UserError: It holds a checkpoint of an older hfbench (a pickled replay buffer).
    """
    if (folder / LEGACY_BUFFER_FILE).exists():
        raise UserError(
            f"{folder} holds a pickled replay buffer ({LEGACY_BUFFER_FILE}, an older hfbench's "
            "checkpoint); it is not read: remove the folder to start the session again"
        )
    return all((folder / name).is_file() for name in (MODEL_FILE, BUFFER_FILE, STATE_FILE))


def _state(folder: Path) -> dict[str, Any]:
    """``state.json``: strict JSON with an integer step and numeric counters."""
    path = folder / STATE_FILE
    try:
        state = parse_json(read_text(path, folder))
    except (OSError, ValueError) as error:
        raise UserError(f"cannot resume from {folder}: {error}") from None
    counters = ("num_timesteps", *COUNTERS)
    if not isinstance(state, dict) or not all(
        isinstance(state.get(name), int | float) and not isinstance(state.get(name), bool)
        for name in counters
    ):
        raise UserError(f"cannot resume from {folder}: {path.name} lacks its counters")
    if not isinstance(state["num_timesteps"], int) or state["num_timesteps"] < 0:
        raise UserError(f"cannot resume from {folder}: its step is not a count")
    try:
        jsonschema.validate(state.get("episodes"), schema("run")["properties"]["episodes"])
    except jsonschema.ValidationError:
        raise UserError(f"cannot resume from {folder}: {path.name} lacks its episodes") from None
    return state


def steps_of(folder: Path) -> int:
    """The env steps a checkpoint's run had taken [steps].

    Raises:
        UserError: Its ``state.json`` is unreadable or malformed.
    """
    return int(_state(folder)["num_timesteps"])


def restore(folder: Path, model: Any) -> EpisodeLog:
    """Load a checkpoint into a model built as the run builds it; returns the episodes.

    Raises:
        UserError: The checkpoint cannot be read, or does not fit the model.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    state = _state(folder)
    try:
        _, params, variables = load_from_zip_file(
            checked_file(folder / MODEL_FILE, folder), load_data=False, device=model.device
        )
        model.set_parameters(params, exact_match=True, device=model.device)
        log = EpisodeLog.from_dict(state["episodes"])
    except (OSError, ValueError, KeyError, TypeError, RuntimeError) as error:
        reason = " ".join(str(error).split())[:200] or type(error).__name__
        raise UserError(f"cannot resume from {folder}: {reason}") from None
    for name, value in (variables or {}).items():  # SAC's log_ent_coef
        getattr(model, name).data.copy_(value.data)
    load_buffer(folder / BUFFER_FILE, folder, model.replay_buffer)
    model.num_timesteps = state["num_timesteps"]
    for name in COUNTERS:
        setattr(model, name, state[name])
    return log


def remove(folder: Path) -> None:
    """Delete a checkpoint (its run completed)."""
    shutil.rmtree(folder, ignore_errors=True)
