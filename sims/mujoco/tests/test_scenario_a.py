"""Scenario A on MuJoCo: the follower's funnel and the contact hold with the unchanged controllers
(a few seconds of each file, and A5-1khz's every claim over its whole run), and the trace has
`tacit run`'s columns."""

import csv
import json
import math
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(HERE.parent))

import scenario_a  # noqa: E402


def claims(r):
    return {c["claim"]: c for c in r.summary["claims"]}


def funnel(r):
    return next(c for c in r.summary["claims"] if "Theorem 2.1" in c["claim"])


@pytest.mark.parametrize(
    "name", ["a5-closed-loop-backward-pos-1khz", "a1-follower-manoeuvres-1khz", "a5-closed-loop-backward-pos-robot"]
)
def test_funnel_and_contact_hold_on_mujoco(name):
    r = scenario_a.run(str(ROOT / "scenarios/mobile" / f"{name}.toml"), scenario_a.Options(duration_s=4.0))
    assert r.summary["steps"] == 4000
    f = funnel(r)
    assert f["holds"], f
    assert r.summary["funnel_violations_after_first"] == 0
    assert r.summary["max_compression_m"] <= 0.1
    # Every sample's force error inside (0, ρ_f), recomputed from the rows.
    col = {c: i for i, c in enumerate(scenario_a.COLUMNS)}
    fd = 10.0
    for row in r.rows[1:]:
        e = row[col["F"]] - fd
        assert 0 < e < row[col["rho_f"]], row
        assert abs(row[col["T"]]) < row[col["rho_tau"]], row
    # The follower reads only F and T; its status is Running (mode 1 in the high half-word) throughout.
    assert all(row[col["status_f"]] >> 16 == 1 for row in r.rows[1:]), {row[col["status_f"]] for row in r.rows}


def test_the_closed_loop_converges_on_mujoco():
    """A5-1khz over its whole 40 s: every claim tacit judges for it holds on MuJoCo too."""
    r = scenario_a.run(str(ROOT / "scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml"), scenario_a.Options())
    bad = [c for c in r.summary["claims"] if not c["holds"]]
    assert not bad, bad
    names = " ".join(claims(r))
    assert "z₁ converges" in names and "θ and φ_l converge" in names
    # The wheels slip only while the start's step command spins them up; after that they roll.
    slip = r.summary["wheel_slip"]
    assert slip["max_mps"] > 0.1, slip
    assert slip["max_after_1s_mps"] < scenario_a.SLIP_MPS, slip


def test_a8_tracks_its_reference_on_mujoco():
    """A8 over its whole 40 s: the tracking leader takes out the 0.738 m it starts off its reference (the
    reference at t = 0 as tacit computes it) and keeps the formation within 2 cm and 0.03 rad over the
    last half, on wheels."""
    r = scenario_a.run(str(ROOT / "scenarios/mobile/a8-closed-loop-tracking.toml"), scenario_a.Options())
    bad = [c for c in r.summary["claims"] if not c["holds"]]
    assert not bad, bad
    t = r.summary["tracking"]
    assert abs(t["initial_position_error_m"] - 0.738) < 5e-4, t
    assert 0 < t["tail_max_position_error_m"] < 0.02 and 0 < t["tail_max_abs_heading_error_rad"] < 0.03, t
    assert any(c["claim"].startswith("over the last half the formation tracks") for c in r.summary["claims"])


def test_the_reference_is_the_tracking_leaders():
    """sine_reference against TrackingParams::reference's closed form at a few instants."""
    lp = {"speed_x_mps": 0.2, "reverse": False, "start_x_m": -5.0, "start_y_m": 0.0, "amplitude_m": 0.5,
          "wavelength_m": 6.0}
    assert scenario_a.sine_reference(lp, 0.0) == pytest.approx((-5.0, 0.0, math.atan(0.5 * 2 * math.pi / 6)))
    # A quarter wavelength on (7.5 s at 0.2 m/s): the crest, heading 0.
    assert scenario_a.sine_reference(lp, 7.5) == pytest.approx((-3.5, 0.5, 0.0), abs=1e-12)
    back = dict(lp, reverse=True)
    assert scenario_a.sine_reference(back, 7.5) == pytest.approx((-6.5, -0.5, 0.0), abs=1e-12)


def test_trace_has_tacit_runs_columns(tmp_path):
    out = tmp_path / "a5"
    rc = scenario_a.main([str(ROOT / "scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml"), "--seconds", "0.5",
                          "--out", str(out)])
    summary = json.loads((out / "summary.json").read_text())
    # Half a second is too short to settle: the exit status says whether every claim held.
    assert rc == (0 if all(c["holds"] for c in summary["claims"]) else 1)
    assert summary["funnel_violations_after_first"] == 0
    with open(out / "trace.csv") as f:
        header = next(csv.reader(f))
    assert header == ["t", "x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f", "theta", "L", "phi_l", "phi_f", "F",
                      "T", "u_l", "r_l", "u_f", "r_f", "xi_f", "xi_tau", "rho_f", "rho_tau", "status_l", "status_f"]
