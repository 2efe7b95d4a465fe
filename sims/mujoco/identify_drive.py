"""Step-response identification of the MuJoCo robots' wheel drive, for tacit's limited plant.

One robot of `scenario_a.py` (the same base, wheels, casters, friction and PI wheel loop), alone on
the floor, gets steps of its forward speed u and of its turn rate r from rest. Its measured speeds
are fitted with tacit's drive model (`host-sim/src/mobile/drive.rs`): each speed follows
v̇ = clamp((v_c − v)/τ, −a, a), a first-order lag τ under a rate limit a. The fit is a least-squares
search over (τ, a) of the closed-form response, for u and r apart; what it prints is the `[plant]`
table that makes tacit's plant respond as MuJoCo's robots do:

    motor_lag_s = …, max_accel_mps2 = …, max_yaw_accel_radps2 = …

(tacit's plant takes one τ for both speeds: the fit's τ for u, the one that shapes the bar's force).

Run: ``python3 sims/mujoco/identify_drive.py [--out drive.json]``
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

import scenario_a
from common import step


@dataclass
class Fit:
    """The fitted drive of one speed, and how well it reproduces the steps."""

    tau_s: float
    max_rate: float
    rms: float


def response(tau: float, a: float, vc: float, t: np.ndarray) -> np.ndarray:
    """The drive model's speed from rest under a held command `vc` (drive.rs's `Axis::at`)."""
    gap = abs(vc)
    t1 = max(0.0, (gap - a * tau) / a)
    s = math.copysign(1.0, vc)
    ramp = s * a * t
    if tau <= 0:
        return np.where(t <= t1, ramp, vc)
    v1 = s * a * t1
    lag = vc - (vc - v1) * np.exp(-np.maximum(t - t1, 0.0) / tau)
    return np.where(t <= t1, ramp, lag)


def measure(u_cmd: float, r_cmd: float, duration_s: float, friction: float = 1.0,
            push: tuple[float, float] = (0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """One robot from rest under the held command (u, r): times, forward speeds and yaw rates, at
    every millisecond. `push` (N along its heading, N·m about the vertical) acts on it throughout,
    where the bar acts on a robot of `scenario_a.py`: at its reference point, at the bar's height."""
    opts = scenario_a.Options(friction=friction)
    xml = f"""<mujoco model="tacit-drive-identification">
  <option timestep="{scenario_a.TIMESTEP_S}" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81"/>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1" friction="{friction} 0.005 0.0001"/>
    {scenario_a.robot_xml("robot", (0.0, 0.0, 0.0), opts)}
  </worldbody>
  <actuator>
    <motor name="wl" joint="robot_wl"/>
    <motor name="wr" joint="robot_wr"/>
  </actuator>
</mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # Let the robot settle on its wheels and casters before the step.
    for _ in range(400):
        step(mujoco, m, d)
    body = m.body("robot").id
    dofs = {n: m.jnt_dofadr[m.joint(f"robot_{n}").id] for n in ("wl", "wr")}
    drives = {n: scenario_a.WheelDrive(opts.motor_bandwidth_hz) for n in dofs}
    half = r_cmd * scenario_a.TRACK_M / 2
    target = {"wl": (u_cmd - half) / scenario_a.WHEEL_RADIUS_M, "wr": (u_cmd + half) / scenario_a.WHEEL_RADIUS_M}
    per_ms = max(1, round(1e-3 / scenario_a.TIMESTEP_S))
    vel6 = np.zeros(6)
    ts, us, rs = [], [], []
    for k in range(int(round(duration_s * 1000)) + 1):
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, body, vel6, 0)
        th = scenario_a.yaw(d, body)
        ts.append(k * 1e-3)
        us.append(vel6[3] * math.cos(th) + vel6[4] * math.sin(th))
        rs.append(vel6[2])
        for _ in range(per_ms):
            for n, dof in dofs.items():
                d.ctrl[m.actuator(n).id] = drives[n].torque(target[n], float(d.qvel[dof]), scenario_a.TIMESTEP_S)
            d.qfrc_applied[:] = 0.0
            if push != (0.0, 0.0):
                th = scenario_a.yaw(d, body)
                at = d.xpos[body] + np.array([0.0, 0.0, scenario_a.BAR_HEIGHT_M])
                force = np.array([push[0] * math.cos(th), push[0] * math.sin(th), 0.0])
                mujoco.mj_applyFT(m, d, force, np.array([0.0, 0.0, push[1]]), at, body, d.qfrc_applied)
            step(mujoco, m, d)
    return np.array(ts), np.array(us), np.array(rs)


def slope(t: np.ndarray, v: np.ndarray, window: tuple[float, float]) -> float:
    """The least-squares rate of `v` over the times in `window`."""
    keep = (t >= window[0]) & (t <= window[1])
    return float(np.polyfit(t[keep], v[keep], 1)[0])


def inertia(u_cmd: float, r_cmd: float, pushes: tuple[float, ...], window: tuple[float, float], yaw: bool,
            friction: float = 1.0) -> float:
    """What a push accelerates on a robot whose wheels are at their limit (a step far above the
    band a·τ, measured over `window`): push / (its ramp's rate with the push − without), averaged
    over `pushes`. Forward pushes give the mass (kg), yaw torques the yaw inertia (kg·m²)."""
    pick = 2 if yaw else 1
    base = slope(*measure(u_cmd, r_cmd, window[1], friction)[::pick][:2], window)
    out = []
    for p in pushes:
        pushed = measure(u_cmd, r_cmd, window[1], friction, (0.0, p) if yaw else (p, 0.0))
        out.append(p / (slope(pushed[0], pushed[pick], window) - base))
    return float(np.mean(out))


def fit(steps: list[tuple[float, np.ndarray, np.ndarray]]) -> Fit:
    """The (τ, a) whose responses are closest to the measured `steps` (command, times, speeds) in
    the least-squares sense, each step's error relative to its command; a coarse grid refined twice."""

    def cost(tau: float, a: float) -> float:
        return float(np.mean([np.mean(((response(tau, a, vc, t) - v) / vc) ** 2) for vc, t, v in steps]))

    taus, rates = np.geomspace(1e-3, 0.5, 40), np.geomspace(0.05, 500.0, 60)
    best = min(((cost(tau, a), tau, a) for tau in taus for a in rates))
    for _ in range(2):
        _, tau0, a0 = best
        taus = np.geomspace(tau0 / 1.5, tau0 * 1.5, 15)
        rates = np.geomspace(a0 / 1.5, a0 * 1.5, 15)
        best = min(best, min((cost(tau, a), tau, a) for tau in taus for a in rates))
    c, tau, a = best
    return Fit(tau_s=float(tau), max_rate=float(a), rms=math.sqrt(c))


def identify(u_steps=(0.5, 1.0, 1.5), r_steps=(1.0, 2.0, 3.0), duration_s: float = 0.6, friction: float = 1.0) -> dict:
    """The drive fitted to steps of u (no turn) and of r (no forward speed)."""
    u = [(vc, *measure(vc, 0.0, duration_s, friction)[:2]) for vc in u_steps]
    r = [(vc, *measure(0.0, vc, duration_s, friction)[::2]) for vc in r_steps]
    fu, fr = fit(u), fit(r)
    # The bar's force and torque on the bodies: pushes during a saturated start, where the wheels
    # give their limit and only the body's inertia takes the rest (pushes of the size of the
    # scenarios' F_d and of T's band).
    mass = inertia(1.5, 0.0, (-20.0, 20.0), (0.02, 0.12), yaw=False, friction=friction)
    yaw_inertia = inertia(0.0, 8.0, (-2.0, 2.0), (0.01, 0.08), yaw=True, friction=friction)
    return {
        "forward": fu.__dict__,
        "yaw": fr.__dict__,
        "plant": {
            "motor_lag_s": round(fu.tau_s, 4),
            "max_accel_mps2": round(fu.max_rate, 3),
            "max_yaw_accel_radps2": round(fr.max_rate, 3),
            "robot_mass_kg": round(mass, 2),
            "robot_yaw_inertia_kgm2": round(yaw_inertia, 4),
        },
        "steps": {"u_mps": list(u_steps), "r_radps": list(r_steps), "duration_s": duration_s, "friction": friction},
    }


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=0.6, help="seconds of each step response")
    ap.add_argument("--friction", type=float, default=1.0, help="the wheels' and floor's friction μ")
    ap.add_argument("--out", type=Path, help="also write the fit as JSON here")
    a = ap.parse_args(argv)
    res = identify(duration_s=a.duration, friction=a.friction)
    for what, unit in (("forward", "m/s²"), ("yaw", "rad/s²")):
        f = res[what]
        print(f"{what}: τ = {f['tau_s'] * 1e3:.1f} ms, limit {f['max_rate']:.3g} {unit}, rms error {f['rms'] * 100:.1f}% of the command")
    print("[plant] " + ", ".join(f"{k} = {v}" for k, v in res["plant"].items()))
    if a.out:
        a.out.write_text(json.dumps(res, indent=2))
        print(f"wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
