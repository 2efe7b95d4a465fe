"""Scenario B2 with grasps that give, on two plants, over cases nobody tuned for: load shares,
object masses and grasp stiffnesses. Each case is the file with the leader's load share c_l (the
follower's 1 − c_l), the bar's mass (its inertia scaled with it, the same bar made denser) and a
spring-damper grasp (k_t N/m, k_r = k_t/10 N·m/rad, ζ 0.7), run on tacit's compliant closed chain
(`[plant] grasp_stiffness_n_per_m`, ...) and on MuJoCo (`scenario_b2.py`, the same model).

What "holds" means, per plant:
- ``claims``: every claim of the file holds (tracking, grasp force and moment bounds, no controller
  fault, on tacit the funnel and a bounded chain too);
- ``stable``: no controller fault, the run ends, and every grasp force stays within ten times the
  file's bound (300 N for B2): the laws keep the chain together even where a bound is broken.

For each case also the first failing claim among tracking / grasp force / grasp moment and when,
both plants' largest tracking error and grasp force, and whether their verdicts agree.

Run: ``python3 sims/mujoco/grid_b2.py scenarios/manipulator/b2-planar-transport.toml --out /tmp/grid-b2.json``
(the tacit side runs `$TACIT_BIN`, else `target/release/tacit`).
"""

from __future__ import annotations

import argparse
import csv
import json
import math
import os
import re
import subprocess
import sys
import tempfile
import tomllib
from dataclasses import dataclass, asdict
from pathlib import Path

import scenario_b2

ROOT = Path(__file__).resolve().parents[2]
LOAD_SHARES = [0.3, 0.5, 0.7, 0.8]
MASSES_KG = [2.0, 4.0, 8.0]
STIFFNESSES = [5.0e3, 2.0e4, 1.0e5, 1.0e6]
DAMPING_RATIO = 0.7
# "stable" allows grasp forces up to this many times the file's bound.
STABLE_FORCE_FACTOR = 10.0


@dataclass
class Case:
    load_share_l: float
    mass_kg: float
    stiffness_n_per_m: float


@dataclass
class Side:
    """One case on one plant."""

    claims: bool
    stable: bool
    first_failure: str | None
    first_failure_s: float | None
    max_e_track: list[float]
    max_grasp_force_n: float
    fault_ticks: int


@dataclass
class Row:
    case: Case
    tacit: Side
    mujoco: Side

    def agree(self) -> bool:
        return self.tacit.claims == self.mujoco.claims and self.tacit.stable == self.mujoco.stable


def variant(text: str, c: Case, seconds: float, plant_lines: str = "", substeps: int | None = None) -> str:
    """`text` with case `c`'s load shares and mass, `seconds` long, `plant_lines` added to `[plant]`."""
    doc = tomllib.loads(text)
    scale = c.mass_kg / doc["object"]["mass_kg"]
    inertia = [x * scale for x in doc["object"]["inertia_kgm2"]]
    head, rest = text.split("[object]", 1)
    obj, rest = rest.split("[plant]", 1)
    obj = re.sub(r"^mass_kg = \S+$", f"mass_kg = {c.mass_kg!r}", obj, count=1, flags=re.M)
    obj = re.sub(r"^inertia_kgm2 = \[.*\]$", f"inertia_kgm2 = {inertia!r}", obj, count=1, flags=re.M)
    lead, fol = rest.split("[follower]", 1)
    lead = re.sub(r"^load_share = \S+$", f"load_share = {c.load_share_l!r}", lead, count=1, flags=re.M)
    fol = re.sub(r"^load_share = \S+$", f"load_share = {1.0 - c.load_share_l!r}", fol, count=1, flags=re.M)
    head = re.sub(r"^duration_s = \S+$", f"duration_s = {seconds!r}", head, count=1, flags=re.M)
    if substeps is not None:
        head = re.sub(r"^substeps = \S+$", f"substeps = {substeps}", head, count=1, flags=re.M)
    return head + "[object]" + obj + "[plant]\n" + plant_lines + lead.lstrip("\n") + "[follower]" + fol


