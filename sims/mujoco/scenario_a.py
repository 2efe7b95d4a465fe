"""Scenario A on MuJoCo: tacit's unchanged leader and follower drive two differential-drive robots
with real wheels, friction contacts and casters, joined by a bar.

The bar hangs on the leader at its reference point through a free hinge (φ_l) and reaches the
follower through a prismatic joint along the bar (L, the distance between the reference points);
the end of that joint is pinned to the follower's reference point by a point constraint, about which
the follower turns against the bar (φ_f). The contact laws are the scenario file's, applied as
joint forces: F = K_F (L₀ − L) for L ≤ L₀ and 0 beyond (compression only), T = K_T sin φ_f between
the follower and the bar. F and T are what a load cell and a torsion sensor at the follower's joint
read; they are the follower's only inputs. The leader reads its own pose and φ_l.

Commands (u, r) become wheel speeds by each robot's kinematics, ω = (u ± r b/2)/R, which
velocity-controlled wheel motors follow with a first-order bandwidth of about `motor_bandwidth_hz`
(MuJoCo's velocity actuator, gain kv, on a wheel of armature J: kv / (J + the robot's share)).

Run: ``python3 sims/mujoco/scenario_a.py scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml``
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import mujoco
import numpy as np

import tacit
from common import configured, lockstep, step, wrap, write_run

# The robots (not the thesis's: it has kinematic unicycles). A 10 kg base, wheels of 5 cm radius
# 0.3 m apart, two frictionless casters.
MASS_KG = 10.0
WHEEL_RADIUS_M = 0.05
TRACK_M = 0.30
CHASSIS_HALF = (0.22, 0.12, 0.04)
BAR_MASS_KG = 0.5
BAR_HEIGHT_M = 0.20
TIMESTEP_S = 0.0005
# A wheel counts as slipping when its rim slides faster than this over the floor (m/s).
SLIP_MPS = 0.01


@dataclass
class Plant:
    """The scenario's contact, as `[plant]` gives it."""

    k_force: float
    k_torque: float
    natural_length: float
    max_compression: float


@dataclass
class Options:
    motor_bandwidth_hz: float = 30.0
    friction: float = 1.0
    duration_s: float | None = None
    # Apply the file's `[faults]` too: each robot's `latency_ticks` (it acts on the reading of that
    # many ticks ago) and the follower's sensor noise (white, σ as `noise_sigma` on `force_n` and
    # `torque_nm`), drawn from a generator seeded with the table's `seed`. tacit draws its own noise,
    # so the two runs share its statistics, not its samples.
    faults: bool = False



def initial_poses(ini: dict, plant: Plant) -> tuple[tuple[float, float, float], tuple[float, float, float], float]:
    """Leader (x, y, θ_l), follower (x, y, θ_f) and L from the file's `[initial]` (force and torque
    given: L = L₀ − F/K_F, φ_f = asin(T/K_T))."""
    theta = ini["theta_rad"]
    length = plant.natural_length - ini["force_n"] / plant.k_force
    phi_f = math.asin(max(-1.0, min(1.0, ini["torque_nm"] / plant.k_torque)))
    xl, yl = ini["x_l_m"], ini["y_l_m"]
    leader = (xl, yl, theta + ini.get("phi_l_rad", 0.0))
    follower = (xl - length * math.cos(theta), yl - length * math.sin(theta), theta - phi_f)
    return leader, follower, length


