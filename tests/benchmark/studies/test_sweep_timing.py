"""The side-by-side sweep timing: the baseline's package imports from its own files only."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from hfbench.studies import sweep_timing


def test_the_baseline_package_is_the_baseline_commits_code(tmp_path: Path) -> None:
    site = sweep_timing.baseline_package(tmp_path)
    if site is None:
        pytest.skip("not a git checkout holding BASELINE_COMMIT")
    code = (
        "import hfbench.trainer_perf as p, hfbench.scenarios.road as r, pathlib; "
        "print(pathlib.Path(p.__file__).resolve()); print(pathlib.Path(r.__file__).resolve())"
    )
    env = {**os.environ, "PYTHONPATH": str(site)}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
    )
    for line in out.stdout.split():
        assert Path(line).is_relative_to(tmp_path.resolve()), line
