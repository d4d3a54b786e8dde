"""A real human in the loop: input devices as feedback sources, real-time sessions, session
recordings, replay, and the calibration of a simulated twin.

Layering: this package reads ``hfbench.scenarios`` (the env, roads) and ``hfbench.oracles``
(channels, encodings, oracles), never the benchmark layer; the benchmark layer plugs a
``HumanSession`` into a run.
"""

import os

# pygame greets on stdout at import; the CLI's stdout is for its own output.
os.environ.setdefault("PYGAME_HIDE_SUPPORT_PROMPT", "1")
