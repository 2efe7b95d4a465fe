"""Scenario B2 on MuJoCo: tacit's unchanged B2 arm leader and follower drive two holonomic mobile
manipulators (base x, y, yaw and a 3-link arm, torque-controlled joints) that hold a bar.

Each robot is built from the file's own DH table (`[robot]`: standard DH, T = Rot_z(θ) Trans_z(d)
Trans_x(a) Rot_x(α), each body placed in its link's DH frame with the link's mass, centre of mass and
inertia), so MuJoCo's chain is the one the controllers model. The bar is a body of its own that moves
in the plane (x, y, yaw). Each hand holds it through a stiff grasp, a planar spring-damper between the
hand's frame and the bar's grasp frame (the file's `leader_grasp_*` / `follower_grasp_*`): the
wrench it transmits is what a wrist force/torque sensor reads, and it is the robot's only contact
with the bar. The controllers read their own joints and that wrench, nothing of the other robot.

Run: ``python3 sims/mujoco/scenario_b2.py scenarios/manipulator/b2-planar-transport.toml``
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

# The grasp springs act as applied forces, held over each step: 0.1 ms keeps them well inside the
# step's stability limit (ω h ≈ 0.1 at the hand for the default stiffness).
TIMESTEP_S = 0.0001
# The inertia a grasp spring moves at the hand, for its damping: about the last links' mass and the
# hand's yaw inertia with them.
HAND_MASS_KG = 1.0
HAND_INERTIA_KGM2 = 0.01


@dataclass
class Options:
    """The grasp's stiffness: translational (N/m) and rotational (N·m/rad), damping ratio ζ."""

    grasp_stiffness_n_per_m: float = 2.0e4
    grasp_stiffness_nm_per_rad: float = 2.0e3
    grasp_damping_ratio: float = 0.7
    duration_s: float | None = None
    # The physics step (s); a stiffer grasp needs a shorter one (the springs are held over a step).
    timestep_s: float = TIMESTEP_S

    @staticmethod
    def from_file(doc: dict, duration_s: float | None = None) -> "Options":
        """The grasp of the file's `[plant]` keys (tacit's compliant closed chain, the same model)
        when it has them, else the defaults."""
        p = doc.get("plant", {})
        o = Options(duration_s=duration_s)
        if "grasp_stiffness_n_per_m" in p:
            o.grasp_stiffness_n_per_m = float(p["grasp_stiffness_n_per_m"])
            o.grasp_stiffness_nm_per_rad = float(p["grasp_stiffness_nm_per_rad"])
            o.grasp_damping_ratio = float(p["grasp_damping_ratio"])
        return o


