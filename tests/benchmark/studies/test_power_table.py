import json
import re
from pathlib import Path

from hfbench.studies.power_table import power_table, seeds_needed

ROOT = Path(__file__).resolve().parents[3]


def test_the_committed_table_is_what_the_module_computes():
    assert json.loads((ROOT / "results/power_table.json").read_text()) == power_table()


def test_seeds_needed_is_the_first_n_that_reaches_the_difference():
    table = {3: 3.0, 4: 2.0, 5: 1.0}
    assert seeds_needed(0.1, 0.2, table) == 4
    assert seeds_needed(0.1, 0.05, table) is None


def test_the_design_notes_quote_the_table():
    notes = (ROOT / "docs/design-notes.md").read_text()
    section = notes[notes.index("## The powered study") :]
    table = power_table()
    quoted_k = re.findall(r"`k\((\d+)\)`\s+(\d+\.\d+)", section)
    assert len(quoted_k) >= 6
    for n, k in quoted_k:
        assert f"{table['k_of_seeds'][n]:.3f}" == k
    quoted_seeds = re.findall(r"(0\.\d\d)\s+→\s+(\d+)", section)
    assert len(quoted_seeds) >= 6
    for c, n in quoted_seeds:
        assert table["seeds_for_target"][c] == int(n)
