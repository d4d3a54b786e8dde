"""Replay a session's drive: in a window at real time, or into an mp4."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

import numpy as np

from hfbench.human.display import SessionDisplay
from hfbench.human.recording import read_session
from hfbench.scenarios.common.errors import UserError
from hfbench.scenarios.envs.driving_spec import load_spec, spec_from_net
from hfbench.scenarios.road.centre_line import Road


def road_of(meta: dict[str, Any]) -> Road:
    """The road a session drove on (catalogue scenario or the run's ``--net``)."""
    config = meta.get("config") or {}
    if config.get("net"):
        net = Path(config["net"])
        if not net.is_file():
            raise UserError(f"the session's network {net} is gone")
        return spec_from_net(net, list(config.get("route") or []) or None).road()
    return load_spec(config.get("scenario", meta.get("scenario", ""))).road()


def hud_lines(row: dict[str, Any], episode_return: float, meta: dict[str, Any]) -> list[str]:
    """The HUD of one recorded step."""
    executed = "executed" if row["executed"] else "not executed"
    return [
        f"{row['turn']} ({executed})",
        f"episode {row['episode']}  step {row['episode_step']}",
        f"return {episode_return:.1f}",
        f"device: {meta.get('device_name', '?')}",
        f"signal {row['signal']:+.3f}",
        f"steer {row['steer']:+.3f}",
    ]


def _stop_requested(display: SessionDisplay) -> bool:
    pg = display.pg
    return any(
        e.type == pg.QUIT or (e.type == pg.KEYDOWN and e.key == pg.K_ESCAPE) for e in pg.event.get()
    )


def replay(
    session: Path, video: Path | None = None, camera: bool = True, speed: float = 1.0
) -> int:
    """Draw every step of a session; returns the number of frames.

    Args:
        session: The ``*.session.parquet`` file.
        video: Write an mp4 there (no window); None shows a window at ``speed`` x real time.
        camera: Draw the camera frame too.
        speed: Speed-up of the window replay, > 0 (``Esc`` or closing the window stops it).

    Raises:
        UserError: Not a session, its road cannot be built, or the video cannot be written.
    """
    table, meta = read_session(session)
    rows = table.to_pylist()
    try:
        display = SessionDisplay(road_of(meta), camera=camera, window=video is None)
    except RuntimeError as error:
        raise UserError(f"cannot open a window ({error}); --video writes an mp4 instead") from None
    dt = float(meta["dt"])
    writer = None
    if video is not None:  # H.264, as every video of the suite
        from hfbench.scenarios.render.video import VideoWriter

        try:
            writer = VideoWriter(video, 1.0 / dt)
        except UserError:
            display.close()
            raise
    episode, episode_return = None, 0.0
    try:
        for row in rows:
            if row["episode"] != episode:
                episode, episode_return = row["episode"], 0.0
            episode_return += row["reward"]
            display.draw(
                row["x"],
                row["y"],
                row["heading"],
                np.zeros((0, 4)),
                hud_lines(row, episode_return, meta),
            )
            if writer is not None:
                writer.write(display.frame())
            else:
                time.sleep(dt / speed)
                if _stop_requested(display):
                    break
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    finally:
        display.close()
    if writer is not None:
        writer.finish()
    return len(rows)