def dh_transform(a: float, alpha: float, d: float, theta: float) -> np.ndarray:
    """Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st], [0, sa, ca, d], [0, 0, 0, 1.0]])


def quat(r: np.ndarray) -> str:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r).flatten())
    return " ".join(f"{x:.17g}" for x in q)


def vec(v) -> str:
    return " ".join(f"{float(x):.17g}" for x in v)


def robot_xml(name: str, robot: dict) -> str:
    """One robot as nested bodies, each in its DH frame at q = 0; the joint moves about (or along)
    the previous frame's z, expressed in the body's own frame."""
    b = robot["base"]
    base = np.array([[b[0], b[1], b[2], b[3]], [b[4], b[5], b[6], b[7]], [b[8], b[9], b[10], b[11]], [0, 0, 0, 1.0]])
    out = f'<body name="{name}_base" pos="{vec(base[:3, 3])}" quat="{quat(base[:3, :3])}">\n'
    close = "</body>\n"
    for i, link in enumerate(robot["links"]):
        a, alpha, d, theta = link["dh"]
        s = dh_transform(a, alpha, d, theta)
        r_s, p_s = s[:3, :3], s[:3, 3]
        axis = r_s.T @ np.array([0.0, 0.0, 1.0])
        anchor = -r_s.T @ p_s
        kind = "hinge" if link["joint"] == "Revolute" else "slide"
        inertia = link.get("inertia_kgm2", [1e-4, 1e-4, 1e-4])
        out += (
            f'<body name="{name}_{i + 1}" pos="{vec(p_s)}" quat="{quat(r_s)}">\n'
            f'<joint name="{name}_q{i + 1}" type="{kind}" pos="{vec(anchor)}" axis="{vec(axis)}" limited="false"/>\n'
            f'<inertial pos="{vec(link["com_m"])}" mass="{link["mass_kg"]}" diaginertia="{vec(inertia)}"/>\n'
        )
        close += "</body>\n"
    return out + close


def model_xml(doc: dict, object_pose, timestep_s: float = TIMESTEP_S) -> str:
    robot, obj = doc["robot"], doc["object"]
    g = robot.get("gravity_mps2", [0.0, 0.0, 0.0])
    x, y, yaw = object_pose
    joints = "\n".join(
        f'<joint name="object_{n}" type="{t}" axis="{ax}"/>'
        for n, t, ax in (("x", "slide", "1 0 0"), ("y", "slide", "0 1 0"), ("yaw", "hinge", "0 0 1"))
    )
    acts = "\n".join(
        f'<motor name="{who}_m{i + 1}" joint="{who}_q{i + 1}"/>' for who in ("leader", "follower") for i in range(6)
    )
    return f"""<mujoco model="tacit-scenario-b2">
  <option timestep="{timestep_s}" integrator="RK4" gravity="{vec(g)}"/>
  <worldbody>
    {robot_xml("leader", robot)}
    {robot_xml("follower", robot)}
    <body name="object" pos="0 0 0">
      {joints}
      <inertial pos="0 0 0" mass="{obj["mass_kg"]}" diaginertia="{vec(obj["inertia_kgm2"])}"/>
    </body>
  </worldbody>
  <actuator>
    {acts}
  </actuator>
