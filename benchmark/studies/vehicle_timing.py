"""What the vehicle models cost per 0.1 s step, measured side by side in one process.

``python -m hfbench.studies.vehicle_timing [FILE]`` writes the figures behind
docs/design-notes.md, "The friction-limited car": CommonRoad's ST and STD derivative calls
(commonroad-vehicle-models, a test dependency), the suite's single track and kinematic
bicycle per control step, and the truth-mode env step on both cars.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from hfbench.records.provenance import provenance
from hfbench.studies.study_output import write_result

REPEATS = 3  # best of: the machine is shared


def _microseconds(call: Callable[[], object], n: int) -> float:
    """Best-of-``REPEATS`` mean time of ``call`` [µs]."""
    best = float("inf")
    for _ in range(REPEATS):
        start = time.perf_counter()
        for _ in range(n):
            call()
        best = min(best, (time.perf_counter() - start) / n * 1e6)
    return best


def _env_step(vehicle: str, n: int) -> float:
    """Truth-mode env step of ``curvy_loop`` with a zero action, resets included [µs]."""
    from hfbench.scenarios.envs.driving_env import DrivingConfig, DrivingEnv

    env = DrivingEnv("curvy_loop", DrivingConfig(obs="truth", vehicle=vehicle))
    env.reset(seed=0)
    action = np.zeros(2, dtype=np.float32)

    def one() -> None:
        _, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            env.reset()

    value = _microseconds(one, n)
    env.close()
    return value


def measure(n: int = 2000) -> dict[str, Any]:
    """Every figure [µs per call or step] with its description."""
    from vehiclemodels.init_std import init_std
    from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
    from vehiclemodels.vehicle_dynamics_st import vehicle_dynamics_st
    from vehiclemodels.vehicle_dynamics_std import vehicle_dynamics_std

    from hfbench.scenarios.vehicle import kinematic_bicycle, single_track

    cr = parameters_vehicle2()
    st_state = [0.0, 0.0, 0.02, 10.0, 0.0, 0.0, 0.0]
    std_state = init_std(st_state, cr)
    params = single_track.SingleTrackParams()
    state = single_track.SingleTrackState(vx=10.0)
    bicycle = kinematic_bicycle.BicycleParams()
    figures = {
        "commonroad_st_derivative_us": _microseconds(
            lambda: vehicle_dynamics_st(st_state, [0.0, 0.0], cr), n
        ),
        "commonroad_std_derivative_us": _microseconds(
            lambda: vehicle_dynamics_std(std_state, [0.0, 0.0], cr), n
        ),
        "single_track_step_us": _microseconds(
            lambda: single_track.step(params, state, 0.05, 0.2, 1.0), n
        ),
        "kinematic_bicycle_step_us": _microseconds(
            lambda: kinematic_bicycle.step(bicycle, 0.0, 0.0, 0.0, 10.0, 0.05, 0.2, 0.0), n
        ),
        "env_truth_step_dynamic_us": _env_step("dynamic", n),
        "env_truth_step_kinematic_us": _env_step("kinematic", n),
    }
    return {
        "what": "Cost of the vehicle models per call or per 0.1 s step [µs], best of "
        f"{REPEATS} repeats of {n} calls, one process, measured side by side",
        "single_track_substeps": params.substeps,
        "figures": figures,
        **provenance(),
    }


def main(argv: list[str]) -> int:
    """Measure and write FILE (default: print)."""
    return write_result(measure(), argv)


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
