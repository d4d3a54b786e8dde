"""``hfbench drive``: the simulated human drives a scenario alone (no learning).

Parses the arguments and calls ``hfbench.drives.expert_drive``, which holds the drive itself.

The expert of one oracle × channel × encoding drives ``--laps`` laps of a catalogue
``--scenario`` or of any ``--net`` (``--route``, ``--vclass`` as for ``hfbench run``) and
the command prints laps completed, off-road events, lap time [s], peak lateral
acceleration [m/s²] against the grip μ g, mean absolute lateral offset [m] and mean speed
[m/s], on the car of ``--vehicle`` and the road of ``--friction``.
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from hfbench.cli.arguments import add_road_arguments, car_options, non_negative_int, positive_int
from hfbench.drives.expert_drive import FrameRecorder, drive_spec, run_drive
from hfbench.oracles.experts.driving_expert import ORACLES
from hfbench.oracles.human_model.encodings import CHANNELS, ENCODINGS
from hfbench.oracles.human_model.levels import LEVELS
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_env import DrivingConfig
from hfbench.scenarios.vehicle.cars import MAX_FRICTION, VEHICLES, is_valid_friction


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``drive``."""
    p = sub.add_parser("drive", help="let the simulated human drive a scenario (no learning)")
    add_road_arguments(p, "driving scenario (hfbench list)")
    p.add_argument("--oracle", choices=ORACLES, default="lqr", help="steering oracle")
    p.add_argument("--channel", choices=CHANNELS, default="steer", help="feedback channel")
    p.add_argument("--encoding", choices=ENCODINGS, default="continuous", help="encoding")
    p.add_argument("--laps", type=positive_int, default=1, help="laps (open roads: passes)")
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of spawns, expert noise")
    p.add_argument(
        "--vehicle",
        choices=VEHICLES,
        help="the ego car's model (dynamic; not on highway-env's scenarios: their own car)",
    )
    p.add_argument(
        "--friction", type=float, help="road friction mu (dynamic car; 1.0 dry, 0.6 wet)"
    )
    p.add_argument(
        "--channel-profile",
        choices=LEVELS,
        default=LEVELS[0],
        help="the simulated human's quality level (hfbench list)",
    )
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--video", type=Path, help="mp4 of the expert's drive: camera | reconstruction")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Drive and print the result."""
    route = tuple(e for e in (args.route or "").split(",") if e)
    spec = drive_spec(args.scenario, args.net, route, args.vclass)
    vehicle, friction = car_options(args.scenario, args.vehicle, args.friction)
    recorder = FrameRecorder() if args.video is not None else None
    if args.video is not None:
        from hfbench.records.run_files import ensure_writable

        ensure_writable(args.video.parent if str(args.video.parent) else Path("."))
    if not is_valid_friction(friction):
        raise UserError(f"--friction must lie in (0, {MAX_FRICTION}], got {friction}")
    config = DrivingConfig(vehicle=vehicle, friction=friction)
    result = run_drive(
        spec,
        args.oracle,
        args.channel,
        args.encoding,
        args.laps,
        args.seed,
        recorder,
        config,
        args.channel_profile,
    )
    if recorder is not None:
        recorder.write(args.video)
    if args.json:
        print(json.dumps(asdict(result)))
        return 0
    car = f"{result.vehicle} car" + (f", friction {result.friction:g}" if result.grip_limit else "")
    print(
        f"{result.scenario}: {result.oracle} via {result.channel} ({result.encoding}), "
        f"seed {result.seed}, {car}, {result.channel_profile} human"
    )
    print(f"laps completed        {result.laps_completed} of {result.laps_requested}")
    print(f"off-road events       {result.off_road_events}")
    if result.collisions:
        print(f"collisions            {result.collisions}")
    if result.truncations:
        print(f"step-limit stops      {result.truncations}")
    if result.lap_times:
        print(f"lap time              {', '.join(f'{t:.1f}' for t in result.lap_times)} s")
    grip = f" (grip mu g = {result.grip_limit:.2f})" if result.grip_limit else ""
    print(f"peak lateral accel    {result.peak_lateral_accel:.2f} m/s²{grip}")
    print(f"mean |lateral offset| {result.mean_abs_lateral:.3f} m")
    print(f"mean speed            {result.mean_speed:.2f} m/s")
    return 0