</mujoco>
"""



@dataclass
class Result:
    rows: list = field(default_factory=list)
    summary: dict = field(default_factory=dict)


def run(scenario_path: str, opts: Options) -> Result:
    """Steps MuJoCo and both arm controllers in lockstep at the file's control rate."""
    doc = tomllib.loads(Path(scenario_path).read_text())
    sc = tacit.load(scenario_path)
    if sc.kind != "manipulator-planar":
        raise SystemExit(f"{scenario_path}: a {sc.kind} file; this runner takes B2 (manipulator-planar) files")
    obj = doc["object"]
    m = mujoco.MjModel.from_xml_string(model_xml(doc, doc["initial"]["object_pose"], opts.timestep_s))
    d = mujoco.MjData(m)
    ini = sc.initial_joints
    q_adr = {w: [m.jnt_qposadr[m.joint(f"{w}_q{i + 1}").id] for i in range(6)] for w in ("leader", "follower")}
    v_adr = {w: [m.jnt_dofadr[m.joint(f"{w}_q{i + 1}").id] for i in range(6)] for w in ("leader", "follower")}
    o_q = [m.jnt_qposadr[m.joint(f"object_{n}").id] for n in ("x", "y", "yaw")]
    o_v = [m.jnt_dofadr[m.joint(f"object_{n}").id] for n in ("x", "y", "yaw")]
    for w in ("leader", "follower"):
        for k in range(6):
            d.qpos[q_adr[w][k]] = ini[w]["q"][k]
            d.qvel[v_adr[w][k]] = ini[w]["qd"][k]
    for k, v in enumerate(doc["initial"]["object_pose"]):
        d.qpos[o_q[k]] = v
    mujoco.mj_forward(m, d)

    rate, dt, sub, ticks = lockstep(sc, opts.timestep_s, opts.duration_s)
    lead, fol = configured(sc, tacit.PlanarArmLeader(), tacit.PlanarArmFollower())

    hands = {w: m.body(f"{w}_6").id for w in ("leader", "follower")}
    motors = {w: [m.actuator(f"{w}_m{i + 1}").id for i in range(6)] for w in ("leader", "follower")}
    b_obj = m.body("object").id
    grasp = {
        "leader": (np.array(obj["leader_grasp_m"][:2]), obj["leader_grasp_rpy_rad"][2]),
        "follower": (np.array(obj["follower_grasp_m"][:2]), obj["follower_grasp_rpy_rad"][2]),
    }
    # Damping from ζ on what the spring moves at the hand.
    kt, kr = opts.grasp_stiffness_n_per_m, opts.grasp_stiffness_nm_per_rad
    dtr = 2 * opts.grasp_damping_ratio * math.sqrt(kt * HAND_MASS_KG)
    drr = 2 * opts.grasp_damping_ratio * math.sqrt(kr * HAND_INERTIA_KGM2)
    vel6 = np.zeros(6)

    def hand_state(w):
        b = hands[w]
        p = d.xpos[b][:2].copy()
        r = d.xmat[b].reshape(3, 3)
        yaw = math.atan2(r[1, 0], r[0, 0])
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel6, 0)
        return p, yaw, vel6[3:5].copy(), float(vel6[2])

    def grasp_wrenches():
        """The wrench each grasp's spring exerts on its hand (fx, fy, mz about the hand's origin,
        world axes), and the point it acts at on the bar."""
        ox, oy, oyaw = (float(d.qpos[a]) for a in o_q)
        ovx, ovy, ow = (float(d.qvel[a]) for a in o_v)
        c, s = math.cos(oyaw), math.sin(oyaw)
        out = {}
        for w in ("leader", "follower"):
            g, gyaw = grasp[w]
            r = np.array([c * g[0] - s * g[1], s * g[0] + c * g[1]])
            pg = np.array([ox, oy]) + r
            vg = np.array([ovx - ow * r[1], ovy + ow * r[0]])
            ph, yh, vh, wh = hand_state(w)
            f = kt * (pg - ph) + dtr * (vg - vh)
            mz = kr * wrap(oyaw + gyaw - yh) + drr * (ow - wh)
            out[w] = (np.array([f[0], f[1], mz]), pg)
        return out

    res = Result()
    worst_track = np.zeros(3)
    max_f = max_m = 0.0
    min_margin = math.inf
    violations = 0
    faults = 0
    for k in range(ticks + 1):
        t = k * dt
        wr = grasp_wrenches()
        qs = {w: [float(d.qpos[a]) for a in q_adr[w]] for w in q_adr}
        qds = {w: [float(d.qvel[a]) for a in v_adr[w]] for w in v_adr}
        cl = lead.step(qs["leader"], qds["leader"], list(wr["leader"][0]))
        cf = fol.step(qs["follower"], qds["follower"], list(wr["follower"][0]))
        pose = np.array([float(d.qpos[a]) for a in o_q])
        desired = np.asarray(cl.desired)
        e = pose - desired
        e[2] = wrap(e[2])
        worst_track = np.maximum(worst_track, np.abs(e))
        for w in ("leader", "follower"):
            max_f = max(max_f, float(np.hypot(*wr[w][0][:2])))
            max_m = max(max_m, abs(float(wr[w][0][2])))
        if k < ticks:  # tacit's run judges its `ticks` samples; the last row is the state after them
            min_margin = min(min_margin, cf.funnel_margin)
            violations += cf.funnel_margin <= 0
        faults += cl.mode == "Fault" or cf.mode == "Fault"
        res.rows.append((t, *pose, *desired, *np.asarray(cf.desired), *wr["leader"][0], *wr["follower"][0],
                         cf.funnel_margin, cl.status_word, cf.status_word))
        if k == ticks:
            break
        for i in range(6):
            d.ctrl[motors["leader"][i]] = cl.torque[i]
            d.ctrl[motors["follower"][i]] = cf.torque[i]
        for k_sub in range(sub):
            d.qfrc_applied[:] = 0.0
            # The first substep starts from the state the wrist readings were taken at.
            for w, (wrench, pg) in (wr if k_sub == 0 else grasp_wrenches()).items():
                ph = d.xpos[hands[w]].copy()
                f3 = np.array([wrench[0], wrench[1], 0.0])
                # On the hand at its origin; the opposite on the bar at its grasp point.
                mujoco.mj_applyFT(m, d, f3, np.array([0, 0, wrench[2]]), ph, hands[w], d.qfrc_applied)
                pg3 = np.array([pg[0], pg[1], d.xpos[b_obj][2]])
                mujoco.mj_applyFT(m, d, -f3, np.array([0, 0, -wrench[2]]), pg3, b_obj, d.qfrc_applied)
            step(mujoco, m, d)

    # The claims of tacit's own B2 run (host-sim/src/arms/mod.rs, judge_measured), worded alike so that
    # `tacit report --mujoco` can set them side by side.
    c = doc.get("claims", {})
    bound = c.get("max_tracking_error", [0.02, 0.02, 0.04])
    max_force, max_moment = c.get("max_grasp_force_n", 30.0), c.get("max_grasp_moment_nm", 5.0)
    claims = [
        (f"tracking |p_o − p_dl| within {bound} at every sample", bool(np.all(worst_track <= bound)),
         f"max |p_o − p_dl| = [{', '.join(f'{x:.2g}' for x in worst_track)}] (m; rad for rotations)"),
        (f"grasp forces ≤ {max_force:g} N", max_f <= max_force, f"max {max_f:.3g} N"),
        (f"grasp moments ≤ {max_moment:g} N·m", max_m <= max_moment, f"max {max_m:.3g} N·m"),
        ("no controller fault", faults == 0, f"{faults} fault ticks"),
        ("estimation error inside ρ at every sample", violations == 0,
         f"{violations} violations in {ticks} samples, max |ξ| = {1 - min_margin:.3g} "
         "(the follower's own ξ, its hand taken for the bar)"),
    ]
    res.summary = {
        "scenario": sc.name,
        "plant": "mujoco " + mujoco.__version__,
        "control_rate_hz": rate,
        "steps": ticks,
        "grasp": {"stiffness_n_per_m": kt, "stiffness_nm_per_rad": kr, "damping_ratio": opts.grasp_damping_ratio},
        "max_abs_e_track": worst_track.tolist(),
        "max_grasp_force_n": max_f,
        "max_grasp_moment_nm": max_m,
        "claims": [{"claim": a, "holds": h, "measured": s} for a, h, s in claims],
    }
    return res


COLUMNS = ["t", "x", "y", "yaw", "xd_l", "yd_l", "yawd_l", "xd_f", "yd_f", "yawd_f", "fx_l", "fy_l", "mz_l",
           "fx_f", "fy_f", "mz_f", "funnel_margin_f", "status_l", "status_f"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--seconds", type=float, default=None, help="run this long instead of the file's duration")
    ap.add_argument("--grasp-stiffness", type=float, default=None,
                    help="N/m (the rotational one is a tenth, N·m/rad); default: the file's [plant] grasp keys, else 2e4")
    ap.add_argument("--out", type=Path, default=None, help="folder for trace.csv and summary.json")
    a = ap.parse_args(argv)
    opts = Options.from_file(tomllib.loads(Path(a.scenario).read_text()), a.seconds)
    if a.grasp_stiffness is not None:
        opts.grasp_stiffness_n_per_m, opts.grasp_stiffness_nm_per_rad = a.grasp_stiffness, a.grasp_stiffness / 10
    r = run(a.scenario, opts)
    return write_run(r.summary, r.rows, COLUMNS, a.out)

if __name__ == "__main__":
    sys.exit(main())
