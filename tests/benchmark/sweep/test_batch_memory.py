"""``hfbench run ... --measure-memory FILE``: a real (small) batch built, trained past the
warm-up, its budget-sized arrays written, checkpointed and resumed in a new batch, with the
peak read; nothing is trained to the end and no run file is written."""

from __future__ import annotations

import json

from hfbench.cli.entry import main
from hfbench.sweep import batch_memory

# [MiB] how far the peak may read below a sample: 64 pages of 4 KiB for each of up to 32
# threads (torch's, the env's and Python's), the lag of the kernel's split RSS counters.
RSS_TOLERANCE_MIB = 32 * 64 * 4 / 1024
RUN = ["run", "--scenario", "pendulum", "--seeds", "2", "--steps", "400", "--conditions", "sac"]


def test_the_probe_measures_a_batch_through_save_and_resume(tmp_path, capsys):
    out = tmp_path / "memory.json"
    assert main([*RUN, "--out", str(tmp_path / "runs"), "--measure-memory", str(out)]) == 0
    document = json.loads(out.read_text())
    assert document["runs"] == 2 and document["steps_per_run"] == 400
    assert "new batch resumed from it" in document["rss_mib"]
    # VmHWM (the peak) and VmRSS (the samples) are two counters the kernel updates at
    # different times (RSS is counted per thread in batches of 64 pages, 256 KiB, folded in
    # later): the peak may read below a sample by up to 64 pages a thread.
    assert document["peak_rss_mib"] >= max(document["rss_mib"].values()) - RSS_TOLERANCE_MIB
    # 2 runs x 400 transitions of (4 + 4 + 1 + 1 + 1) floats, plus the executed actions
    assert document["budget_arrays_mib"] * batch_memory.MIB == 2 * 400 * 11 * 4 + 2 * 400 * 4
    assert "peak" in capsys.readouterr().out
    assert not (tmp_path / "runs").exists()


def test_a_sweep_the_batched_trainer_cannot_measure_is_one_line_and_exit_2(tmp_path, capsys):
    out = tmp_path / "m.json"
    for extra in (["--trainer", "sb3"], ["--scenario", "highway_traffic", "--obs", "truth"]):
        code = main([*RUN, *extra, "--measure-memory", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert code == 2 and len(err) == 1 and err[0].startswith("hfbench: error:"), err
    assert not out.exists()
