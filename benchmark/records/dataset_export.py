"""``hfbench export --minari``: a sweep's recorded transitions as a Minari dataset.

Every run recorded with ``hfbench run --record-transitions`` becomes the episodes of one
dataset (in the order of the run files), readable with ``minari.load_dataset(NAME)``. Each
episode's ``infos`` hold, per step, who acted and what the expert commanded:

- ``expert_acted``: bool, True where the expert's action was executed;
- ``expert_raw`` / ``expert_encoded``: ``(n + 1, action_dim)``, the expert's command before
  and after the feedback encoding, NaN on the policy's steps;
- ``run_index``: which run (index into the dataset description's run list) the episode is of;
- ``condition``: the run's feedback condition (``sac``, ``steer-discrete``, ...), so the
  episodes of several conditions in one dataset stay apart
  (``dataset.filter_episodes(lambda e: e.infos["condition"][0] == "steer-discrete")``).

Infos have one row per observation, Minari's documented layout (``EpisodeData.infos``: "one
more element compared to the number of steps", as its ``DataCollector`` records the reset's
info first): row 0 belongs to the reset and is ``expert_acted = False`` with NaN commands;
row ``t + 1`` describes step ``t``.

The dataset's ``env_spec`` is the runs' env as a Gymnasium spec with plain-JSON kwargs (the
registered id, or ``InvertedPendulum-v5``, with the run's full ``DrivingConfig`` as a dict),
so ``minari.recover_environment(minari.load_dataset(NAME))`` makes it again. Runs on a user
network (``--net``) have no registered id: their dataset has no env spec, and Minari says so.

A run's last episode, cut by the step budget, ends with ``truncations[-1] = True`` (Gymnasium's
meaning of an end that is not the task's); the transitions file keeps it with neither flag.
"""

from __future__ import annotations

import os
import shutil
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.envs.registration import EnvSpec

from hfbench.records.provenance import package_versions
from hfbench.records.run_files import load_run, runs_dir
from hfbench.records.transitions import episodes, read_transitions, transitions_path
from hfbench.scenarios.common.errors import UserError

MINARI_DATA_FORMAT = "arrow"  # pyarrow is installed with the suite; h5py is not


@dataclass(frozen=True)
class ExportResult:
    """What an export wrote.

    Attributes:
        dataset_id: The Minari dataset id.
        path: The dataset's folder.
        runs: Run files exported.
        episodes: Episodes written.
        steps: Steps written.
        left_out: Run files without recorded transitions (not exported).
    """

    dataset_id: str
    path: Path
    runs: int
    episodes: int
    steps: int
    left_out: list[str]


def _space(low: np.ndarray, high: np.ndarray, dtype: np.dtype) -> gym.spaces.Box:
    return gym.spaces.Box(low=low.astype(dtype), high=high.astype(dtype), dtype=dtype)


def _infos(
    piece: dict[str, np.ndarray], run_index: int, condition: str
) -> dict[str, np.ndarray | list[Any]]:
    """One row per observation: the reset row, then one per step."""
    a = piece["actions"].shape[1]
    nan_row = np.full((1, a), np.nan)
    n = piece["rewards"].size
    # 1-D infos go in as lists: Minari 0.5.4's arrow storage writes a 1-D array with an empty
    # shape tag that its own reader cannot parse back.
    return {
        "expert_acted": [False, *(bool(x) for x in piece["expert_acted"])],
        "expert_raw": np.concatenate([nan_row, piece["expert_raw"]]),
        "expert_encoded": np.concatenate([nan_row, piece["expert_encoded"]]),
        "run_index": [run_index] * (n + 1),
        "condition": [condition] * (n + 1),
    }


def env_spec_of(document: dict[str, Any]) -> EnvSpec | None:
    """The Gymnasium spec of a run's env, kwargs in plain JSON; None for a ``--net`` run.

    The env is built as the run built it (``builders.make_env``), and its config written out
    in full, so the spec makes the same env wherever hfbench is installed.
    """
    from hfbench.protocol.builders import make_env, track_of
    from hfbench.protocol.config import RunConfig
    from hfbench.scenarios.envs.config_dict import to_dict
    from hfbench.scenarios.envs.pendulum import PENDULUM_ENV_ID, PENDULUM_MAX_STEPS
    from hfbench.scenarios.envs.registry import get_scenario
    from hfbench.scenarios.envs.unwrapped import driving_env

    config = RunConfig.from_dict(document["config"])
    if config.net is not None:
        return None
    if track_of(config) == "pendulum":
        return replace(gym.spec(PENDULUM_ENV_ID), max_episode_steps=PENDULUM_MAX_STEPS)
    env = make_env(config)
    try:
        kwargs = {"spec": config.scenario, "config": to_dict(driving_env(env).config)}
    finally:
        env.close()
    return replace(gym.spec(get_scenario(config.scenario).env_id), kwargs=kwargs)


def _run_files(folder: Path) -> list[tuple[Path, dict[str, Any]]]:
    """Every run file of the folder with its document, in file-name order.

    Raises:
        UserError: A run file is truncated or invalid (nothing is left out silently).
    """
    out = []
    for path in sorted(runs_dir(folder).glob("*.json")):
        document = load_run(path, folder)
        if document is None:
            raise UserError(f"not a valid run file: {path} (complete or remove it first)")
        out.append((path, document))
    return out


