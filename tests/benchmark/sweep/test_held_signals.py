"""A stop signal that arrives while a checkpoint is written waits for the write, then stops."""

from __future__ import annotations

import io
import os
import signal

import pytest
import torch

from hfbench.records.held_signals import stop_signals_held


class Stopped(Exception):
    pass


def _raise(signum, frame):
    raise Stopped(signum)


@pytest.mark.parametrize("signum", [signal.SIGTERM, signal.SIGINT])
def test_the_signal_is_delivered_after_the_write_not_inside_it(signum):
    previous = signal.signal(signum, _raise)
    buffer = io.BytesIO()
    try:
        with pytest.raises(Stopped):
            with stop_signals_held():
                os.kill(os.getpid(), signum)
                torch.save({"weights": torch.zeros(100_000)}, buffer)  # not cut in half
            pytest.fail("the held signal must arrive as the block ends")
    finally:
        signal.signal(signum, previous)
    buffer.seek(0)
    assert torch.load(buffer)["weights"].shape == (100_000,)
