"""Runs with a person in the loop: each (condition, seed) is one real-time session, run in
this process one after the other (the window, the device and the clock are here), with
the sb3 ``FeedbackSAC`` trainer. The run file gets a ``"human"`` entry and the session's
recording lies next to it: ``DIR/runs/<run file stem>.session.parquet``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

from hfbench.human.axes import load_profile
from hfbench.human.recording import SESSION_SUFFIX
from hfbench.human.session import HumanSession
from hfbench.human.sources import (
    DeviceSpec,
    JoystickSource,
    KeyboardSource,
    OpenTrackSource,
    SimulatedSource,
    Source,
    device_channel,
    parse_device,
)
from hfbench.oracles.experts.driving_expert import make_steer_and_gaze
from hfbench.oracles.human_model.channels import HeadChannelConfig, SteerChannelConfig
from hfbench.oracles.human_model.levels import level_names, load_level
from hfbench.protocol.conditions import get_condition
from hfbench.protocol.config import RunConfig
from hfbench.records.run_files import load_run, write_json_atomic
from hfbench.scenarios.common.errors import UserError
from hfbench.sweep.orchestrator import SweepResult, run_path
from hfbench.sweep.progress import describe_run

DEFAULT_PROFILE = {"keyboard": "keyboard", "gamepad": "gamepad", "wheel": "logitech_wheel"}
INTERRUPTED_SUFFIX = ".interrupted" + SESSION_SUFFIX


def session_path(run_file: Path) -> Path:
    """Where the session recording of a run file goes."""
    return run_file.with_name(run_file.name.removesuffix(".json") + SESSION_SUFFIX)


def check_pairing(configs: list[RunConfig], device: DeviceSpec) -> None:
    """Every condition must have the channel the device feeds.

    Raises:
        UserError: A condition without a human channel (``sac``, the pendulum's) or of the
            other channel.
    """
    for config in configs:
        channel = _channel(config)
        if channel is None:
            raise UserError(
                f"--human {device} gives feedback through a channel; condition "
                f"{config.condition!r} has none (choose steer-* or head-* conditions)"
            )
        if device_channel(device, channel) != channel:
            fits = "steer-*" if device_channel(device, channel) == "steer" else "head-*"
            raise UserError(
                f"--human {device} gives {device_channel(device, channel)} feedback; "
                f"condition {config.condition!r} needs {channel} feedback (use {fits} conditions)"
            )


def _channel(config: RunConfig) -> str | None:
    """The human channel of the config's condition (``"steer"``/``"head"``), or None."""
    condition = get_condition(config.condition)
    return condition.channel if condition.channel in ("steer", "head") else None


def _session_channel(config: RunConfig) -> tuple[str, str]:
    """The human channel and the encoding of a session's condition.

    Raises:
        UserError: The condition has no human channel (``check_pairing`` tells why).
    """
    channel, encoding = _channel(config), get_condition(config.condition).encoding
    if channel is None or encoding is None:
        raise UserError(f"condition {config.condition!r} takes no human feedback")
    return channel, encoding


def make_source(config: RunConfig, device: DeviceSpec, profile: str | None) -> Source:
    """The device of a session.

    Raises:
        UserError: Bad profile, no joystick, or the opentrack port cannot be bound.
    """
    if device.kind == "keyboard":
        return KeyboardSource(load_profile(profile or "keyboard"))
    if device.kind in ("gamepad", "wheel"):
        profile_ = load_profile(profile or DEFAULT_PROFILE[device.kind])
        return JoystickSource(profile_, joystick=device.joystick)
    if device.kind == "opentrack":
        return OpenTrackSource(load_profile(profile or "opentrack"), device.host, device.port)
    channel, _ = _session_channel(config)
    params = dict(config.channel_params)
    oracle = config.steer_oracle if channel == "steer" else config.head_oracle
    head_config = HeadChannelConfig(**params) if channel == "head" else None
    steer_oracle, gaze = make_steer_and_gaze(oracle, head_config)
    return SimulatedSource(
        channel,
        steer_oracle,
        gaze,
        steer_config=SteerChannelConfig(**params) if channel == "steer" else None,
        head_config=head_config,
    )


def make_session(
    config: RunConfig,
    device: DeviceSpec,
    profile: str | None = None,
    realtime_factor: float = 1.0,
    source: Source | None = None,
    participant: str | None = None,
    notes: str | None = None,
) -> HumanSession:
    """The session of one run (the device opened, the window not yet).

    Args:
        config: The run (a ``steer-*`` or ``head-*`` condition).
        device: What ``--human`` named.
        profile: A device profile (shipped name or TOML path); None = the device's default.
        realtime_factor: Speed-up over real time, > 0.
        source: Use this device instead of opening one (tests).
        participant: The person's id (``--participant``), kept in the recording.
        notes: Free-text notes on the session (``--session-notes``), kept in the recording.
    """
    channel, encoding = _session_channel(config)
    head = HeadChannelConfig(**dict(config.channel_params)) if channel == "head" else None
    steer_oracle, gaze = make_steer_and_gaze(config.steer_oracle)
    return HumanSession(
        source if source is not None else make_source(config, device, profile),
        channel=channel,
        encoding=encoding,
        bins=config.bins,
        head_gain=(head or HeadChannelConfig()).gain,
        window_steps=config.feedback_steps,
        realtime_factor=realtime_factor,
        steer_oracle=steer_oracle,
        gaze=gaze,
        seed=config.seed,
        meta={
            "device": str(device),
            "scenario": config.scenario,
            "condition": config.condition,
            "seed": config.seed,
            "run_id": config.run_id(),
            "config": config.to_dict(),
            "participant": participant,
            "notes": notes,
        },
    )


def run_human_sweep(
    configs: list[RunConfig],
    out: Path,
    device: DeviceSpec,
    profile: str | None = None,
    realtime_factor: float = 1.0,
    quiet: bool = False,
    participant: str | None = None,
    notes: str | None = None,
) -> SweepResult:
    """Run each config not yet complete in ``out`` as a session, one after the other (the
    baseline's configs, which have no expert, are left to ``run_sweep``).

    A session stopped by the person (Esc, closing the window, Ctrl-C) leaves its recording
    as ``<stem>.interrupted.session.parquet``, its model, replay buffer and counters in
    ``DIR/checkpoints/<stem>.session/`` and no run file; the same command again resumes it
    at the step it reached (``hfbench.training.session_checkpoint``).

    Raises:
        UserError: A bad pairing of device and condition, the device cannot be opened, or
            ``out`` holds another participant's sessions.
        KeyboardInterrupt: The person stopped a session.
    """
    from hfbench.human.recording import read_session
    from hfbench.training import session_checkpoint
    from hfbench.training.sb3_run import execute

    # The baseline has no expert: ``run_sweep`` trains it after the sessions, without a person.
    sessions = [c for c in configs if not get_condition(c.condition).is_baseline]
    check_pairing(sessions, device)
    result = SweepResult()
    for config in sessions:
        path = run_path(out, config)
        done = load_run(path, out)
        if done is not None:
            check_participant(path, done.get("human", {}).get("participant"), participant)
            result.skipped.append(path)
            continue
        interrupted = path.with_name(path.name.removesuffix(".json") + INTERRUPTED_SUFFIX)
        checkpoint = checkpoint_path(out, config)
        session = make_session(
            config, device, profile, realtime_factor, participant=participant, notes=notes
        )
        if interrupted.is_file() and session_checkpoint.exists(checkpoint):
            table, meta = read_session(interrupted)
            check_participant(interrupted, meta.get("participant"), participant)
            steps = session_checkpoint.steps_of(checkpoint)
            session.resume(table.to_pylist(), meta, steps)
            if not quiet:
                print(f"resuming {interrupted.name} at step {steps}", flush=True)
        try:
            record = execute(config, human=session, checkpoint=checkpoint)
        except KeyboardInterrupt:
            session.write(interrupted)
            raise
        finally:
            session.close()
        recording = session_path(path)
        session.write(recording)
        record.extras["human"] = {
            "device": str(device),
            "session_file": str(recording.relative_to(out)),
            "participant": participant,
            "notes": notes,
            "resumed_at_steps": session.meta.get("resumed_at_steps", []),
            **record.extras["human"],
        }
        document = record.to_dict()
        write_json_atomic(path, document)
        session_checkpoint.remove(checkpoint)
        interrupted.unlink(missing_ok=True)
        result.completed.append(path)
        if not quiet:
            print(f"session {recording}: {describe_run(record)}", flush=True)
    return result


def checkpoint_path(out: Path, config: RunConfig) -> Path:
    """Where an interrupted session of ``config`` keeps its checkpoint."""
    return out / "checkpoints" / (config.file_name().removesuffix(".json") + ".session")


def check_participant(path: Path, recorded: str | None, participant: str | None) -> None:
    """A folder holds one participant's sessions: a complete or interrupted session of
    another one is not skipped or resumed silently.

    Raises:
        UserError: ``path`` was recorded with another participant id.
    """
    if recorded != participant:
        raise UserError(
            f"{path.name} is participant {recorded or '(none)'}'s session, not "
            f"{participant or '(none)'}'s: give each participant their own --out"
        )


def human_configs(configs: list[RunConfig], args: argparse.Namespace) -> list[RunConfig]:
    """The runs of ``hfbench run`` with ``--channel-profile`` and ``--human`` applied: the
    twin's constants on the conditions of its channel, the device named in every config
    (so a person's runs never share a run id or protocol with the simulated human's).

    Raises:
        UserError: A bad profile, device, pairing or flag combination.
    """
    if getattr(args, "channel_profile", None) is not None:
        configs = apply_channel_profile(configs, args.channel_profile)
    if getattr(args, "human", None) is None:
        session_flags = ("human_profile", "realtime_factor", "joystick", "participant")
        if any(getattr(args, k, None) is not None for k in (*session_flags, "session_notes")):
            raise UserError(
                "--human-profile, --realtime-factor, --joystick, --participant and "
                "--session-notes need --human"
            )
        return configs
    device = parse_device(args.human)
    if getattr(args, "joystick", None) is not None and device.kind not in ("gamepad", "wheel"):
        raise UserError(f"--joystick applies to --human gamepad or wheel, not {device}")
    if getattr(args, "conditions", None) is None:
        configs = default_human_conditions(configs, device)
    else:
        check_pairing(configs, device)
    if getattr(args, "trainer", None) not in (None, "sb3"):  # an explicit --trainer batched
        raise UserError("--human runs train with the sb3 trainer only: use --trainer sb3")
    if args.backend != "local":
        raise UserError("--human sessions run in this process: use --backend local")
    if args.realtime_factor is not None and not args.realtime_factor > 0:
        raise UserError(f"--realtime-factor must be > 0, got {args.realtime_factor}")
    return [replace(c, human=device.kind) for c in configs]


def default_human_conditions(configs: list[RunConfig], device: DeviceSpec) -> list[RunConfig]:
    """The runs of ``--human`` without ``--conditions``: a session for every condition of
    the default sweep whose channel the device feeds, and the baseline (``sac``, trained
    without the person after the sessions) that the leaderboard compares them with.

    Raises:
        UserError: No condition of the scenario takes feedback from the device.
    """
    fitting = [
        c
        for c in configs
        if (channel := _channel(c)) is not None and device_channel(device, channel) == channel
    ]
    if not fitting:
        raise UserError(
            f"no condition of {configs[0].scenario!r} takes feedback from --human {device} "
            "(name steer-* or head-* conditions with --conditions)"
        )
    baseline = [c for c in configs if get_condition(c.condition).is_baseline]
    return [*baseline, *fitting]


def run_from_args(args: argparse.Namespace, configs: list[RunConfig], out: Path) -> SweepResult:
    """``hfbench run --human ...`` (configs from ``human_configs``): run the sessions."""
    device = replace(parse_device(args.human), joystick=getattr(args, "joystick", None))
    factor = 1.0 if args.realtime_factor is None else args.realtime_factor
    return run_human_sweep(
        configs,
        out,
        device,
        args.human_profile,
        factor,
        quiet=args.quiet,
        participant=getattr(args, "participant", None),
        notes=getattr(args, "session_notes", None),
    )


def apply_channel_profile(configs: list[RunConfig], path: Path) -> list[RunConfig]:
    """Give the conditions of the profile's channel the twin's constants; a shipped level's
    name (``typical``: ``hfbench.oracles.human_model.levels``) instead gives the conditions
    of each channel the level's constants (a file of that name comes first).

    Raises:
        UserError: A bad profile, or no condition of its channel among ``configs``.
    """
    from hfbench.human.calibrate import load_channel_profile

    if not path.is_file() and str(path) in level_names():
        return apply_human_level(configs, str(path))
    if not path.exists():
        raise UserError(
            f"no such channel profile: {path} (a shipped level: {', '.join(level_names())}, "
            "or a twin's TOML file from hfbench human calibrate)"
        )
    channel, params = load_channel_profile(path)
    pairs = tuple(sorted(params.items()))
    out, matched = [], False
    for config in configs:
        if _channel(config) == channel:
            config, matched = replace(config, channel_params=pairs), True
        out.append(config)
    if not matched:
        raise UserError(
            f"channel profile {path} is for the {channel} channel; no condition uses it"
        )
    return out


def apply_human_level(configs: list[RunConfig], name: str) -> list[RunConfig]:
    """Give the steer and head conditions the shipped level ``name``'s constants of their
    channel, and the pendulum's oracle conditions its hand's (``HumanLevel.params``: the
    level's non-default ones; none for ``expert``).

    Raises:
        UserError: No steer, head or pendulum oracle condition among ``configs``.
    """
    level = load_level(name)
    if not any(_level_channel(config) is not None for config in configs):
        raise UserError(
            f"channel profile {name} applies to steer-*, head-* and the pendulum's oracle-* "
            "conditions; none is run"
        )
    return [
        config
        if (channel := _level_channel(config)) is None
        else replace(config, channel_params=level.params(channel))
        for config in configs
    ]


def _level_channel(config: RunConfig) -> str | None:
    """The table of a level file the config's condition takes (``"steer"``, ``"head"``,
    ``"pendulum"`` for the pendulum's LQR expert), or None (the baseline, combined)."""
    if get_condition(config.condition).expert == "pendulum_lqr":
        return "pendulum"
    return _channel(config)