def grasp_lines(k: float, zeta: float = DAMPING_RATIO) -> str:
    return f"grasp_stiffness_n_per_m = {k!r}\ngrasp_stiffness_nm_per_rad = {k / 10!r}\ngrasp_damping_ratio = {zeta!r}\n"


def least_damping(path: Path, c: Case, seconds: float, steps: int = 6, top: float = 8.0) -> float | None:
    """The least damping ratio ζ (to a factor (top/0.05)^(1/2^steps)) at which case `c` keeps every
    claim on tacit's plant, by bisection in log ζ between 0.05 and `top`; 0.05 if it holds there,
    `None` if not even at `top`. Assumes one crossing (checked at the ends only)."""
    text = path.read_text()
    claims = tomllib.loads(text)["claims"]
    with tempfile.TemporaryDirectory() as tmp:
        ok = lambda z: tacit_side(text, c, seconds, Path(tmp), claims, z).claims  # noqa: E731
        lo, hi = 0.05, top
        if not ok(hi):
            return None
        if ok(lo):
            return lo
        for _ in range(steps):
            mid = math.sqrt(lo * hi)
            lo, hi = (lo, mid) if ok(mid) else (mid, hi)
        return hi


def first_failure(times, e_track, forces, moments, claims: dict) -> tuple[str | None, float | None]:
    """The earliest sample at which |e_track| leaves its bound or a grasp force or moment its bound."""
    bound, fmax, mmax = claims["max_tracking_error"], claims["max_grasp_force_n"], claims["max_grasp_moment_nm"]
    for t, e, f, m in zip(times, e_track, forces, moments):
        if not all(math.isfinite(x) for x in (*e, f, m)):
            return "a finite state", t
        if any(abs(x) > b for x, b in zip(e, bound)):
            return "tracking", t
        if f > fmax:
            return "grasp force", t
        if m > mmax:
            return "grasp moment", t
    return None, None


def tacit_side(text: str, c: Case, seconds: float, tmp: Path, claims: dict, zeta: float = DAMPING_RATIO) -> Side:
    """Case `c` on tacit's compliant plant (damping ratio `zeta`), with the fewest substeps tacit
    accepts for it."""
    exe = os.environ.get("TACIT_BIN", str(ROOT / "target/release/tacit"))
    path, out = tmp / "case.toml", tmp / "out"
    path.write_text(variant(text, c, seconds, grasp_lines(c.stiffness_n_per_m, zeta)))
    r = subprocess.run([exe, "run", str(path), "--no-plots", "--out", str(out)], capture_output=True, text=True)
    need = re.search(r"set sim\.substeps = (\d+) or more", r.stderr)
    if need:
        path.write_text(variant(text, c, seconds, grasp_lines(c.stiffness_n_per_m, zeta), int(need.group(1))))
        r = subprocess.run([exe, "run", str(path), "--no-plots", "--out", str(out)], capture_output=True, text=True)
    if not (out / "summary.json").exists():
        raise RuntimeError(f"tacit run failed on {c}: {r.stderr}")
    s = json.loads((out / "summary.json").read_text())
    with open(out / "trace.csv") as f:
        rows = list(csv.DictReader(f))
    fl = lambda r, k: float(r[k])  # noqa: E731
    times = [fl(r, "t") for r in rows]
    e = [[fl(r, f"e_track_{a}") for a in ("x", "y", "rz")] for r in rows]
    forces = [max(math.hypot(fl(r, f"F_{w}_x"), fl(r, f"F_{w}_y")) for w in "lf") for r in rows]
    moments = [max(abs(fl(r, f"F_{w}_rz")) for w in "lf") for r in rows]
    what, when = first_failure(times, e, forces, moments, claims)
    m = s["metrics"]
    fmax = m["max_grasp_force_n"]
    stable = m["fault_ticks"] == 0 and m["diverged_at_s"] is None and fmax <= STABLE_FORCE_FACTOR * claims["max_grasp_force_n"]
    return Side(all(x["holds"] for x in s["claims"]), stable, what, when, list(m["max_abs_e_track"]), fmax, m["fault_ticks"])


