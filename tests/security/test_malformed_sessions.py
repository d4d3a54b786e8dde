"""A session recording may come from someone else: one whose metadata is not strict JSON
(a number that overflows, an integer beyond 64 bits, more than 64 levels of nesting), is no
JSON object, or whose columns are not a session's is refused in one line, exit 2, by
``hfbench human replay`` and ``hfbench human calibrate``."""

from __future__ import annotations

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from hfbench.cli.entry import main
from hfbench.human.recording import META_KEY, SCHEMA, SESSION_FORMAT, read_session


def _session(path, meta: bytes, schema: pa.Schema = SCHEMA) -> None:
    table = pa.table({f.name: pa.array([], type=f.type) for f in schema}, schema=schema)
    pq.write_table(table.replace_schema_metadata({META_KEY: meta}), path)


def test_a_well_formed_empty_session_reads(tmp_path):
    path = tmp_path / "ok.session.parquet"
    _session(path, b'{"format": %d}' % SESSION_FORMAT)
    table, meta = read_session(path)
    assert table.num_rows == 0 and meta == {"format": SESSION_FORMAT}


@pytest.mark.parametrize(
    ("meta", "schema", "needle"),
    [
        (b"{not json", SCHEMA, "metadata is not JSON"),
        (b'{"format": NaN}', SCHEMA, "metadata is not JSON"),
        (b"[" * 200_000 + b"]" * 200_000, SCHEMA, "metadata is not JSON"),
        (b'{"format": 1, "rate": 1e400}', SCHEMA, "metadata is not JSON"),
        (b'{"format": 1, "rows": ' + b"9" * 40 + b"}", SCHEMA, "metadata is not JSON"),
        (b"[" * 100 + b"]" * 100, SCHEMA, "metadata is not JSON"),
        (b"[1, 2]", SCHEMA, "no JSON object"),
        (b'{"format": 1}', pa.schema([("step", pa.int64())]), "columns differ"),
        (
            b'{"format": 1}',
            pa.schema([("step", pa.float64()), *list(SCHEMA)[1:]]),
            "columns differ",
        ),
    ],
    ids=[
        "broken",
        "nan",
        "deep",
        "overflow",
        "huge-int",
        "nested-100",
        "array",
        "one-column",
        "wrong-type",
    ],
)
@pytest.mark.parametrize("command", ["replay", "calibrate"])
def test_a_crafted_session_is_one_line_and_exit_2(tmp_path, capsys, meta, schema, needle, command):
    path = tmp_path / "crafted.session.parquet"
    _session(path, meta, schema)
    argv = ["human", command, str(path)]
    if command == "calibrate":
        argv += ["--out", str(tmp_path / "twin.toml")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("hfbench: error:") and needle in err[0], err
    assert not (tmp_path / "twin.toml").exists()
