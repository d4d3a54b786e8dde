"""Provenance: the commit a run records is the one its process started with."""

from __future__ import annotations

import subprocess

from hfbench.records import provenance


def test_the_commit_is_read_once_per_process(monkeypatch):
    first = provenance.git_commit()
    calls = []
    monkeypatch.setattr(subprocess, "run", lambda *a, **k: calls.append(a) or None)
    assert provenance.git_commit() == first  # a later checkout does not change it
    assert calls == []
