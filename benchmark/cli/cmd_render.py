"""``hfbench render``: the front camera's frames of a scenario, as PNGs and a video.

The car is driven by pure pursuit at the cruise speed from a seeded spawn. Each frame is
written as ``DIR/frame_0000.png`` (64 × 64 by default, exactly what the policy sees);
``--video`` writes an mp4 (OpenCV, ``mp4v``) of each frame beside the encoder's
reconstruction, upscaled ``--scale`` times with nearest-neighbour pixels. On a
highway-env scenario (``highway:racetrack``) the frames are highway-env's own top-down
view at that size (what its ``latent`` mode encodes), drawn offscreen (also under
``SDL_VIDEODRIVER=dummy``), beside the ``highway`` encoder's reconstruction.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from hfbench.cli.arguments import non_negative_int, positive_int
from hfbench.drives.frames import drive_frames, write_video
from hfbench.records.run_files import ensure_writable
from hfbench.scenarios.common.errors import UserError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``render``."""
    p = sub.add_parser("render", help="write camera frames (PNG) and a video of a scenario")
    p.add_argument("--scenario", required=True, help="driving scenario name")
    p.add_argument("--frames", type=positive_int, default=100, help="frames to render")
    p.add_argument("--out", type=Path, help="folder for the PNG frames (default: none)")
    p.add_argument("--video", type=Path, help="mp4 file: frames beside reconstructions")
    p.add_argument(
        "--encoder",
        help="weights for the reconstructions (plain; highway on highway-env's scenarios)",
    )
    p.add_argument("--scale", type=positive_int, default=4, help="video upscaling factor")
    p.add_argument("--seed", type=non_negative_int, default=0, help="seed of the spawn")
    p.set_defaults(handler=main)


def main(args: argparse.Namespace) -> int:
    """Render, write PNGs and the video."""
    import cv2

    from hfbench.drives.expert_drive import drive_spec
    from hfbench.scenarios.envs.highway_tracks import is_highway

    drive_spec(args.scenario)  # ScenarioNotFound before any work
    if args.out is None and args.video is None:
        raise UserError("nothing to write: give --out DIR and/or --video FILE")
    if args.out is not None:  # before any rendering: a file in the way, a read-only folder
        ensure_writable(args.out)
    if args.video is not None:
        ensure_writable(args.video.parent)
    encoder = None
    name = args.encoder
    if args.video is not None:  # check the weights before rendering
        from hfbench.encoders.autoencoder import (
            check_frames,
            default_weights,
            load_encoder,
            read_metadata,
        )

        name = name or default_weights(args.scenario)
        meta = read_metadata(name)
        height, width, _ = meta["input_size"]
        encoder = load_encoder(name, (height, width), meta["latent_size"])
        if is_highway(args.scenario):
            from hfbench.scenarios.highway.top_down_view import latent_view_config

            check_frames(meta, name, latent_view_config(height, width))
        else:
            check_frames(meta, name, None)
    frames = drive_frames(args.scenario, args.frames, args.seed)
    if args.out is not None:
        args.out.mkdir(parents=True, exist_ok=True)
        for k, frame in enumerate(frames):
            if not cv2.imwrite(str(args.out / f"frame_{k:04d}.png"), frame[:, :, ::-1]):
                raise UserError(f"cannot write PNG frames to {args.out}")
        print(f"wrote {len(frames)} frames to {args.out}/")
    if encoder is not None:
        if encoder.image_size != frames.shape[1:3]:
            raise UserError(
                f"encoder {name!r} takes {encoder.image_size} images, frames are "
                f"{frames.shape[1:3]}"
            )
        write_video(args.video, frames, encoder.reconstruct(frames), args.scale)
        print(f"wrote {args.video} ({len(frames)} frames, frame | reconstruction)")
    return 0
