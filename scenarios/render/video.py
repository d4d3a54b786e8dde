"""The suite's one video writer: every mp4 it writes (``watch``, ``render``, ``drive
--video``, ``human replay``) is H.264 in yuv420p, which browsers play (the HTML report
embeds videos), written through imageio-ffmpeg (the ffmpeg it ships as a wheel).

A video appears complete or not at all: frames stream to a temp file beside the target,
renamed to it by ``finish`` (``abort``, or leaving a ``with`` block by an exception,
deletes the temp file).
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Generator
from pathlib import Path
from types import TracebackType

import numpy as np

from hfbench.scenarios.common.atomic_file import default_file_mode
from hfbench.scenarios.common.errors import UserError

VIDEO_CODEC = "libx264"  # H.264
PIXEL_FORMAT = "yuv420p"  # what browsers decode
MACRO_BLOCK = 16  # [px] frames are padded to a multiple of this (H.264 macroblocks)


class VideoWriter:
    """Streams RGB frames (H, W, 3) uint8 into an H.264 mp4.

    Args:
        path: The mp4 to write.
        fps: Frames per second [1/s], > 0.

    Raises:
        UserError: The folder cannot be written.
    """

    def __init__(self, path: Path, fps: float) -> None:
        self.path = path
        self.fps = float(fps)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            fd, temp = tempfile.mkstemp(
                dir=path.parent, prefix=f".{path.stem}.", suffix=f".partial{path.suffix or '.mp4'}"
            )
            os.close(fd)
        except OSError as error:
            raise UserError(f"cannot write video {path}: {error.strerror}") from None
        self.temp = Path(temp)
        self._writer: Generator[None, np.ndarray | None, None] | None = None
        self.frames = 0
        """Frames written so far."""

    def write(self, frame: np.ndarray) -> None:
        """Append one RGB frame; every frame must have the first one's size."""
        import imageio_ffmpeg

        if self._writer is None:
            h, w = frame.shape[:2]
            self._writer = imageio_ffmpeg.write_frames(
                str(self.temp),
                (w, h),
                fps=self.fps,
                codec=VIDEO_CODEC,
                pix_fmt_out=PIXEL_FORMAT,
                macro_block_size=MACRO_BLOCK,
                output_params=["-f", "mp4"],
                ffmpeg_log_level="error",
            )
            self._writer.send(None)  # start the generator
        self._writer.send(np.ascontiguousarray(frame, dtype=np.uint8))
        self.frames += 1

    def finish(self) -> None:
        """Close the stream and put the video in place."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        os.chmod(self.temp, default_file_mode())
        os.replace(self.temp, self.path)

    def abort(self) -> None:
        """Close the stream and delete what was written."""
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        self.temp.unlink(missing_ok=True)

    def __enter__(self) -> VideoWriter:
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        traceback: TracebackType | None,
    ) -> None:
        if kind is None:
            self.finish()
        else:
            self.abort()
