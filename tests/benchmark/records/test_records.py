"""Typed run records: the run file round-trips through ``RunRecord`` unchanged."""

from __future__ import annotations

import copy
import json

import jsonschema
import pytest

from hfbench.records.run_record import EpisodeLog, RunRecord, load_records


def _documents(tiny_sweep) -> list[dict]:
    return [json.loads(p.read_text()) for p in sorted((tiny_sweep / "runs").glob("*.json"))]


def test_run_files_round_trip_unchanged(tiny_sweep):
    documents = _documents(tiny_sweep)
    assert documents
    for document in documents:
        record = RunRecord.from_dict(document)
        assert record.to_dict() == document
        assert record.config.run_id() == record.run_id
        assert record.summary.episodes == len(record.episodes.returns)


def test_unknown_keys_are_kept(tiny_sweep):
    document = {**_documents(tiny_sweep)[0], "written_by_a_newer_hfbench": [1, 2]}
    record = RunRecord.from_dict(document)
    assert record.extras == {"written_by_a_newer_hfbench": [1, 2]}
    assert record.to_dict()["written_by_a_newer_hfbench"] == [1, 2]


def test_policy_file_is_read_and_absent_means_none(tiny_sweep):
    document = _documents(tiny_sweep)[0]
    assert RunRecord.from_dict(document).policy_file == document["policy_file"]
    del document["policy_file"]  # a run file written before policies were saved
    assert RunRecord.from_dict(document).policy_file is None


def test_a_broken_document_is_refused(tiny_sweep):
    document = copy.deepcopy(_documents(tiny_sweep)[0])
    document["summary"]["expert_steps"] = -1
    with pytest.raises(jsonschema.ValidationError):
        RunRecord.from_dict(document)
    del document["episodes"]
    with pytest.raises(jsonschema.ValidationError):
        RunRecord.from_dict(document)


def test_load_records_reads_the_sweep(tiny_sweep):
    records = load_records([tiny_sweep])
    assert sorted(r.run_id for r in records) == sorted(d["run_id"] for d in _documents(tiny_sweep))


def test_episode_end_steps():
    log = EpisodeLog(returns=[1.0, 2.0], lengths=[10, 5], start_steps=[0, 10])
    assert log.end_steps() == [10, 15]