def robot_xml(name: str, pose, opts: Options, extra: str = "") -> str:
    """One differential-drive robot at `pose` (x, y, θ): the base, two driven wheels, two casters;
    `extra` goes inside its body (the bar, on the leader)."""
    z0 = WHEEL_RADIUS_M
    hx, hy, hz = CHASSIS_HALF
    armature = 0.002
    wheel_mass = 0.5
    x, y, th = pose
    qz = f"{math.cos(th / 2)} 0 0 {math.sin(th / 2)}"
    return f"""
<body name="{name}" pos="{x} {y} {z0}" quat="{qz}">
  <freejoint name="{name}_root"/>
  <geom type="box" size="{hx} {hy} {hz}" pos="0 0 {hz}" mass="{MASS_KG}" rgba="{'0.2 0.4 0.9 1' if name == 'leader' else '0.9 0.3 0.2 1'}" contype="0" conaffinity="0"/>
  <geom name="{name}_caster_f" type="sphere" size="{z0 / 2}" pos="{hx - 0.03} 0 {-z0 / 2}" mass="0.05" friction="0 0 0" condim="1" priority="1"/>
  <geom name="{name}_caster_r" type="sphere" size="{z0 / 2}" pos="{-hx + 0.03} 0 {-z0 / 2}" mass="0.05" friction="0 0 0" condim="1" priority="1"/>
  <body name="{name}_wl" pos="0 {TRACK_M / 2} 0">
    <joint name="{name}_wl" type="hinge" axis="0 1 0" armature="{armature}" damping="0"/>
    <geom type="cylinder" size="{WHEEL_RADIUS_M} 0.015" quat="0.7071068 0.7071068 0 0" mass="{wheel_mass}" friction="{opts.friction} 0.005 0.0001" condim="3"/>
  </body>
  <body name="{name}_wr" pos="0 {-TRACK_M / 2} 0">
    <joint name="{name}_wr" type="hinge" axis="0 1 0" armature="{armature}" damping="0"/>
    <geom type="cylinder" size="{WHEEL_RADIUS_M} 0.015" quat="0.7071068 0.7071068 0 0" mass="{wheel_mass}" friction="{opts.friction} 0.005 0.0001" condim="3"/>
  </body>
  {extra}
</body>"""


def model_xml(leader, follower, theta: float, length: float, opts: Options) -> str:
    """The MJCF of both robots and the bar, in their initial configuration (the point constraint
    holds there)."""
    # The bar: a hinge at the leader's reference point (φ_l = θ_l − θ), its x axis along θ; the
    # sleeve slides along −x to the follower's reference point (coordinate L).
    phi_l = wrap(leader[2] - theta)
    q_bar = f"{math.cos(-phi_l / 2)} 0 0 {math.sin(-phi_l / 2)}"
    bar = f"""
      <body name="bar" pos="0 0 {BAR_HEIGHT_M}" quat="{q_bar}">
        <joint name="phi_l" type="hinge" axis="0 0 1"/>
        <geom type="capsule" fromto="0 0 0 {-length} 0 0" size="0.015" mass="{BAR_MASS_KG}" rgba="0.6 0.6 0.6 1" contype="0" conaffinity="0"/>
        <body name="sleeve" pos="{-length} 0 0">
          <joint name="bar_length" type="slide" axis="-1 0 0" ref="{length}"/>
          <geom type="sphere" size="0.02" mass="0.05" contype="0" conaffinity="0"/>
        </body>
      </body>"""
    return f"""<mujoco model="tacit-scenario-a">
  <option timestep="{TIMESTEP_S}" integrator="implicitfast" cone="elliptic" gravity="0 0 -9.81"/>
  <worldbody>
    <geom name="floor" type="plane" size="50 50 0.1" friction="{opts.friction} 0.005 0.0001"/>
    {robot_xml("leader", leader, opts, bar)}
    {robot_xml("follower", follower, opts)}
  </worldbody>
  <equality>
    <connect body1="sleeve" body2="follower" anchor="0 0 0" solref="0.002 1"/>
  </equality>
  <actuator>
    <motor name="leader_wl" joint="leader_wl"/>
    <motor name="leader_wr" joint="leader_wr"/>
    <motor name="follower_wl" joint="follower_wl"/>
    <motor name="follower_wr" joint="follower_wr"/>
  </actuator>
</mujoco>
"""


