"""The wheel-drive identification: the fitted (τ, a) reproduces MuJoCo's step responses, the
forward limit is one traction allows (at most μ·g), and tacit's drive model is the one fitted."""

import math
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import identify_drive  # noqa: E402


def test_the_fit_reproduces_the_steps_and_traction_bounds_the_limit():
    res = identify_drive.identify(u_steps=(0.5, 1.5), r_steps=(1.0, 3.0), duration_s=0.4)
    fwd, yaw = res["forward"], res["yaw"]
    # Within 6% of the command, rms over each response (a pure lag or no model at all is far off:
    # checked below).
    assert fwd["rms"] < 0.06 and yaw["rms"] < 0.06, res
    # A wheel cannot push the robot harder than friction: μ g with μ = 1.
    assert 0.5 < fwd["max_rate"] <= 9.81, fwd
    t, u, _ = identify_drive.measure(1.5, 0.0, 0.4)
    instant = math.sqrt(np.mean(((np.full_like(t, 1.5) - u) / 1.5) ** 2))
    assert instant > 3 * fwd["rms"], (instant, fwd)
    # The plant table is the fit, rounded.
    assert abs(res["plant"]["max_accel_mps2"] - fwd["max_rate"]) < 1e-3


def test_the_model_response_is_tacits_closed_form():
    # A ramp at a until the lag takes over at |v_c − v| = a τ, then the exponential (drive.rs).
    t = np.array([0.0, 0.1, 0.2, 0.3, 0.6])
    v = identify_drive.response(0.02, 5.0, 1.3, t)
    t1 = (1.3 - 5.0 * 0.02) / 5.0  # 0.24 s
    assert v[0] == 0.0 and abs(v[1] - 0.5) < 1e-12 and abs(v[2] - 1.0) < 1e-12
    assert abs(v[3] - (1.3 - 0.1 * math.exp(-(0.3 - t1) / 0.02))) < 1e-12
    assert abs(v[4] - 1.3) < 1e-6
