"""Runs from Python: the trace as NumPy columns, checked against the run's own summary."""

import json
import threading
import time

import numpy as np
import pytest

import tacit
from conftest import A5, B1, SCENARIOS


def test_the_trace_has_a_row_per_tick(a5_short):
    r = a5_short
    assert r.summary["scenario"] == "a5-closed-loop-backward-pos-1khz"
    assert r.summary["link"] == "inproc"
    assert r.summary["steps"] == 3000
    tr = r.trace
    assert tr.columns[:3] == ["t", "x_l", "y_l"]
    assert "F" in tr and "rho_f" in tr
    for c in tr.columns:
        assert tr[c].dtype == np.float64 and tr[c].shape == (3000,)
    np.testing.assert_array_equal(tr["t"], np.arange(3000) / 1000.0)
    assert tr.to_numpy().shape == (3000, len(tr.columns))
    np.testing.assert_array_equal(tr.to_numpy()[:, tr.columns.index("F")], tr["F"])


def test_the_funnel_holds_on_every_row_after_the_first(a5_short):
    r = a5_short
    tr = r.trace
    f_d = tacit.load(A5).follower_params["force_desired_n"]
    e = tr["F"] - f_d
    # The summary says the funnel held after the first sample ...
    assert r.summary["funnel_violations_after_first"] == 0
    claims = [c for c in r.summary["claims"] if "0 < F − F_d < ρ_f" in c["claim"]]
    assert claims and all(c["holds"] for c in claims)
    # ... and the trace agrees, row by row: 0 < F − F_d < ρ_f (so |F − F_d| < ρ_f) and |T| < ρ_τ.
    assert np.all(np.abs(e[1:]) < tr["rho_f"][1:])
    assert np.all((e[1:] > 0) & (e[1:] < tr["rho_f"][1:]))
    assert np.all(np.abs(tr["T"][1:]) < tr["rho_tau"][1:])
    # The summary's own count of rows outside, recomputed from the trace.
    outside = ~((e > 0) & (e < tr["rho_f"]) & (np.abs(tr["T"]) < tr["rho_tau"]))
    assert int(outside.sum()) == r.summary["funnel_violations"]
    assert r.summary["metrics"]["min_funnel_margin"] == pytest.approx(
        float(np.min(1 - np.maximum(np.abs(tr["xi_f"]), np.abs(tr["xi_tau"])))), rel=1e-6
    )


def test_the_status_words_say_running(a5_short):
    tr = a5_short.trace
    running = tacit.MODES["Running"] << 16
    assert np.all(tr["status_f"].astype(np.int64) >> 16 == running >> 16)


def test_trace_every_keeps_every_nth_tick_and_the_last():
    r = tacit.run(A5, duration_s=1.0, trace_every=64)
    t = r.trace["t"]
    expected = sorted(set(range(0, 1000, 64)) | {999})
    np.testing.assert_array_equal(t, np.array(expected) / 1000.0)
    assert r.summary["steps"] == 1000


def test_the_bytes_link_gives_the_same_run(a5_short):
    b = tacit.run(A5, link="bytes", duration_s=3.0)
    assert b.summary["link"] == "bytes"
    for c in a5_short.trace.columns:
        np.testing.assert_array_equal(b.trace[c], a5_short.trace[c], err_msg=c)


def test_out_keeps_the_files(tmp_path):
    r = tacit.run(tacit.load(A5), duration_s=0.5, out=tmp_path / "a5", plots=True)
    names = {p.rsplit("/", 1)[-1] for p in r.files}
    assert {"trace.csv", "summary.json", "funnels.png"} <= names
    assert json.loads((tmp_path / "a5" / "summary.json").read_text()) == r.summary


def test_a_duration_the_file_cannot_take_is_refused():
    with pytest.raises(tacit.ScenarioError, match="duration_s"):
        tacit.run(A5, duration_s=0.0)
    with pytest.raises(ValueError, match="trace_every"):
        tacit.run(A5, duration_s=0.1, trace_every=0)
    with pytest.raises(ValueError, match="`qemu`"):
        tacit.run(A5, link="qemu")
    with pytest.raises(TypeError):
        tacit.run(42)


def test_a_run_whose_claims_fail_returns_failed():
    # A5's claims judge the end of the run: 0.5 s does not reach the goal.
    r = tacit.run(A5, duration_s=0.5)
    assert r.status == "failed" and not r.ok
    assert r.failures and all(isinstance(f, str) for f in r.failures)


@pytest.mark.parametrize(
    "path,column",
    [
        (B1, "p_o"),
        (SCENARIOS / "manipulator" / "b4-three-robots-1d.toml", "p_o"),
        (SCENARIOS / "manipulator" / "b2-planar-transport.toml", "t"),
    ],
)
def test_scenario_b_runs(path, column):
    r = tacit.run(path, duration_s=0.2)
    assert r.summary["steps"] == 200
    assert r.trace.rows == 200
    assert column in r.trace
    assert np.all(np.isfinite(r.trace[column]))


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    r = tacit.run(A5, duration_s=0.1)
    df = r.trace.to_pandas()
    assert isinstance(df, pd.DataFrame)
    # Indexed by the time, the other columns in the file's order.
    assert df.index.name == "t" and list(df.columns) == r.trace.columns[1:] and len(df) == 100
    assert np.array_equal(df.index.to_numpy(), r.trace["t"])
    flat = r.trace.to_pandas(index=None)
    assert list(flat.columns) == r.trace.columns


def test_to_polars():
    pl = pytest.importorskip("polars")
    r = tacit.run(A5, duration_s=0.1)
    df = r.trace.to_polars()
    assert isinstance(df, pl.DataFrame)
    assert df.columns == r.trace.columns and df.height == 100


def test_the_gil_is_released_during_a_run():
    # While a run of 800 000 ticks (A5 at 20 kHz for 40 s) goes on in a thread, this one keeps running
    # Python: its beats fall inside the run's span. (At 5 s the run, its trace thinned to 1,000 rows
    # per simulated second, lasted 25 ms: too short a span to see beats in.)
    span = {}

    def work():
        span["start"] = time.perf_counter()
        tacit.run(SCENARIOS / "mobile" / "a5-closed-loop-backward-pos.toml", duration_s=40.0)
        span["end"] = time.perf_counter()

    t = threading.Thread(target=work)
    t.start()
    beats = []
    while t.is_alive():
        beats.append(time.perf_counter())
        time.sleep(0.001)
    t.join()
    during = [b for b in beats if span["start"] + 0.01 < b < span["end"] - 0.01]
    assert len(during) >= 5, (span, len(beats))


def test_an_output_folder_that_cannot_be_made_is_a_run_error(tmp_path):
    blocker = tmp_path / "a-file"
    blocker.write_text("not a folder")
    with pytest.raises(tacit.RunError, match="cannot create"):
        tacit.run(A5, duration_s=0.1, out=blocker / "run")


def test_the_trace_knows_its_units(a5_short):
    tr = a5_short.trace
    assert set(tr.units) == set(tr.columns)
    assert tr.units["F"] == "N" and tr.units["t"] == "s"
    assert tr.meanings["F"]


def test_mcap_is_kept_in_out(tmp_path):
    r = tacit.run(A5, duration_s=0.2, out=tmp_path / "a5", mcap=True)
    mcap = tmp_path / "a5" / "trace.mcap"
    assert str(mcap) in r.files
    assert mcap.read_bytes()[:8] == b"\x89MCAP0\r\n"
