"""`tacit.run(..., trace_format=...)` and `Trace.to_arrow()`: trace.parquet beside (or instead of)
trace.csv, read back with the same values, the units as Arrow field metadata."""

import builtins

import numpy as np
import pytest

import tacit
from conftest import A5, B1


def test_trace_format_parquet_writes_trace_parquet_and_no_csv(tmp_path):
    r = tacit.run(A5, duration_s=0.2, out=tmp_path / "a5", trace_format="parquet")
    pq = tmp_path / "a5" / "trace.parquet"
    assert str(pq) in r.files
    assert pq.read_bytes()[:4] == b"PAR1"
    assert not (tmp_path / "a5" / "trace.csv").exists()
    # Read back from trace.parquet: the same trace as a CSV run gives.
    c = tacit.run(A5, duration_s=0.2)
    assert r.trace.columns == c.trace.columns and r.trace.rows == 200
    for name in c.trace.columns:
        np.testing.assert_array_equal(r.trace[name], c.trace[name], err_msg=name)


def test_trace_format_both_writes_both_files(tmp_path):
    r = tacit.run(B1, duration_s=0.1, out=tmp_path / "b1", trace_format="both")
    names = {f.rsplit("/", 1)[-1] for f in r.files}
    assert {"trace.csv", "trace.parquet", "trace.columns.json"} <= names


def test_trace_format_csv_is_the_default(tmp_path):
    r = tacit.run(A5, duration_s=0.1, out=tmp_path / "a5")
    assert (tmp_path / "a5" / "trace.csv").exists()
    assert not (tmp_path / "a5" / "trace.parquet").exists()
    assert r.trace.rows == 100


def test_an_unknown_trace_format_is_refused(tmp_path):
    with pytest.raises(ValueError, match='trace_format: unknown trace format "feather": expected csv, parquet or both'):
        tacit.run(A5, duration_s=0.1, out=tmp_path / "a5", trace_format="feather")
    assert not (tmp_path / "a5").exists()


def test_the_parquet_file_read_by_pyarrow_is_the_trace(tmp_path):
    pq = pytest.importorskip("pyarrow.parquet")
    r = tacit.run(A5, duration_s=0.2, out=tmp_path / "a5", trace_format="parquet")
    table = pq.read_table(tmp_path / "a5" / "trace.parquet")
    assert table.column_names == r.trace.columns
    for name in r.trace.columns:
        np.testing.assert_array_equal(table.column(name).to_numpy(), r.trace[name], err_msg=name)
    f = table.schema.field("F")
    assert f.metadata[b"unit"] == b"N" and f.metadata[b"meaning"] == r.trace.meanings["F"].encode()
    assert str(table.schema.field("status_l").type) == "uint32"


def test_to_arrow_keeps_the_units(a5_short):
    pa = pytest.importorskip("pyarrow")
    t = a5_short.trace.to_arrow()
    assert isinstance(t, pa.Table)
    assert t.column_names == a5_short.trace.columns and t.num_rows == 3000
    assert t.schema.field("F").metadata[b"unit"] == b"N"
    assert t.schema.field("t").metadata[b"unit"] == b"s"
    assert t.schema.field("status_f").type == pa.uint32()
    assert t.schema.field("x_l").type == pa.float64()
    assert t.schema.metadata[b"tacit.kind"] == a5_short.trace.info["kind"].encode()
    np.testing.assert_array_equal(t.column("status_f").to_numpy(), a5_short.trace["status_f"])
    np.testing.assert_array_equal(t.column("F").to_numpy(), a5_short.trace["F"])


def test_to_arrow_without_pyarrow_says_what_to_install(a5_short, monkeypatch):
    real = builtins.__import__

    def no_pyarrow(name, *args, **kwargs):
        if name == "pyarrow" or name.startswith("pyarrow."):
            raise ImportError("No module named 'pyarrow'")
        return real(name, *args, **kwargs)

    monkeypatch.setattr(builtins, "__import__", no_pyarrow)
    with pytest.raises(ImportError, match="Trace.to_arrow needs pyarrow: pip install pyarrow"):
        a5_short.trace.to_arrow()
