"""trace.parquet read back with independent readers (pyarrow, pandas) against trace.csv.

Runs `tacit run --trace-format both` on short runs of one scenario of each family and checks that
the Parquet file, read by pyarrow and by pandas, has trace.csv's columns in its order and its
values exactly (pandas reads the CSV with its round-trip float parser), typed float64 / uint32, with the
units of trace.columns.json as field metadata and the scenario as file metadata.

The binary: $TACIT_BIN, else target/release/tacit (`cargo build --release -p tacit-sim`).
"""

import json
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from tacit_binary import ROOT, tacit_bin


def run(tmp_path, scenario, duration, every, fmt="both"):
    exe = tacit_bin()
    if not exe.exists():
        pytest.fail(f"no tacit binary at {exe}: run `cargo build --release -p tacit-sim` or set TACIT_BIN")
    out = tmp_path / "out"
    cmd = [str(exe), "run", str(ROOT / scenario), "--trace-format", fmt, "--no-plots"]
    cmd += ["--trace-every", str(every), "--set", f"sim.duration_s={duration}", "--out", str(out)]
    p = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    # A run this short may not reach what its claims ask for (exit 1): its files are written all the same.
    assert p.returncode in (0, 1), p.stdout + p.stderr
    assert not (out / "FAILED").exists(), p.stdout + p.stderr
    return out


def read_csv(path):
    """trace.csv with pandas, every float exactly as its digits say (pandas 3 parses exactly by
    default and deprecates `float_precision`; earlier versions need "round_trip")."""
    if int(pd.__version__.split(".")[0]) >= 3:
        return pd.read_csv(path)
    return pd.read_csv(path, float_precision="round_trip")


@pytest.mark.parametrize(
    "scenario,duration,every,rows",
    [
        ("scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml", 2.0, 1, 2000),
        ("scenarios/manipulator/b1-sinusoid-1d.toml", 1.0, 7, 144),
        ("scenarios/manipulator/b4-three-robots-1d.toml", 0.5, 1, 500),
        ("scenarios/manipulator/b2-planar-transport.toml", 0.5, 3, 168),
    ],
)
def test_parquet_equals_csv(tmp_path, scenario, duration, every, rows):
    out = run(tmp_path, scenario, duration, every)
    csv = read_csv(out / "trace.csv")
    table = pq.read_table(out / "trace.parquet")
    sidecar = json.loads((out / "trace.columns.json").read_text())
    assert table.column_names == list(csv.columns)
    assert table.num_rows == len(csv) == rows
    for k, name in enumerate(csv.columns):
        field = table.schema.field(name)
        described = sidecar["columns"][k]
        assert described["name"] == name
        assert field.metadata[b"unit"].decode() == described["unit"], name
        assert field.metadata[b"meaning"].decode() == described["meaning"], name
        want = pa.uint32() if described["unit"] == "bits" else pa.float64()
        assert field.type == want, name
        np.testing.assert_array_equal(table.column(name).to_numpy(), csv[name].to_numpy(), err_msg=name)
    meta = pq.read_metadata(out / "trace.parquet").metadata
    assert meta[b"tacit.scenario"].decode() == Path(scenario).stem
    assert meta[b"tacit.kind"].decode() == sidecar["kind"]
    assert json.loads(meta[b"tacit.columns"]) == sidecar
    # pandas' own Parquet reader gives the same frame as its CSV reader (dtypes aside).
    df = pd.read_parquet(out / "trace.parquet")
    pd.testing.assert_frame_equal(df, csv, check_dtype=False)


def test_parquet_alone(tmp_path):
    out = run(tmp_path, "scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml", 0.3, 1, fmt="parquet")
    assert not (out / "trace.csv").exists()
    assert pq.read_metadata(out / "trace.parquet").num_rows == 300
    assert "trace.parquet" in (out / ".tacit-outputs").read_text().splitlines()
