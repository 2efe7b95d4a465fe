#!/usr/bin/env python3
"""Writes a one-coordinate team scenario (docs/n-followers.md): one leader and N - 1 followers with
equal shares, otherwise B4's bodies, impedance and estimator.

    python3 tools/n_followers/make_team.py N C_L OUT.toml [--integration euler|taylor2] [--duration S]
"""
import argparse

ap = argparse.ArgumentParser()
ap.add_argument("robots", type=int)
ap.add_argument("leader_share", type=float)
ap.add_argument("out")
ap.add_argument("--integration", default="euler")
ap.add_argument("--duration", type=float, default=60.0)
ap.add_argument("--rate", type=float, default=1000.0)
ap.add_argument("--rho-inf", type=float, default=0.01)
a = ap.parse_args()
n, cl = a.robots, a.leader_share
nf = n - 1
cf = (1.0 - cl) / nf
offsets = [0.5] + [(-0.5 + 0.75 * k / max(nf - 1, 1)) for k in range(nf)]


def imp(share, offset):
    return f"""robot_mass_kg = 1.5
object_mass_kg = 1.0
gravity_mps2 = 0.0
load_share = {share!r}
internal_force_n = 0.0
damping_per_s = 1.0
stiffness_per_s2 = 10.0
target_inertia_kg = 1.0
grasp_offset_m = {offset!r}
force_range_n = 1000.0
position_range_m = 100.0
velocity_range_mps = 10.0
"""


# The last follower takes what rounding leaves, so the shares sum to 1 in f64.
shares = [cf] * nf
shares[-1] = 1.0 - cl - cf * (nf - 1)
out = f"""kind = "manipulator-1d-team"
name = "team-n{n}-cl{cl:g}"
description = "N = {n}, c_l = {cl:g}, equal follower shares, B4's bodies and estimator"

[sim]
control_rate_hz = {a.rate!r}
duration_s = {a.duration!r}
substeps = 1

[plant]
object_mass_kg = 1.0
gravity_mps2 = 0.0
robot_mass_kg = {[1.5] * n}
grasp_offset_m = {offsets}

[initial]
object_position_m = 0.0
object_velocity_mps = 0.0

[leader.impedance]
{imp(cl, 0.5)}
[leader.trajectory]
offset_m = 0.0
velocity_mps = 0.0
amplitude_m = 0.5
frequency_hz = 0.1
"""
for k in range(nf):
    out += f"""
[[follower]]
[follower.impedance]
{imp(shares[k], offsets[k + 1])}
[follower.estimator]
kind = "ppc"
rho0_m = 0.5
rho_inf_m = {a.rho_inf!r}
decay_per_s = 1.0
gain_mps = 0.5
integration = "{a.integration}"
"""
open(a.out, "w").write(out)
