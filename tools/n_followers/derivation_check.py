#!/usr/bin/env python3
"""Symbolic check of docs/n-followers.md (N.3)-(N.8) and of the sampled-data step of §5, with sympy
(python3 -m pip install sympy). Independent of the simulator: it starts from the thesis's per-robot
law (3.10)-(3.15) with M_t, the object's (3.8) and (N.1), and solves them.

    python3 tools/n_followers/derivation_check.py
"""
import sympy as sp

Mo, Mt, g, D, K, dt = sp.symbols("M_o M_t g D K Delta_t", positive=True)
r = Mo / Mt


def check_team(n):
    c = sp.symbols(f"c0:{n}", positive=True)  # c0 is the leader
    fint = sp.symbols(f"Fint0:{n}")
    a = sp.symbols(f"a0:{n}")  # each robot's commanded acceleration (3.14)
    pdd = sp.Symbol("pdd_o")
    F = sp.symbols(f"F0:{n}")
    # (N.2): M_t (p''_o - a_i) = F_i - F_di, F_di = F_int,i - c_i M_o (g + a_i)  (3.12), (3.15)
    eqs = [sp.Eq(Mt * (pdd - a[i]), F[i] - (fint[i] - c[i] * Mo * (g + a[i]))) for i in range(n)]
    # (3.8): M_o (p''_o + g) = -sum F_i
    eqs.append(sp.Eq(Mo * (pdd + g), -sum(F)))
    sol = sp.solve(eqs, [pdd, *F], dict=True)[0]
    # (N.1): shares sum to 1, internal forces to 0
    subs = {c[-1]: 1 - sum(c[:-1]), fint[-1]: -sum(fint[:-1])}
    acc = sp.simplify(sol[pdd].subs(subs))
    w = [(1 + r * ci) / (n + r) for ci in c]
    claim = sum(wi * ai for wi, ai in zip(w, a)).subs(subs)
    assert sp.simplify(acc - claim) == 0, (n, acc)
    assert sp.simplify(sum(w).subs(subs) - 1) == 0
    # (N.4): with a_i = p''_di - D(v_o - v_di) - K(p_o - p_di), Delta = p_o - sum w_i p_di obeys
    # Delta'' + D Delta' + K Delta = 0.
    t = sp.Symbol("t")
    po = sp.Function("p_o")(t)
    pd = [sp.Function(f"p_d{i}")(t) for i in range(n)]
    ai = [pd[i].diff(t, 2) - D * (po.diff(t) - pd[i].diff(t)) - K * (po - pd[i]) for i in range(n)]
    w_s = [wi.subs(subs) for wi in w]
    pdd_o = sum(wi * x for wi, x in zip(w_s, ai))  # (N.3)
    delta = po - sum(wi * x for wi, x in zip(w_s, pd))
    resid = (delta.diff(t, 2) + D * delta.diff(t) + K * delta).subs(po.diff(t, 2), pdd_o)
    assert sp.simplify(sp.expand(resid)) == 0, n
    # (N.5)-(N.6): kappa = 1/w_l; with the followers' estimates equal (§4), e = kappa (p_o - p_dF)
    # = p_dl - p_dF + kappa Delta, and (N.8) p_o - p_dl = -(1 - w_l) e + kappa Delta.
    kappa = 1 / w_s[0]
    assert sp.simplify(kappa - (n + r) / (1 + r * c[0])) == 0
    pdl, pdF, Dl = sp.symbols("p_dl p_dF Delta")
    p_o = w_s[0] * pdl + (1 - w_s[0]) * pdF + Dl  # sum of the followers' weights is 1 - w_l
    e = kappa * (p_o - pdF)
    assert sp.simplify(e - (pdl - pdF + kappa * Dl)) == 0
    assert sp.simplify((p_o - pdl) - (-(1 - w_s[0]) * e + kappa * Dl)) == 0
    return acc


for n in range(2, 6):
    check_team(n)
    print(f"N = {n}: (N.3) p''_o = sum w_i a_i with w_i = (1 + r c_i)/(N + r), sum w_i = 1; (N.4) "
          "Delta'' + D Delta' + K Delta = 0; (N.5)-(N.8) identities: verified")

# §5, the sampled-data step. Over one period of the zero-order hold the object moves exactly
# p_o+ = p_o + dt v_o + dt^2/2 a_o. The follower's estimate moves by dt v_df (Euler) or
# dt v_df + dt^2/2 a_df (Taylor2), but (3.19) feeds forward p''_df = k T'(xi) (e'/rho - ...) with
# e' = kappa (v_o - v_df). The period's true mean rate of e differs from that e' by:
kap, po_, vo, ao, pf, vf, af = sp.symbols("kappa p_o v_o a_o p_df v_df a_df")
e0 = kap * (po_ - pf)
po1 = po_ + dt * vo + dt**2 / 2 * ao
for name, pf1 in [("euler", pf + dt * vf), ("taylor2", pf + dt * vf + dt**2 / 2 * af)]:
    e1 = kap * (po1 - pf1)
    miss = sp.simplify((e1 - e0) / dt - kap * (vo - vf))
    print(f"{name}: (e(k+1) - e(k))/dt - kappa (v_o - v_df) = {sp.factor(miss)}")
print("Euler leaves kappa dt a_o / 2 in e' every period; Taylor2 leaves kappa dt (a_o - a_df)/2, which vanishes\n"
      "to first order once the object follows the estimate (a_o ~ a_df).")

# Leading order of what that costs (§5): the missing e' enters p''_df with the gain G = 2k/(rho(1 - xi^2)),
# reaches p''_o through the followers' weight 1 - w_l, is held by the impedance (Delta ~ forcing/K for
# omega^2 << K), and reaches p_o - p_dl multiplied by kappa (N.8): excess ~ kappa (kappa - 1) G dt |a_o| / (2K).
k, rho, xi, A, w = sp.symbols("k rho xi A omega", positive=True)
G = 2 * k / (rho * (1 - xi**2))
excess = kap * (kap - 1) * G * dt * A * w**2 / (2 * K)
print("leading-order Euler excess on |p_o - p_dl|:", sp.simplify(excess))