def wheel_load() -> float:
    """The inertia one wheel motor drives (kg·m²): its armature, the wheel, and half the base's mass
    reflected through the radius."""
    return 0.002 + 0.5 * 0.5 * WHEEL_RADIUS_M**2 + 0.5 * MASS_KG * WHEEL_RADIUS_M**2


class WheelDrive:
    """A wheel's speed loop, PI, as a motor drive runs it: τ = k_p (ω* − ω) + k_i ∫(ω* − ω), with
    k_p = 2π f J (the loop's bandwidth f on the inertia J it drives) and the integral's zero at f/5,
    so that a steady push (the follower's F_d on a stopped leader) does not creep."""

    def __init__(self, bandwidth_hz: float):
        self.kp = 2 * math.pi * bandwidth_hz * wheel_load()
        self.ki = self.kp * 2 * math.pi * bandwidth_hz / 5
        self.integral = 0.0

    def torque(self, target: float, speed: float, h: float) -> float:
        e = target - speed
        self.integral += e * h
        return self.kp * e + self.ki * self.integral


def yaw(data, body: int) -> float:
    w, x, y, z = data.xquat[body]
    return math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))


@dataclass
class Result:
    rows: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


class Sensed:
    """What each controller reads: the true values, or with `[faults]` applied (see `Options.faults`)."""

    def __init__(self, faults: dict | None):
        faults = faults or {}
        self.rng = np.random.default_rng(faults.get("seed", 0))
        lf, ff = faults.get("leader", {}), faults.get("follower", {})
        self.latency = {"leader": int(lf.get("latency_ticks", 0)), "follower": int(ff.get("latency_ticks", 0))}
        sigma = {s["channel"]: s.get("noise_sigma", 0.0) for s in ff.get("sensor", [])}
        self.sigma = (sigma.get("force_n", 0.0), sigma.get("torque_nm", 0.0))
        self.past: dict[str, list] = {"leader": [], "follower": []}

    def _late(self, who: str, reading: tuple) -> tuple:
        past = self.past[who]
        past.append(reading)
        n = self.latency[who]
        if len(past) > n + 1:
            past.pop(0)
        return past[0]

    def follower(self, force: float, torque: float) -> tuple[float, float]:
        noisy = (force + self.rng.normal(0.0, self.sigma[0]) if self.sigma[0] else force,
                 torque + self.rng.normal(0.0, self.sigma[1]) if self.sigma[1] else torque)
        return self._late("follower", noisy)

    def leader(self, x: float, y: float, th: float, phi_l: float) -> tuple[float, float, float, float]:
        return self._late("leader", (x, y, th, phi_l))