def mujoco_timestep(k: float) -> float:
    """MuJoCo's physics step for grasp stiffness `k`: the runner's 0.1 ms up to 10⁵ N/m, shorter as
    1/k above it (the springs are held over a step: at 10⁶ N/m a step of 0.1 ms/√10 lets B2 lose its
    tracking bound within 3 s on MuJoCo alone, 0.01 ms keeps it)."""
    return scenario_b2.TIMESTEP_S * min(1.0, 1.0e5 / k)


def mujoco_side(text: str, c: Case, seconds: float, tmp: Path, claims: dict) -> Side:
    """Case `c` on MuJoCo with the same grasp (given as options: the file carries no grasp keys, so
    any `tacit` Python package reads it)."""
    path = tmp / "case-mujoco.toml"
    path.write_text(variant(text, c, seconds))
    k = c.stiffness_n_per_m
    opts = scenario_b2.Options(k, k / 10, DAMPING_RATIO, duration_s=seconds, timestep_s=mujoco_timestep(k))
    r = scenario_b2.run(str(path), opts)
    col = {n: i for i, n in enumerate(scenario_b2.COLUMNS)}
    times = [row[0] for row in r.rows]
    e = [[row[col["x"]] - row[col["xd_l"]], row[col["y"]] - row[col["yd_l"]],
          math.remainder(row[col["yaw"]] - row[col["yawd_l"]], 2 * math.pi)] for row in r.rows]
    forces = [max(math.hypot(row[col[f"fx_{w}"]], row[col[f"fy_{w}"]]) for w in "lf") for row in r.rows]
    moments = [max(abs(row[col[f"mz_{w}"]]) for w in "lf") for row in r.rows]
    what, when = first_failure(times, e, forces, moments, claims)
    s = r.summary
    faults = int(next(x["measured"] for x in s["claims"] if x["claim"] == "no controller fault").split()[0])
    fmax = s["max_grasp_force_n"]
    finite = all(math.isfinite(x) for x in s["max_abs_e_track"]) and math.isfinite(fmax)
    stable = faults == 0 and finite and fmax <= STABLE_FORCE_FACTOR * claims["max_grasp_force_n"]
    return Side(all(x["holds"] for x in s["claims"]), stable, what, when, list(s["max_abs_e_track"]), fmax, faults)


def with_settings(text: str, settings: list[str]) -> str:
    """`text` with each `table.key=value` of `settings` set (the key must be in the file, its value
    on one line)."""
    for item in settings:
        name, _, value = item.partition("=")
        table, _, key = name.rpartition(".")
        head, sep, body = text.partition(f"\n[{table}]\n")
        new, n = re.subn(rf"^{re.escape(key)} = .*$", f"{key} = {value}", body, count=1, flags=re.M)
        if not sep or n == 0:
            raise SystemExit(f"--set {item}: no `{key}` in [{table}]")
        text = head + sep + new
    return text


def study(path: Path, cases: list[Case], seconds: float, log=print, settings: list[str] = ()) -> list[Row]:
    text = with_settings(path.read_text(), list(settings))
    claims = tomllib.loads(text)["claims"]
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for c in cases:
            row = Row(c, tacit_side(text, c, seconds, tmp, claims), mujoco_side(text, c, seconds, tmp, claims))
            log(table([row], header=False), flush=True)
            out.append(row)
    return out


def grid(load_shares, masses, stiffnesses) -> list[Case]:
    return [Case(cl, m, k) for k in stiffnesses for cl in load_shares for m in masses]


