"""Typed run records: what one training run wrote, as dataclasses (``run.schema.json``).

The trainer builds a ``RunRecord``; the run file is its ``to_dict()``; the leaderboard, the
figures and the report read run files back through ``RunRecord.from_dict`` (schema-checked)
and use attributes, never dict keys. The JSON format is the schema's; keys this version does
not know (written by a newer hfbench) are kept in ``extras`` and written back unchanged.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any, TextIO

from hfbench.protocol.config import RunConfig
from hfbench.records.run_files import load_runs, validate

RUN_SCHEMA_VERSION = 1


@dataclass
class EpisodeLog:
    """Per-episode records of one run, in the order the episodes ended.

    Every list has one item per finished training episode, shape ``(n_episodes,)``.

    Attributes:
        returns: Undiscounted episode returns.
        lengths: Episode lengths [steps], >= 1.
        start_steps: Global env step at which each episode started, >= 0.
        expert_steps: Expert steps within each episode, >= 0.
        successes: Whether the episode ended with its goal reached (a lap for driving).
        trajectories: Subsampled ego (x, y) [m] per episode (driving only; empty otherwise).
    """

    returns: list[float] = field(default_factory=list)
    lengths: list[int] = field(default_factory=list)
    start_steps: list[int] = field(default_factory=list)
    expert_steps: list[int] = field(default_factory=list)
    successes: list[bool] = field(default_factory=list)
    trajectories: list[list[list[float]]] = field(default_factory=list)

    def end_steps(self) -> list[int]:
        """Global env step at which each episode ended, shape ``(n_episodes,)``."""
        return [s + n for s, n in zip(self.start_steps, self.lengths, strict=True)]

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> EpisodeLog:
        """The log of a run file's ``episodes`` object (``trajectories`` may be absent)."""
        return cls(**{f.name: list(data.get(f.name, [])) for f in fields(cls)})


@dataclass(frozen=True)
class RunSummary:
    """The run's summary numbers (the leaderboard keeps the three returns apart).

    Attributes:
        train_mean_return: Mean return over all finished training episodes (the paper's
            metric), or None without a finished episode.
        post_window_mean_return: Mean return over episodes that started after the feedback
            window, or None where there are none.
        episodes: Finished training episodes, >= 0.
        eval_mean_return: Mean return of the deterministic policy's evaluation episodes, or
            None without evaluation.
        expert_steps: Env steps on which the expert's action was executed, >= 0.
        policy_steps: Env steps on which the policy's (or warm-up) action was executed, >= 0.
        expert_policy_gap: Mean |expert - policy| over expert steps in the first action
            dimension [env action units], >= 0, or None without expert steps.
    """

    train_mean_return: float | None
    post_window_mean_return: float | None
    episodes: int
    eval_mean_return: float | None
    expert_steps: int
    policy_steps: int
    expert_policy_gap: float | None

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> RunSummary:
        """The summary of a run file's ``summary`` object."""
        return cls(**{f.name: data[f.name] for f in fields(cls)})


