"""The equivalence verdict of the two trainers: it passes on equal samples and fails on a
shifted one, and the report shows it."""

from __future__ import annotations

import json

import numpy as np

from hfbench.report.markdown import _trainer_equivalence
from hfbench.studies import trainer_equivalence as te


def _document(shift: float) -> dict:
    rng = np.random.default_rng(3)
    reference = list(500 + 40 * rng.standard_normal(10))
    batched = [x * shift for x in 500 + 40 * rng.standard_normal(10)]
    entry = {t: te.scores_entry(batched) for t in te.TRAINERS if t != te.REFERENCE}
    entry[te.REFERENCE] = te.scores_entry(reference)
    entry["against_" + te.REFERENCE] = {
        t: te.compare(batched, reference) for t in te.TRAINERS if t != te.REFERENCE
    }
    studies = {"pendulum": {"command": "...", "conditions": {"sac": entry}}}
    verdicts = [v["passes"] for v in entry["against_" + te.REFERENCE].values()]
    return {
        "command": "python -m hfbench.studies.trainer_equivalence --seeds 10",
        "studies": studies,
        "complete": True,
        "all_pass": all(verdicts),
    }


def test_equal_samples_pass_and_a_shift_of_a_quarter_fails():
    assert _document(1.0)["all_pass"]
    shifted = _document(1.25)
    assert not shifted["all_pass"]
    comparison = shifted["studies"]["pendulum"]["conditions"]["sac"]["against_sb3"]
    assert all(c["mann_whitney_p"] < 0.05 and c["relative_gap"] > 0.15 for c in comparison.values())


def test_the_report_has_the_section_where_the_folder_holds_the_json(tmp_path):
    assert _trainer_equivalence(tmp_path) == []
    (tmp_path / te.JSON_FILE).write_text(json.dumps(_document(1.25)))
    text = "\n".join(_trainer_equivalence(tmp_path))
    assert "| pendulum | sac | 10 |" in text and "**no**" in text
    assert "some comparison fails" in text


def test_each_study_is_compared_at_the_seeds_every_trainer_has():
    """A study rerun at more seeds is compared at those; one a trainer lacks is incomplete."""
    from pathlib import Path

    loaded = te.load_study_runs(Path(__file__).parents[3] / "results" / "trainer-equivalence")
    curvy, pendulum = loaded["curvy_loop-truth"], loaded["pendulum"]
    for trainer in te.TRAINERS:  # the pendulum at the protocol's seeds, curvy_loop at twice that
        pendulum[trainer] = {c: r[: te.PROTOCOL_SEEDS] for c, r in pendulum[trainer].items()}
        curvy[trainer] = {c: (r + r)[: 2 * te.PROTOCOL_SEEDS] for c, r in curvy[trainer].items()}
    document = te.summarise(loaded, te.PROTOCOL_SEEDS)
    assert document["studies"]["pendulum"]["seeds"] == te.PROTOCOL_SEEDS
    assert document["studies"]["curvy_loop-truth"]["seeds"] == 2 * te.PROTOCOL_SEEDS
    assert f"--only curvy_loop-truth --seeds {2 * te.PROTOCOL_SEEDS}" in document["command"]
    assert "--only pendulum" not in document["command"]
    assert document["complete"]

    curvy["batched-fp32"] = {c: runs[:5] for c, runs in curvy["batched-fp32"].items()}
    document = te.summarise(loaded, te.PROTOCOL_SEEDS)
    study = document["studies"]["curvy_loop-truth"]
    assert not document["complete"] and not document["all_pass"]
    assert set(study["conditions"]["sac"]["against_sb3"]) == {"batched-bf16"}