def verdict(s: Side) -> str:
    v = "holds" if s.claims else ("stable" if s.stable else "fails")
    if s.first_failure:
        v += f" ({s.first_failure} {s.first_failure_s:.2f} s)"
    return v


def table(rows: list[Row], header: bool = True) -> str:
    """The markdown table of `rows` (docs/grasps-on-mujoco.md holds one)."""
    lines = []
    if header:
        lines += ["| k_t (N/m) | c_l | m_o (kg) | tacit | MuJoCo | max force tacit / MuJoCo (N) | agree |",
                  "|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r.case
        lines.append(f"| {c.stiffness_n_per_m:.0e} | {c.load_share_l:g} | {c.mass_kg:g} | {verdict(r.tacit)} | "
                     f"{verdict(r.mujoco)} | {r.tacit.max_grasp_force_n:.3g} / {r.mujoco.max_grasp_force_n:.3g} | "
                     f"{'yes' if r.agree() else 'no'} |")
    return "\n".join(lines)


def floats(s: str) -> list[float]:
    return [float(x) for x in s.split(",")]


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--load-shares", type=floats, default=LOAD_SHARES, help="the leader's c_l, comma-separated")
    ap.add_argument("--masses", type=floats, default=MASSES_KG, help="object masses (kg), comma-separated")
    ap.add_argument("--stiffnesses", type=floats, default=STIFFNESSES, help="k_t (N/m), comma-separated")
    ap.add_argument("--seconds", type=float, default=12.0)
    ap.add_argument("--out", type=Path, help="write every case as JSON here")
    ap.add_argument("--mujoco-step-s", type=float, default=None,
                    help="MuJoCo's physics step for every case (default: mujoco_timestep's rule)")
    ap.add_argument("--set", action="append", default=[], metavar="TABLE.KEY=VALUE",
                    help="change a key of the file first, e.g. impedance.target_inertia_ratio=2.0 (repeatable)")
    ap.add_argument("--least-damping", action="store_true",
                    help="instead: the least grasp damping ratio at which each case holds on tacit's plant")
    a = ap.parse_args(argv)
    for name, vals, ok in (("--load-shares", a.load_shares, lambda v: 0 < v < 1),
                           ("--masses", a.masses, lambda v: v > 0), ("--stiffnesses", a.stiffnesses, lambda v: v > 0)):
        bad = [v for v in vals if not (math.isfinite(v) and ok(v))]
        if bad:
            ap.error(f"{name}: {bad} out of range")
    if a.mujoco_step_s is not None:
        if not (math.isfinite(a.mujoco_step_s) and 0 < a.mujoco_step_s <= 1e-3):
            ap.error(f"--mujoco-step-s: {a.mujoco_step_s} must lie in (0, 1e-3] s")
        global mujoco_timestep
        step_s = a.mujoco_step_s
        mujoco_timestep = lambda k: step_s  # noqa: E731
    if a.least_damping:
        print("| k_t (N/m) | c_l | m_o (kg) | least ζ | c_t = 2ζ√(k_t·1 kg) (N·s/m) |\n|---|---|---|---|---|")
        for c in grid(a.load_shares, a.masses, a.stiffnesses):
            z = least_damping(a.scenario, c, a.seconds)
            ct = "–" if z is None else f"{2 * z * math.sqrt(c.stiffness_n_per_m):.0f}"
            zs = "> 8" if z is None else f"{z:.2f}"
            print(f"| {c.stiffness_n_per_m:.0e} | {c.load_share_l:g} | {c.mass_kg:g} | {zs} | {ct} |", flush=True)
        return 0
    rows = study(a.scenario, grid(a.load_shares, a.masses, a.stiffnesses), a.seconds, settings=a.set)
    print(table(rows))
    agree = sum(r.agree() for r in rows)
    print(f"{a.scenario.name}: {len(rows)} cases, {a.seconds} s each; the plants agree on {agree} of {len(rows)}")
    if a.out:
        a.out.write_text(json.dumps([asdict(r) for r in rows], indent=1))
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