def run(scenario_path: str, opts: Options) -> Result:
    """Steps MuJoCo and both controllers in lockstep at the file's control rate."""
    text = Path(scenario_path).read_text()
    doc = tomllib.loads(text)
    sc = tacit.load(scenario_path)
    if sc.kind != "mobile":
        raise SystemExit(f"{scenario_path}: a {sc.kind} file; this runner takes Scenario A (mobile) files")
    p = doc["plant"]
    plant = Plant(p["force_stiffness_n_per_m"], p["torque_stiffness_nm"], p["natural_length_m"], p["max_compression_m"])
    leader0, follower0, length0 = initial_poses(doc["initial"], plant)
    xml = model_xml(leader0, follower0, doc["initial"]["theta_rad"], length0, opts)
    m = mujoco.MjModel.from_xml_string(xml)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)

    rate, dt, sub, ticks = lockstep(sc, TIMESTEP_S, opts.duration_s)
    lea, fol = configured(sc, tacit.Leader(), tacit.Follower())
    sensed = Sensed(doc.get("faults") if opts.faults else None)
    fp = sc.follower_params

    b_leader, b_follower, b_bar = (m.body(n).id for n in ("leader", "follower", "bar"))
    slide = m.joint("bar_length")
    slide_dof, slide_q = m.jnt_dofadr[slide.id], m.jnt_qposadr[slide.id]
    wheel_dofs = {n: m.jnt_dofadr[m.joint(n).id] for n in ("leader_wl", "leader_wr", "follower_wl", "follower_wr")}
    act = {n: m.actuator(n).id for n in wheel_dofs}
    drives = {n: WheelDrive(opts.motor_bandwidth_hz) for n in wheel_dofs}
    target = {n: 0.0 for n in wheel_dofs}

    def contact() -> tuple[float, float, float, float]:
        length = float(d.qpos[slide_q])
        force = plant.k_force * (plant.natural_length - length) if length <= plant.natural_length else 0.0
        theta = yaw(d, b_bar)
        phi_f = wrap(theta - yaw(d, b_follower))
        return length, force, plant.k_torque * math.sin(phi_f), theta

    res = Result()
    violations, max_compression, min_margin, max_phi_l, slip = 0, 0.0, math.inf, 0.0, 0.0
    slipping, slip_after_1s = 0, 0.0
    vel6 = np.zeros(6)

    def wheel_slip() -> float:
        """The largest speed (m/s) at which a wheel's rim slides over the floor along the robot's
        heading: the chassis' speed there against ω R."""
        worst = 0.0
        for who, b in (("leader", b_leader), ("follower", b_follower)):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel6, 0)
            th = yaw(d, b)
            forward = vel6[3] * math.cos(th) + vel6[4] * math.sin(th)
            for side, sign in (("wl", -1.0), ("wr", 1.0)):
                ground = forward + sign * vel6[2] * TRACK_M / 2
                rim = float(d.qvel[wheel_dofs[f"{who}_{side}"]]) * WHEEL_RADIUS_M
                worst = max(worst, abs(ground - rim))
        return worst
    for k in range(ticks + 1):
        t = k * dt
        length, force, torque, theta = contact()
        xl, yl = float(d.xpos[b_leader][0]), float(d.xpos[b_leader][1])
        xf, yf = float(d.xpos[b_follower][0]), float(d.xpos[b_follower][1])
        th_l, th_f = yaw(d, b_leader), yaw(d, b_follower)
        phi_l, phi_f = wrap(th_l - theta), wrap(theta - th_f)
        cf = fol.step(*sensed.follower(force, torque))
        cl = lea.step(*sensed.leader(xl, yl, th_l, phi_l))
        rho_f = (fp["rho_f0_n"] - fp["rho_f_inf_n"]) * math.exp(-fp["rho_f_decay_per_s"] * t) + fp["rho_f_inf_n"]
        rho_t = (fp["rho_tau0_nm"] - fp["rho_tau_inf_nm"]) * math.exp(-fp["rho_tau_decay_per_s"] * t) + fp["rho_tau_inf_nm"]
        e = force - fp["force_desired_n"]
        xi_f, xi_t = 2 * (e - rho_f / 2) / rho_f, torque / rho_t
        if k > 0:
            min_margin = min(min_margin, 1 - max(abs(xi_f), abs(xi_t)))
            if not (0 < e < rho_f and abs(torque) < rho_t):
                violations += 1
        max_compression = max(max_compression, plant.natural_length - length)
        max_phi_l = max(max_phi_l, abs(phi_l))
        w = float(wheel_slip())
        slip = max(slip, w)
        slipping += int(w > SLIP_MPS)
        if t >= 1.0:
            slip_after_1s = max(slip_after_1s, w)
        res.rows.append(
            (t, xl, yl, th_l, xf, yf, th_f, theta, length, phi_l, phi_f, force, torque,
             cl.u_mps, cl.r_radps, cf.u_mps, cf.r_radps, xi_f, xi_t, rho_f, rho_t, cl.status_word, cf.status_word)
        )
        if k == ticks:
            break
        for who, c in (("leader", cl), ("follower", cf)):
            half = c.r_radps * TRACK_M / 2
            target[f"{who}_wl"] = (c.u_mps - half) / WHEEL_RADIUS_M
            target[f"{who}_wr"] = (c.u_mps + half) / WHEEL_RADIUS_M
        for k_sub in range(sub):
            for n, dof in wheel_dofs.items():
                d.ctrl[act[n]] = drives[n].torque(target[n], float(d.qvel[dof]), TIMESTEP_S)
            d.qfrc_applied[:] = 0.0
            d.xfrc_applied[:] = 0.0
            # The first substep starts from the state the sensors were read at.
            if k_sub > 0:
                length, force, torque, _ = contact()
            # F pushes the sleeve out along the bar (and the bar back on the leader); T turns the
            # follower towards the bar and the bar the other way.
            d.qfrc_applied[slide_dof] = force
            d.xfrc_applied[b_follower, 5] = torque
            d.xfrc_applied[b_bar, 5] = -torque
            step(mujoco, m, d)

    res.summary = summarise(sc, doc, plant, res.rows, violations, min_margin, max_compression, max_phi_l, opts)
    res.summary["wheel_slip"] = {
        "max_mps": slip,
        "max_after_1s_mps": slip_after_1s,
        f"ticks_over_{SLIP_MPS}_mps": slipping,
    }
    return res


