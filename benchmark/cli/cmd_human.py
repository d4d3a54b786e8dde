"""``hfbench human``: list the devices pygame sees, replay a recorded session, or calibrate
a person's simulated twin."""

from __future__ import annotations

import argparse
from pathlib import Path

from hfbench.scenarios.common.errors import UserError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``human replay`` and ``human calibrate``."""
    p = sub.add_parser("human", help="replay a human session, or fit a simulated twin to it")
    actions = p.add_subparsers(dest="action", required=True, parser_class=type(p))
    devices = actions.add_parser("devices", help="list the joysticks, gamepads, wheels pygame sees")
    devices.add_argument("--json", action="store_true", help="print them as JSON")
    devices.set_defaults(handler=main_devices)
    replay = actions.add_parser("replay", help="replay a session's drive (window or mp4)")
    replay.add_argument("session", type=Path, help="a *.session.parquet file")
    replay.add_argument("--video", type=Path, help="write an mp4 there instead of a window")
    replay.add_argument("--no-camera", action="store_true", help="leave out the camera frame")
    replay.add_argument("--speed", type=float, default=1.0, help="window replay speed-up")
    replay.set_defaults(handler=main_replay)
    calibrate = actions.add_parser("calibrate", help="fit the channel model to a session")
    calibrate.add_argument("session", type=Path, help="a *.session.parquet file")
    calibrate.add_argument(
        "--out", type=Path, help="channel profile to write (default: SESSION stem + .channel.toml)"
    )
    calibrate.set_defaults(handler=main_calibrate)


def main_devices(args: argparse.Namespace) -> int:
    """Print every joystick pygame sees (none is a normal answer: exit 0)."""
    import json
    from dataclasses import asdict

    from hfbench.human.sources import list_joysticks

    found = list_joysticks()
    if args.json:
        print(json.dumps([asdict(d) for d in found], indent=2))
        return 0
    if not found:
        print("no joystick, gamepad or wheel found (pygame sees 0 devices); the keyboard and")
        print("opentrack (UDP) need none: --human keyboard | opentrack[:PORT]")
        return 0
    for d in found:
        print(f"{d.index}: {d.name}  ({d.axes} axes, {d.buttons} buttons, {d.hats} hats, {d.guid})")
    print("choose one with: hfbench run --human gamepad|wheel --joystick N|NAME ...")
    return 0


def main_replay(args: argparse.Namespace) -> int:
    """Replay a session."""
    from hfbench.human.replay import replay

    if not args.speed > 0:
        raise UserError(f"--speed must be > 0, got {args.speed}")
    frames = replay(args.session, args.video, camera=not args.no_camera, speed=args.speed)
    if args.video is not None:
        print(f"{frames} frames: {args.video}")
    return 0


def main_calibrate(args: argparse.Namespace) -> int:
    """Fit the twin, print it, write its channel profile."""
    from hfbench.human.calibrate import calibrate, write_channel_profile
    from hfbench.human.recording import SESSION_SUFFIX, read_session

    table, meta = read_session(args.session)
    fit = calibrate(table, meta)
    out = args.out or args.session.with_name(
        args.session.name.removesuffix(SESSION_SUFFIX) + ".channel.toml"
    )
    print(f"{fit.channel} channel of {meta.get('device_name', '?')}, {fit.samples} steps:")
    for name, value in fit.params.items():
        print(f"  {name:18s} {value:.4f}")
    if fit.delay_steps is not None:
        print(f"  (delay = {fit.delay_steps} steps of {meta['dt']} s)")
    print(f"fit: rmse {fit.rmse:.4f}, r2 {fit.r2:.3f}")
    try:
        write_channel_profile(out, fit, args.session.name)
    except OSError as error:
        raise UserError(f"cannot write {out}: {error.strerror}") from None
    print(f"channel profile: {out} (hfbench run --channel-profile {out})")
    return 0