@dataclass(frozen=True)
class RunRecord:
    """One (scenario, condition, seed) training run: the content of its run file.

    Attributes:
        run_id: ``config.run_id()`` (16 hex digits).
        protocol_id: ``config.protocol_id()``: runs with equal protocol are compared.
        scenario: Scenario name, or ``"net:<stem>"`` for a user network.
        condition: Feedback condition name (``hfbench.protocol.conditions``).
        seed: The run's seed, >= 0.
        config: The full configuration of the run.
        versions: Package versions the run used (``provenance.package_versions``).
        machine: CPU, cores and Python of the machine (``provenance.machine``).
        git_commit: Commit of the hfbench checkout, or None outside git.
        episodes: Per-episode log of training.
        summary: Summary numbers.
        eval_returns: Returns of the evaluation episodes, shape ``(eval_episodes,)``.
        wall_seconds: Training wall time [s], >= 0.
        steps_per_second: Training rate [env steps / s], or None for a zero wall time.
        policy_file: The saved final policy, ``policies/<run file stem>.zip`` relative to the
            sweep folder (``hfbench.records.policies``), or None (``--no-save-policy``, or a
            run file
            written before policies were saved).
        eval_lengths: Lengths of the evaluation episodes [env steps], shape
            ``(eval_episodes,)``, or None (a run file written before they were kept).
        eval_successes: Whether each evaluation episode reached its goal (a lap), or None.
        eval_mean_abs_lateral: Per evaluation episode, the mean |lateral offset| from the lane
            centre over its steps [m], or None (no lateral offset: the pendulum, or an old run
            file).
        extras: Top-level keys of the run file this version does not know, kept as read.
        schema_version: Version of ``run.schema.json`` the record follows.
    """

    run_id: str
    protocol_id: str
    scenario: str
    condition: str
    seed: int
    config: RunConfig
    versions: dict[str, str | None]
    machine: dict[str, Any]
    git_commit: str | None
    episodes: EpisodeLog
    summary: RunSummary
    eval_returns: list[float]
    wall_seconds: float
    steps_per_second: float | None
    policy_file: str | None = None
    eval_lengths: list[int] | None = None
    eval_successes: list[bool] | None = None
    eval_mean_abs_lateral: list[float] | None = None
    extras: dict[str, Any] = field(default_factory=dict)
    schema_version: int = RUN_SCHEMA_VERSION

    def to_dict(self) -> dict[str, Any]:
        """The run file's JSON document, checked against ``run.schema.json``.

        Raises:
            jsonschema.ValidationError: The record breaks the schema (a bug, not user input).
        """
        document: dict[str, Any] = {
            "schema_version": self.schema_version,
            "run_id": self.run_id,
            "protocol_id": self.protocol_id,
            "scenario": self.scenario,
            "condition": self.condition,
            "seed": self.seed,
            "config": self.config.to_dict(),
            "versions": dict(self.versions),
            "machine": dict(self.machine),
            "git_commit": self.git_commit,
            "episodes": asdict(self.episodes),
            "summary": asdict(self.summary),
            "eval_returns": list(self.eval_returns),
            "policy_file": self.policy_file,
            "wall_seconds": self.wall_seconds,
            "steps_per_second": self.steps_per_second,
            **{
                name: list(value)
                for name, value in (
                    ("eval_lengths", self.eval_lengths),
                    ("eval_successes", self.eval_successes),
                    ("eval_mean_abs_lateral", self.eval_mean_abs_lateral),
                )
                if value is not None
            },
            **self.extras,
        }
        validate(document, "run")
        return document

    @classmethod
    def from_dict(cls, document: dict[str, Any]) -> RunRecord:
        """The record of a run file's JSON document.

        Raises:
            jsonschema.ValidationError: The document breaks ``run.schema.json``.
        """
        validate(document, "run")
        known = {f.name for f in fields(cls)} - {"extras"}
        return cls(
            run_id=document["run_id"],
            protocol_id=document["protocol_id"],
            scenario=document["scenario"],
            condition=document["condition"],
            seed=document["seed"],
            config=RunConfig.from_dict(document["config"]),
            versions=dict(document["versions"]),
            machine=dict(document["machine"]),
            git_commit=document.get("git_commit"),
            episodes=EpisodeLog.from_dict(document["episodes"]),
            summary=RunSummary.from_dict(document["summary"]),
            eval_returns=list(document["eval_returns"]),
            wall_seconds=document["wall_seconds"],
            steps_per_second=document["steps_per_second"],
            policy_file=document.get("policy_file"),
            eval_lengths=_list_or_none(document.get("eval_lengths")),
            eval_successes=_list_or_none(document.get("eval_successes")),
            eval_mean_abs_lateral=_list_or_none(document.get("eval_mean_abs_lateral")),
            extras={k: v for k, v in document.items() if k not in known},
            schema_version=document["schema_version"],
        )


def _list_or_none(value: list[Any] | None) -> list[Any] | None:
    """A copy of a run file's optional list, or None where the file lacks it."""
    return None if value is None else list(value)


def load_records(
    folders: list[Path], skip_invalid: bool = True, warn: TextIO | None = None
) -> list[RunRecord]:
    """Every valid run file under ``FOLDER/runs/`` of each folder, sorted by file name.

    Args:
        folders: Sweep folders.
        skip_invalid: Go on without invalid files; otherwise raise once all are reported.
        warn: Where each invalid file is reported, one line naming it (None: nowhere).

    Raises:
        InvalidRunFiles: Some file is invalid and ``skip_invalid`` is False.
    """
    return [RunRecord.from_dict(d) for d in load_runs(folders, skip_invalid, warn)]
