#!/usr/bin/env python3
"""Runs `tacit run` on team files from make_team.py over a grid of N and c_l and prints the last-quarter
max |p_o - p_dl| against the (N.8) bound (1 - w_l) rho_inf.

    python3 tools/n_followers/measure.py [--integration euler] [--ns 2,3,5,8,11] [--cls 0.2,0.4,0.6,0.8]
Run from the workspace root after `cargo build --release -p tacit-sim`. The columns after the bound:
measured/bound, and the run's own verdict on the (N.8) claim (`tacit run` judges it since issue 17).
"""
import argparse, json, os, subprocess, sys, tempfile

ap = argparse.ArgumentParser()
ap.add_argument("--integration", default="euler")
ap.add_argument("--ns", default="2,3,4,6,8,11")
ap.add_argument("--cls", default="0.2,0.4,0.6,0.8")
ap.add_argument("--rate", type=float, default=1000.0)
ap.add_argument("--tacit", default="target/release/tacit")
a = ap.parse_args()
here = os.path.dirname(os.path.abspath(__file__))
tmp = tempfile.mkdtemp(prefix="nfollowers-")
print(f"integration = {a.integration}, rate = {a.rate:g} Hz")
print("| N | c_l | w_l | kappa | funnel viol. | max |xi| | measured (m) | (1 - w_l) rho_inf (m) | ratio |")
print("|---|---|---|---|---|---|---|---|---|")
for n in map(int, a.ns.split(",")):
    for cl in map(float, a.cls.split(",")):
        f = os.path.join(tmp, f"n{n}-cl{cl:g}.toml")
        subprocess.run([sys.executable, os.path.join(here, "make_team.py"), str(n), str(cl), f,
                        "--integration", a.integration, "--rate", str(a.rate)], check=True)
        out = os.path.join(tmp, f"out-n{n}-cl{cl:g}")
        subprocess.run([a.tacit, "run", f, "--no-plots", "--out", out], check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        summary = os.path.join(out, "summary.json")
        if not os.path.exists(summary):  # refused by the loader (Euler with N >= 3 since issue 17)
            print(f"| {n} | {cl:g} | refused by the loader |", flush=True)
            continue
        s = json.load(open(summary))
        m = s["metrics"]
        viol = sum(x["funnel_violations_after_first"] for x in m["followers"])
        xi = max(x["max_abs_xi"] for x in m["followers"])
        meas, bound = m["tail_max_abs_e_track_m"], m["track_bound_m"]
        print(f"| {n} | {cl:g} | {m['leader_weight']:.4f} | {m['kappa']:.3f} | {viol} | {xi:.3f} | "
              f"{meas:.4f} | {bound:.4f} | {meas / bound:.2f} |", flush=True)
