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


def test_the_pushes_find_the_mass_and_yaw_inertia_of_the_robots_body():
    # The robot of scenario_a.py: a 10 kg base 0.44 × 0.24 m, wheels of 0.5 kg at ±0.15 m, casters of
    # 0.05 kg; MuJoCo's own sum of its bodies' masses. The push acts at the bar's height, so part of it
    # shifts the wheels' load rather than accelerating the body: the fit may be lighter than the
    # bodies, never heavier, and never of another order.
    res = identify_drive.identify(u_steps=(0.5, 1.5), r_steps=(1.0, 3.0), duration_s=0.4)
    mass, inertia = res["plant"]["robot_mass_kg"], res["plant"]["robot_yaw_inertia_kgm2"]
    bodies = 10.0 + 2 * 0.5 + 2 * 0.05
    assert 0.75 * bodies < mass < 1.05 * bodies, (mass, bodies)
    hx, hy = 0.22, 0.12
    yaw = 10.0 * ((2 * hx) ** 2 + (2 * hy) ** 2) / 12 + 2 * 0.5 * 0.15**2 + 2 * 0.05 * (hx - 0.03) ** 2
    assert 0.7 * yaw < inertia < 1.3 * yaw, (inertia, yaw)
