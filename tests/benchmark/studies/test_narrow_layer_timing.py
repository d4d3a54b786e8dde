"""The study behind narrow_linear and heap_memory measures what it says: both of its
processes train, and keeping freed memory removes most page faults."""

import sys

import pytest

from hfbench.studies.narrow_layer_timing import faults_per_update


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="glibc only")
def test_kept_memory_faults_less_than_glibc_defaults():
    kept, defaults = faults_per_update("kept"), faults_per_update("defaults")
    assert kept < 50 < defaults, (kept, defaults)
