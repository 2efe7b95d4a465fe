"""A small Scenario A plant, written from the guide's description (not from tacit-sim's code):
two unicycles joined by a compliant bar.

- leader at p_l = (x_l, y_l) with heading theta_l, follower at p_f with heading theta_f; each moves
  as a unicycle, p' = u (cos, sin)(heading), heading' = r;
- the bar runs from p_f to p_l: length L = |p_l - p_f|, heading theta;
- the joint angles: phi_l = theta_l - theta at the leader, phi_f = theta - theta_f at the follower;
- the contact: force F = K_F (L0 - L) while compressed (0 when the bar is at or beyond its natural
  length), torque T = K_T sin(phi_f).

The sign of phi_f is this package's choice: with it the follower's law turns towards the bar for
T > 0 (r_f > 0 reduces phi_f). The scripted leader drives at `speed_mps` and makes each turn as a
raised-cosine rate profile over [start_s, start_s + duration_s] whose integral is `angle_rad`.
Integration is RK4 in f64 over one control period, the commands held (zero-order hold)."""

import math
from dataclasses import dataclass, field


@dataclass
class Contact:
    force_stiffness_n_per_m: float
    torque_stiffness_nm: float
    natural_length_m: float
    max_compression_m: float


@dataclass
class ScriptedLeader:
    speed_mps: float
    turns: list = field(default_factory=list)  # [(start_s, duration_s, angle_rad)]

    def command(self, t: float) -> tuple[float, float]:
        r = 0.0
        for start, dur, angle in self.turns:
            s = t - start
            if dur > 0 and 0.0 <= s < dur:
                r += angle / dur * (1.0 - math.cos(2.0 * math.pi * s / dur))
        return self.speed_mps, r


def _wrap(a: float) -> float:
    return math.atan2(math.sin(a), math.cos(a))


@dataclass
class PlantA:
    contact: Contact
    leader: ScriptedLeader
    # state: x_l, y_l, theta_l, x_f, y_f, theta_f
    state: list
    t: float = 0.0

    @classmethod
    def from_scenario(cls, sc: dict) -> "PlantA":
        p, i, lead = sc["plant"], sc["initial"], sc["leader"]
        if lead.get("law") != "scripted":
            raise ValueError(f"this plant scripts the leader itself; the file's leader law is {lead.get('law')!r}")
        contact = Contact(
            p["force_stiffness_n_per_m"], p["torque_stiffness_nm"], p["natural_length_m"], p["max_compression_m"]
        )
        turns = [(t["start_s"], t["duration_s"], t["angle_rad"]) for t in lead.get("turns", [])]
        leader = ScriptedLeader(lead["speed_mps"], turns)
        theta = i["theta_rad"]
        theta_l = theta + i["phi_l_rad"]
        length = contact.natural_length_m - i["force_n"] / contact.force_stiffness_n_per_m
        phi_f = math.asin(i["torque_nm"] / contact.torque_stiffness_nm)
        x_l, y_l = i["x_l_m"], i["y_l_m"]
        x_f, y_f = x_l - length * math.cos(theta), y_l - length * math.sin(theta)
        return cls(contact, leader, [x_l, y_l, theta_l, x_f, y_f, theta - phi_f])

    def geometry(self, s=None) -> dict:
        x_l, y_l, th_l, x_f, y_f, th_f = self.state if s is None else s
        dx, dy = x_l - x_f, y_l - y_f
        length = math.hypot(dx, dy)
        theta = math.atan2(dy, dx)
        phi_l = _wrap(th_l - theta)
        phi_f = _wrap(theta - th_f)
        c = self.contact
        force = c.force_stiffness_n_per_m * (c.natural_length_m - length) if length < c.natural_length_m else 0.0
        torque = c.torque_stiffness_nm * math.sin(phi_f)
        return {"L": length, "theta": theta, "phi_l": phi_l, "phi_f": phi_f, "F": force, "T": torque}

    def sensors(self) -> dict:
        """The follower's readings now: force, torque, its own odometry (f64; the host rounds to f32)."""
        g = self.geometry()
        _, _, _, x_f, y_f, th_f = self.state
        return {"force_n": g["F"], "torque_nm": g["T"], "odom_x_m": x_f, "odom_y_m": y_f, "odom_theta_rad": th_f}

    def _deriv(self, s, t, u_f, r_f):
        u_l, r_l = self.leader.command(t)
        _, _, th_l, _, _, th_f = s
        return [u_l * math.cos(th_l), u_l * math.sin(th_l), r_l, u_f * math.cos(th_f), u_f * math.sin(th_f), r_f]

    def step(self, dt: float, u_f: float, r_f: float) -> None:
        s, t = self.state, self.t
        k1 = self._deriv(s, t, u_f, r_f)
        k2 = self._deriv([a + dt / 2 * b for a, b in zip(s, k1)], t + dt / 2, u_f, r_f)
        k3 = self._deriv([a + dt / 2 * b for a, b in zip(s, k2)], t + dt / 2, u_f, r_f)
        k4 = self._deriv([a + dt * b for a, b in zip(s, k3)], t + dt, u_f, r_f)
        self.state = [a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1, k2, k3, k4)]
        self.t = t + dt
