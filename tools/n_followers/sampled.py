#!/usr/bin/env python3
"""An f64 simulation of one leader and N - 1 followers, written from docs/n-followers.md and the thesis
(3.5), (3.8), (3.10)-(3.14), (3.18)-(3.19), not from host-sim/src/one_d/team/.

Two plants:
  * "sampled": B4's rigid chain at 1/dt with a zero-order hold, each wrist force measured at the sample
    under the previous command (what tacit simulates);
  * "continuous": the ideal closed loop (N.3) p''_o = sum_i w_i a_i with the estimator ODE, integrated
    with RK4 at dt/10 (what the derivation assumes).
The followers are identical (docs §4), so one estimate stands for all of them.

    python3 tools/n_followers/sampled.py N C_L [--law euler|taylor2] [--plant sampled|continuous] [--f32]
prints the last-quarter max |p_o - p_dl|, max |xi| and the (N.8) bound.
"""
import argparse, math, struct


def f32(x):
    return struct.unpack("f", struct.pack("f", x))[0]

B4 = dict(m_o=1.0, m_i=1.5, m_t=1.0, D=1.0, K=10.0, A=0.5, f=0.1, rho0=0.5, rho_inf=0.01, lam=1.0, k=0.5)


def T(x):
    return math.log((1 + x) / (1 - x))


def rho(t, p):
    d = math.exp(-p["lam"] * t)
    return (p["rho0"] - p["rho_inf"]) * d + p["rho_inf"], -p["lam"] * (p["rho0"] - p["rho_inf"]) * d


def leader_traj(t, p):
    w = 2 * math.pi * p["f"]
    return p["A"] * math.sin(w * t), p["A"] * w * math.cos(w * t), -p["A"] * w * w * math.sin(w * t)


def weights(n, cl, p):
    r = p["m_o"] / p["m_t"]
    cf = (1 - cl) / (n - 1)
    wl = (1 + r * cl) / (n + r)
    wf = (1 + r * cf) / (n + r)
    return r, cf, wl, wf, (n + r) / (1 + r * cl)


def a_cmd(d, po, vo, p):
    pd, vd, ad = d
    return ad - p["D"] * (vo - vd) - p["K"] * (po - pd)


def estimator(p_df, po, vo, t, kappa, p):
    """(3.18)-(3.19) with the rho-dot term: (v_df, a_df, xi)."""
    r, rd = rho(t, p)
    xi = kappa * (po - p_df) / r
    if abs(xi) >= 1:
        raise FloatingPointError(f"funnel left at t = {t:.4f}: xi = {xi:.4f}")
    v = p["k"] * T(xi)
    ed = kappa * (vo - v)
    a = p["k"] * 2 / (1 - xi * xi) * (ed / r - xi * rd / r)
    return v, a, xi


def run_sampled(n, cl, law="euler", dt=1e-3, dur=60.0, p=B4, single=False):
    """single: the follower reads its position as f32(p_o + l) - l (l = -0.5 m) and stores p_df in f32,
    as the f32 controller does; everything else stays f64."""
    r, cf, wl, wf, kappa = weights(n, cl, p)
    shares = [cl] + [cf] * (n - 1)
    m_tot = n * p["m_i"] + p["m_o"]
    po, vo = 0.0, 0.0
    F = [0.0] * n
    p_df = po
    steps = round(dur / dt)
    tail, xmax, emax = steps - steps // 4, 0.0, 0.0
    for kk in range(steps):
        t = kk * dt
        dl = leader_traj(t, p)
        po_f = f32(f32(po - 0.5) + 0.5) if single in (True, "pos") else po
        v_df, a_df, xi = estimator(p_df, po_f, vo, t, kappa, p)
        xmax = max(xmax, abs(xi))
        U = []
        for i in range(n):
            d = dl if i == 0 else (p_df, v_df, a_df)
            ac = a_cmd(d, po, vo, p)
            Fd = -shares[i] * p["m_o"] * ac  # (3.12), no gravity, no internal force
            V = ac + (F[i] - Fd) / p["m_t"]  # (3.11) with M_t
            U.append(-F[i] + p["m_i"] * V)  # (3.10)
        if kk >= tail:
            emax = max(emax, abs(po - dl[0]))
        a = sum(U) / m_tot  # the rigid chain: every body shares the object's acceleration
        F = [p["m_i"] * a - u for u in U]  # (3.5): the wrist force the next sample measures
        po, vo = po + vo * dt + 0.5 * a * dt * dt, vo + a * dt
        if law == "euler":
            p_df += dt * v_df
            if single in (True, "est"):
                p_df = f32(p_df)
        else:
            p_df += dt * v_df + 0.5 * dt * dt * a_df
        if single in (True, "est"):
            p_df = f32(p_df)
    return emax, xmax, (1 - wl) * p["rho_inf"]


def run_continuous(n, cl, dt=1e-4, dur=60.0, p=B4):
    """(N.3): p''_o = sum w_i a_i, the followers' p_df by (3.18), RK4."""
    r, cf, wl, wf, kappa = weights(n, cl, p)

    def f(t, x):
        po, vo, pf = x
        v_df, a_df, _ = estimator(pf, po, vo, t, kappa, p)
        al = a_cmd(leader_traj(t, p), po, vo, p)
        af = a_cmd((pf, v_df, a_df), po, vo, p)
        return (vo, wl * al + (1 - wl) * af, v_df)

    x, steps = (0.0, 0.0, 0.0), round(dur / dt)
    tail, xmax, emax = steps - steps // 4, 0.0, 0.0
    for kk in range(steps):
        t = kk * dt
        r_, _ = rho(t, p)
        xmax = max(xmax, abs(kappa * (x[0] - x[2]) / r_))
        if kk >= tail:
            emax = max(emax, abs(x[0] - leader_traj(t, p)[0]))
        k1 = f(t, x)
        k2 = f(t + dt / 2, [a + dt / 2 * b for a, b in zip(x, k1)])
        k3 = f(t + dt / 2, [a + dt / 2 * b for a, b in zip(x, k2)])
        k4 = f(t + dt, [a + dt * b for a, b in zip(x, k3)])
        x = [a + dt / 6 * (b + 2 * c + 2 * d + e) for a, b, c, d, e in zip(x, k1, k2, k3, k4)]
    return emax, xmax, (1 - wl) * p["rho_inf"]


if __name__ == "__main__":
    ap = argparse.ArgumentParser()
    ap.add_argument("robots", type=int)
    ap.add_argument("leader_share", type=float)
    ap.add_argument("--law", default="euler", choices=["euler", "taylor2"])
    ap.add_argument("--plant", default="sampled", choices=["sampled", "continuous"])
    ap.add_argument("--rate", type=float, default=1000.0)
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--f32", action="store_true", help="the follower's position and estimate in f32")
    a = ap.parse_args()
    if a.plant == "sampled":
        e, x, b = run_sampled(a.robots, a.leader_share, a.law, 1 / a.rate, a.duration, single=a.f32)
    else:
        e, x, b = run_continuous(a.robots, a.leader_share, 0.1 / a.rate, a.duration)
    law = a.law + (", f32" if a.f32 else "") if a.plant == "sampled" else "ideal loop (N.3), RK4"
    print(f"N = {a.robots}, c_l = {a.leader_share:g}, {a.plant}, {law}: tail max |p_o - p_dl| = {e:.4f} m, "
          f"max |xi| = {x:.3f}, bound (1 - w_l) rho_inf = {b:.4f} m, ratio {e / b:.2f}")
