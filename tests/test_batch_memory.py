"""The batch-memory probe: a real (small) batch built, trained past the warm-up, its
budget-sized arrays written, checkpointed and resumed in a new batch, with the peak read."""

from __future__ import annotations

import json

from hfbench import batch_memory


def test_the_probe_measures_a_batch_through_save_and_resume(tmp_path, capsys):
    out = tmp_path / "memory.json"
    argv = ["--json", str(out), "--train-steps", "120"]
    argv += ["--scenario", "pendulum", "--seeds", "2", "--steps", "400", "--conditions", "sac"]
    assert batch_memory.main(argv) == 0
    document = json.loads(out.read_text())
    assert document["runs"] == 2 and document["steps_per_run"] == 400
    assert "new batch resumed from it" in document["rss_mib"]
    assert document["peak_rss_mib"] >= max(document["rss_mib"].values())
    # 2 runs x 400 transitions of (4 + 4 + 1 + 1 + 1) floats, plus the executed actions
    assert document["budget_arrays_mib"] * batch_memory.MIB == 2 * 400 * 11 * 4 + 2 * 400 * 4
    assert "peak" in capsys.readouterr().out


def test_a_bad_sweep_is_one_line_and_exit_2(tmp_path, capsys):
    code = batch_memory.main(
        ["--json", str(tmp_path / "m.json"), "--scenario", "pendulum", "--obs", "latent"]
    )
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and err[0].startswith("hfbench: error:")
    assert not (tmp_path / "m.json").exists()