def sine_reference(lp: dict, t: float) -> tuple[float, float, float]:
    """The tracking leader's reference rear point and heading at `t` (`TrackingParams::reference` in
    controllers/src/mobile/leader.rs): x_d = x₀ + u₁d t, y_d = y₀ + A sin(ω(x_d − x₀)), θ_d = atan f′."""
    u1 = -lp["speed_x_mps"] if lp["reverse"] else lp["speed_x_mps"]
    w = 2 * math.pi / lp["wavelength_m"]
    s = u1 * t
    return lp["start_x_m"] + s, lp["start_y_m"] + lp["amplitude_m"] * math.sin(w * s), math.atan(
        lp["amplitude_m"] * w * math.cos(w * s))


def tracking_errors(lp: dict, rows, rate: float) -> dict:
    """How far the formation's rear point (the follower's reference point) and the bar's heading are
    from the reference, as tacit's metrics measure them: at t = 0 and over the last half of the run."""
    col = {c: i for i, c in enumerate(COLUMNS)}
    tail_from = (len(rows) - 1) // 2
    out = {"initial_position_error_m": 0.0, "tail_max_position_error_m": 0.0, "tail_max_abs_heading_error_rad": 0.0}
    for k, r in enumerate(rows):
        x_d, y_d, th_d = sine_reference(lp, k / rate)
        e = math.hypot(r[col["x_f"]] - x_d, r[col["y_f"]] - y_d)
        if k == 0:
            out["initial_position_error_m"] = e
        if k >= tail_from:
            out["tail_max_position_error_m"] = max(out["tail_max_position_error_m"], e)
            h = abs(wrap(r[col["theta"]] - th_d))
            out["tail_max_abs_heading_error_rad"] = max(out["tail_max_abs_heading_error_rad"], h)
    return out


