"""``hfbench leaderboard --format csv`` writes numbers that pandas and spreadsheets read as
numbers: every figure of leaderboard.json, none of the display table's text."""

from __future__ import annotations

import io
import json

import pandas as pd
from pandas.api.types import is_bool_dtype, is_numeric_dtype

from hfbench.cli.entry import main


def test_pandas_reads_the_csv_leaderboard_as_numbers(tiny_sweep, tmp_path, capsys):
    assert main(["leaderboard", str(tiny_sweep), "--format", "csv"]) == 0
    text = capsys.readouterr().out
    assert "±" not in text and "—" not in text
    table = pd.read_csv(io.StringIO(text))
    assert main(["leaderboard", str(tiny_sweep), "--format", "json"]) == 0
    document = json.loads(capsys.readouterr().out)
    assert len(table) == len(document["entries"])
    for column in ("train_return_mean", "train_return_std", "train_return_iqm",
                   "train_return_iqm_ci_low", "train_return_iqm_ci_high",
                   "train_return_improvement_pct", "train_return_welch_p", "eval_return_mean",
                   "expert_steps", "n_seeds", "steps"):  # fmt: skip
        assert is_numeric_dtype(table[column]), (column, table[column].dtype)
    assert is_bool_dtype(table["baseline"])
    for row, entry in zip(table.to_dict("records"), document["entries"], strict=True):
        assert row["condition"] == entry["condition"]
        assert row["train_return_mean"] == entry["train_return"]["mean"]  # full precision
        assert row["baseline"] == (entry["condition"] == "sac")