def export_minari(folder: Path, dataset_id: str) -> ExportResult:
    """Write every recorded run of a sweep folder as one Minari dataset.

    Args:
        folder: The sweep folder (``folder/runs/*.json``, ``folder/transitions/*.npz``).
        dataset_id: Minari id, ``(namespace/)name-vN``; written under
            ``$MINARI_DATASETS_PATH`` (Minari's default ``~/.minari/datasets``).

    Returns:
        What was written.

    Raises:
        UserError: No such folder, no run recorded transitions, the runs' spaces differ, the
            id is malformed, or a dataset of that id exists.
    """
    import minari
    from minari.data_collector.episode_buffer import EpisodeBuffer
    from minari.dataset.minari_dataset import parse_dataset_id
    from minari.storage.datasets_root_dir import get_dataset_path

    if not folder.is_dir():
        raise UserError(f"no such folder: {folder}")
    runs = _run_files(folder)
    if not runs:
        raise UserError(f"no run files under {runs_dir(folder)}")
    recorded: list[tuple[Path, dict[str, Any], Path]] = []
    left_out: list[tuple[Path, dict[str, Any], Path]] = []
    for path, document in runs:
        npz = transitions_path(folder, path.name)
        (recorded if npz.is_file() else left_out).append((path, document, npz))
    if not recorded:
        raise UserError(
            f"no run under {runs_dir(folder)} recorded transitions "
            "(run the sweep with hfbench run --record-transitions)"
        )
    try:
        parse_dataset_id(dataset_id)
    except (ValueError, TypeError):  # TypeError: an id without -vN (Minari 0.5)
        raise UserError(
            f"invalid Minari dataset id {dataset_id!r}: give (namespace/)name-vN, "
            "e.g. hfbench/curvy-loop-v0"
        ) from None
    if os.path.exists(get_dataset_path(dataset_id)):
        raise UserError(f"a Minari dataset {dataset_id!r} exists already: choose another name")

    buffers: list[EpisodeBuffer] = []
    spaces = None
    n_steps = 0
    for run_index, (path, document, npz) in enumerate(recorded):
        data = read_transitions(npz, folder)
        obs_space = _space(data["observation_low"], data["observation_high"],
                           data["observations"].dtype)  # fmt: skip
        act_space = _space(data["action_low"], data["action_high"], np.dtype(np.float32))
        if spaces is None:
            spaces = (obs_space, act_space, document)
        elif obs_space != spaces[0] or act_space != spaces[1]:
            raise UserError(
                f"{path.name} has other observation or action spaces than "
                f"{spaces[2]['scenario']} / {spaces[2]['config']['obs']}: export one scenario "
                "and observation mode per dataset"
            )
        try:
            pieces = [p for p in episodes(data) if p["rewards"].size > 0]  # not the last reset
        except (IndexError, ValueError, TypeError) as error:  # lengths that do not add up
            raise UserError(f"{npz}: its arrays do not fit each other ({error})") from None
        if pieces and not (pieces[-1]["terminations"][-1] or pieces[-1]["truncations"][-1]):
            # The budget cut the last episode: a truncation, as Gymnasium's TimeLimit says.
            pieces[-1]["truncations"] = pieces[-1]["truncations"].copy()
            pieces[-1]["truncations"][-1] = True
        for piece in pieces:
            buffers.append(
                EpisodeBuffer(
                    id=len(buffers),
                    observations=piece["observations"],
                    actions=piece["actions"].astype(np.float32),
                    rewards=piece["rewards"].tolist(),
                    terminations=piece["terminations"].tolist(),
                    truncations=piece["truncations"].tolist(),
                    infos=_infos(piece, run_index, document["condition"]),
                )
            )
            n_steps += int(piece["rewards"].size)
    assert spaces is not None
    env_spec = env_spec_of(recorded[0][1])
    for path, document, _ in recorded[1:]:
        if env_spec_of(document) != env_spec:
            raise UserError(
                f"{path.name} ran in another env than {recorded[0][0].name} (scenario, "
                "observation or encoder): export one env per dataset"
            )
    run_list = "; ".join(
        f"{i}: {d['scenario']} {d['condition']} seed {d['seed']} (run {d['run_id']})"
        for i, (_, d, _) in enumerate(recorded)
    )
    target = Path(get_dataset_path(dataset_id))
    try:
        _create(minari, dataset_id, buffers, env_spec, spaces, len(recorded), folder, run_list)
    except BaseException:  # a full disk, Ctrl-C: no half-written dataset blocks the retry
        shutil.rmtree(target, ignore_errors=True)
        raise
    return ExportResult(
        dataset_id=dataset_id,
        path=target,
        runs=len(recorded),
        episodes=len(buffers),
        steps=n_steps,
        left_out=[p.name for p, _, _ in left_out],
    )


def _create(
    minari: Any,
    dataset_id: str,
    buffers: list[Any],
    env_spec: EnvSpec | None,
    spaces: tuple[gym.spaces.Box, gym.spaces.Box, dict[str, Any]],
    runs: int,
    folder: Path,
    run_list: str,
) -> None:
    """``minari.create_dataset_from_buffers`` with the suite's metadata."""
    with warnings.catch_warnings():
        # Minari warns that no eval env, e-mail or code link is given: none applies here. Its
        # warning about a missing env spec (a --net run) is left to be seen.
        for field in ("eval_env", "author_email", "code_permalink"):
            warnings.filterwarnings("ignore", message=f"`{field}` is set to None")
        minari.create_dataset_from_buffers(
            dataset_id=dataset_id,
            buffer=buffers,
            env=env_spec,
            observation_space=spaces[0],
            action_space=spaces[1],
            algorithm_name="SAC with expert feedback (hfbench)",
            author="hfbench",
            description=(
                f"Training transitions of {runs} hfbench runs from {folder.name}, "
                "with who acted per step in infos (expert_acted, expert_raw, expert_encoded, "
                f"run_index, condition). Runs: {run_list}. hfbench {package_versions()['hfbench']}."
            ),
            data_format=MINARI_DATA_FORMAT,
        )