def summarise(sc, doc, plant: Plant, rows, violations, min_margin, max_compression, max_phi_l, opts) -> dict:
    """Scenario A's claims on this run, with the bounds of tacit's own (host-sim/src/mobile/claims.rs)."""
    fp = sc.follower_params
    last = dict(zip(COLUMNS, rows[-1]))
    l_d = plant.natural_length - fp["force_desired_n"] / plant.k_force
    align = math.asin(fp["rho_tau_inf_nm"] / plant.k_torque)
    settle = fp["rho_f_inf_n"] / plant.k_force
    claims = [
        ("0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the first (Theorem 2.1)", violations == 0,
         f"{violations} violations in {len(rows) - 1} samples, min margin {min_margin:.3f}"),
        (f"the follower aligns: final |φ_f| < asin(ρ_τ∞/K_T) = {align:.4f} rad (2.23)",
         abs(last["phi_f"]) < align, f"final |φ_f| = {abs(last['phi_f']):.2e} rad"),
        (f"the distance settles: 0 < L_d − L < ρ_f∞/K_F = {settle:.4f} m (2.20)",
         0 < l_d - last["L"] < settle, f"final L − L_d = {last['L'] - l_d:.2e} m"),
        (f"the contact holds: compression ≤ {plant.max_compression} m", max_compression <= plant.max_compression,
         f"max compression {max_compression:.4f} m"),
    ]
    leader = doc.get("leader", {})
    if leader.get("law") in ("closed-loop", "tracking"):
        claims.append(("|φ_l| < π/2 throughout", max_phi_l < math.pi / 2, f"max |φ_l| = {max_phi_l:.3f} rad"))
    if leader.get("law") == "closed-loop":
        l_bar = leader.get("bar_length_desired_m", plant.natural_length)
        z1 = last["x_l"] - l_bar * math.cos(last["theta"])
        bound = leader.get("stop_bound_m", 0.01) + settle + 1e-3
        claims.append((f"z₁ converges to within b₁ (+ bar error): |z₁| ≤ {bound:.4f} m (2.72)", abs(z1) <= bound,
                       f"final |z₁| = {abs(z1):.4f} m"))
        claims.append(("θ and φ_l converge near 0 (within 0.05 rad)",
                       abs(last["theta"]) < 0.05 and abs(last["phi_l"]) < 0.05,
                       f"final θ = {last['theta']:.4f}, φ_l = {last['phi_l']:.4f} rad"))
    tracking = None
    if leader.get("law") == "tracking":
        tracking = tracking_errors(sc.leader_params, rows, sc.control_rate_hz)
        claims.append((
            "over the last half the formation tracks its reference: position within 2 cm, heading within 0.03 rad",
            tracking["tail_max_position_error_m"] < 0.02 and tracking["tail_max_abs_heading_error_rad"] < 0.03,
            f"from {tracking['initial_position_error_m']:.3f} m off at t = 0: last half max "
            f"{tracking['tail_max_position_error_m']:.4f} m, {tracking['tail_max_abs_heading_error_rad']:.4f} rad"))
    return {
        "scenario": sc.name,
        "plant": "mujoco " + mujoco.__version__,
        "control_rate_hz": sc.control_rate_hz,
        "steps": len(rows) - 1,
        "motor_bandwidth_hz": opts.motor_bandwidth_hz,
        "friction": opts.friction,
        "funnel_violations_after_first": violations,
        "min_funnel_margin": min_margin,
        "max_abs_phi_l": max_phi_l,
        "max_compression_m": max_compression,
        **({"tracking": tracking} if tracking else {}),
        "claims": [{"claim": c, "holds": h, "measured": m} for c, h, m in claims],
    }


# trace.csv's columns, as `tacit run` writes them for Scenario A.
COLUMNS = ["t", "x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f", "theta", "L", "phi_l", "phi_f", "F", "T", "u_l", "r_l",
           "u_f", "r_f", "xi_f", "xi_tau", "rho_f", "rho_tau", "status_l", "status_f"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--seconds", type=float, default=None, help="run this long instead of the file's duration")
    ap.add_argument("--motor-bandwidth-hz", type=float, default=30.0)
    ap.add_argument("--friction", type=float, default=1.0)
    ap.add_argument("--faults", action="store_true", help="apply the file's [faults] (latency, sensor noise) too")
    ap.add_argument("--out", type=Path, default=None, help="folder for trace.csv and summary.json")
    a = ap.parse_args(argv)
    r = run(a.scenario, Options(a.motor_bandwidth_hz, a.friction, a.seconds, a.faults))
    return write_run(r.summary, r.rows, COLUMNS, a.out)

if __name__ == "__main__":
    sys.exit(main())
