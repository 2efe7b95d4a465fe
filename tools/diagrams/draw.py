#!/usr/bin/env python3
"""The guide's two geometry diagrams, as SVG, from plain Python (no dependencies).

    python3 tools/diagrams/draw.py [--out DIR]     # default: book/src/images

writes scenario-a.svg (two unicycles and the bar, thesis §2.1: (2.2)-(2.11)) and scenario-b.svg
(two mobile manipulators holding one object, thesis §3.1: (3.1)-(3.3)). The output is a pure
function of this file; tests/tests/diagrams.rs checks that the committed SVGs equal what it writes.
"""

import argparse
import math
import pathlib
import re

INK, LEADER, FOLLOWER, BAR, FORCE, FRAME = "#222", "#1f5fbf", "#c0392b", "#6b4f2a", "#27ae60", "#777"


def f(v):
    """A coordinate, fixed to one decimal so the text never depends on float printing."""
    return f"{v:.1f}"


class Svg:
    def __init__(self, w, h, title):
        self.w, self.h, self.parts = w, h, []
        self.parts.append(f'<title>{title}</title>')
        self.parts.append(
            '<defs>'
            + "".join(
                f'<marker id="arrow-{n}" viewBox="0 0 10 10" refX="9" refY="5" markerWidth="7" '
                f'markerHeight="7" orient="auto-start-reverse"><path d="M0,0 L10,5 L0,10 z" fill="{c}"/></marker>'
                for n, c in (("ink", INK), ("leader", LEADER), ("follower", FOLLOWER), ("force", FORCE), ("frame", FRAME))
            )
            + "</defs>"
        )
        self.parts.append(f'<rect width="{w}" height="{h}" fill="white"/>')

    def p(self, x, y):
        """Maths coordinates (y up, origin bottom left) to the SVG's (y down)."""
        return f(x), f(self.h - y)

    def line(self, a, b, color=INK, width=1.5, dash=None, arrow=None):
        (x1, y1), (x2, y2) = self.p(*a), self.p(*b)
        extra = f' stroke-dasharray="{dash}"' if dash else ""
        extra += f' marker-end="url(#arrow-{arrow})"' if arrow else ""
        self.parts.append(
            f'<line x1="{x1}" y1="{y1}" x2="{x2}" y2="{y2}" stroke="{color}" stroke-width="{width}"{extra}/>'
        )

    def poly(self, pts, fill, stroke=INK, width=1.2, opacity=1.0):
        d = " ".join(",".join(self.p(*q)) for q in pts)
        self.parts.append(
            f'<polygon points="{d}" fill="{fill}" fill-opacity="{opacity}" stroke="{stroke}" stroke-width="{width}"/>'
        )

    def circle(self, c, r, fill, stroke=INK):
        x, y = self.p(*c)
        self.parts.append(f'<circle cx="{x}" cy="{y}" r="{f(r)}" fill="{fill}" stroke="{stroke}" stroke-width="1.2"/>')

    def arc(self, c, r, a0, a1, color=INK, arrow=None):
        """An arc about c from angle a0 to a1 (radians, counter-clockwise positive)."""
        x0, y0 = self.p(c[0] + r * math.cos(a0), c[1] + r * math.sin(a0))
        x1, y1 = self.p(c[0] + r * math.cos(a1), c[1] + r * math.sin(a1))
        large = 1 if abs(a1 - a0) > math.pi else 0
        sweep = 0 if a1 > a0 else 1
        extra = f' marker-end="url(#arrow-{arrow})"' if arrow else ""
        self.parts.append(
            f'<path d="M{x0},{y0} A{f(r)},{f(r)} 0 {large} {sweep} {x1},{y1}" fill="none" '
            f'stroke="{color}" stroke-width="1.3"{extra}/>'
        )

    def text(self, at, s, color=INK, size=15, anchor="middle", italic=True):
        """A label; `_x` (letters and digits) is set as a subscript, as the thesis writes it."""
        x, y = self.p(*at)
        style = ' font-style="italic"' if italic else ""
        s = re.sub(r"_([A-Za-z0-9]+)", r'<tspan baseline-shift="sub" font-size="72%">\1</tspan>', s)
        self.parts.append(
            f'<text x="{x}" y="{y}" fill="{color}" font-family="DejaVu Serif, serif" font-size="{size}" '
            f'text-anchor="{anchor}" dominant-baseline="middle"{style}>{s}</text>'
        )

    def render(self):
        body = "\n".join(self.parts)
        return (
            f'<svg xmlns="http://www.w3.org/2000/svg" width="{self.w}" height="{self.h}" '
            f'viewBox="0 0 {self.w} {self.h}">\n{body}\n</svg>\n'
        )


def along(p, a, d):
    return (p[0] + d * math.cos(a), p[1] + d * math.sin(a))


def rect(c, a, length, width):
    """The corners of a length × width rectangle centred on c, its long side along a."""
    hl, hw = length / 2, width / 2
    ca, sa = math.cos(a), math.sin(a)
    return [(c[0] + ca * x - sa * y, c[1] + sa * x + ca * y) for x, y in ((hl, hw), (-hl, hw), (-hl, -hw), (hl, -hw))]


def legend(s, at, step, lines):
    """`lines` from `at` upwards, `step` apart: a figure's key to its symbols."""
    for k, line in enumerate(lines):
        s.text((at[0], at[1] - step * k), line, INK, 12.5, "start", italic=False)


def unicycle(s, c, heading, color, name):
    """A differential-drive robot: body, two wheels, its heading arrow and its own x axis label."""
    s.poly(rect(c, heading, 70, 46), color, opacity=0.18, stroke=color)
    for side in (1, -1):
        w = along(c, heading + math.pi / 2, side * 27)
        s.poly(rect(w, heading, 30, 9), INK)
    s.circle(c, 3.5, INK)
    s.line(c, along(c, heading, 95), color, 2, arrow=name)


def scenario_a():
    s = Svg(860, 430, "Scenario A: the leader, the follower, the bar and the contact")
    theta, phi_l, phi_f, length = math.radians(22), math.radians(34), math.radians(20), 340
    theta_l, theta_f = theta + phi_l, theta - phi_f  # (2.4), (2.5)
    pf = (210, 120)
    pl = along(pf, theta, length)
    # The inertial frame.
    o = (30, 30)
    s.line(o, (o[0] + 60, o[1]), FRAME, arrow="frame")
    s.line(o, (o[0], o[1] + 60), FRAME, arrow="frame")
    s.text((o[0] + 72, o[1]), "x", FRAME)
    s.text((o[0], o[1] + 74), "y", FRAME)
    s.text((o[0] + 84, o[1]), "inertial frame", FRAME, 12, "start", italic=False)
    # The bar, hinged freely at the leader (φ_l), pressed on the follower through the compliant contact.
    contact = along(pf, theta, 40)
    s.poly(rect(along(contact, theta, (length - 40) / 2), theta, length - 40, 10), BAR, stroke=BAR, opacity=0.55)
    zig = [along(pf, theta, 8 + 4 * k) for k in range(9)]
    spring = [along(q, theta + math.pi / 2, (6 if k % 2 else -6) if 0 < k < 8 else 0) for k, q in enumerate(zig)]
    for a, b in zip(spring, spring[1:]):
        s.line(a, b, BAR, 1.6)
    s.circle(pl, 6, "white", BAR)
    unicycle(s, pl, theta_l, LEADER, "leader")
    unicycle(s, pf, theta_f, FOLLOWER, "follower")
    s.text(along(pl, theta_l + 0.35, 118), "leader (x_l, y_l, θ_l)", LEADER, 14, "start")
    s.text((pf[0] + 30, pf[1] - 95), "follower (x_f, y_f, θ_f)", FOLLOWER, 14, "start")
    s.text(along(along(pf, theta, 215), theta + math.pi / 2, 20), "the bar", BAR, 13, italic=False)
    s.text(along(along(pf, theta, 20), theta - math.pi / 2, 30), "contact", BAR, 12, italic=False)
    # θ: the bar's angle to the x axis, drawn at a point of the bar.
    m = along(pf, theta, 150)
    s.line(m, (m[0] + 110, m[1]), FRAME, 1, dash="4 4")
    s.arc(m, 90, 0, theta, FRAME)
    s.text(along(m, theta / 2, 104), "θ", INK)
    # φ_f = θ − θ_f at the follower, φ_l = θ_l − θ at the leader (dashed: the bar's direction there).
    s.line(pl, along(pl, theta, 110), FRAME, 1, dash="4 4")
    s.arc(pl, 72, theta, theta_l, LEADER)
    s.text(along(pl, theta + phi_l / 2, 90), "φ_l", LEADER)
    s.line(pf, along(pf, theta, 120), FRAME, 1, dash="4 4")
    s.arc(pf, 80, theta_f, theta, FOLLOWER)
    s.text(along(pf, theta_f + phi_f / 2, 97), "φ_f", FOLLOWER)
    # L: the distance between the robots' reference points, parallel to the bar.
    side = theta + math.pi / 2
    a, b = along(pf, side, 70), along(pl, side, 70)
    s.line(along(pf, side, 30), along(pf, side, 78), FRAME, 0.8)
    s.line(along(pl, side, 14), along(pl, side, 78), FRAME, 0.8)
    s.line(a, b, INK, 1, arrow="ink")
    s.line(b, a, INK, 1, arrow="ink")
    s.text(along(along(pf, theta, length / 2), side, 84), "L", INK, 16)
    # F and T on the follower: compression along the bar pushes it back, T = T(φ_f) about its axis.
    s.line(along(pf, theta + math.pi, 10), along(pf, theta + math.pi, 88), FORCE, 2.4, arrow="force")
    s.text(along(pf, theta + math.pi, 104), "F", FORCE, 17)
    s.arc(pf, 42, math.radians(250), math.radians(330), FORCE, arrow="force")
    s.text(along(pf, math.radians(290), 58), "T", FORCE, 17)
    # The legend.
    legend(s, (560, 150), 19, (
        "θ   the bar's angle in the inertial frame",
        "φ_l = θ_l − θ   (2.4), measured by the leader",
        "φ_f = θ − θ_f   (2.5)",
        "L   the robots' distance; L_o at rest",
        "F = F(L_o − L) ≥ 0, along the bar   (2.6)",
        "T = T(φ_f), about the follower's axis   (2.10)",
        "the follower senses F, T and its own odometry",
    ))
    return s.render()


def link_chain(s, base, joints, color):
    """A planar arm from `base` through the points `joints`; returns the last point (the hand)."""
    prev = base
    for j in joints:
        s.line(prev, j, color, 5)
        s.circle(j, 4.5, "white", color)
        prev = j
    return prev


def frame(s, at, a, name, size=40, color=FRAME, label=None):
    """A frame's x and y axes at `at`, turned by `a`; its name at `label` (by default past x)."""
    s.line(at, along(at, a, size), color, 1.4, arrow="frame")
    s.line(at, along(at, a + math.pi / 2, size), color, 1.4, arrow="frame")
    s.text(label or along(along(at, a, size), a - math.pi / 2, 12), name, color, 13)


def scenario_b():
    s = Svg(820, 430, "Scenario B: two mobile manipulators holding one object")
    o = (360, 40)
    s.line(o, (o[0] + 60, o[1]), FRAME, arrow="frame")
    s.line(o, (o[0], o[1] + 60), FRAME, arrow="frame")
    s.text((o[0] + 72, o[1]), "x", FRAME)
    s.text((o[0], o[1] + 74), "y", FRAME)
    s.text((o[0] + 84, o[1]), "inertial frame {I}", FRAME, 12, "start", italic=False)
    rz = math.radians(8)
    po = (410, 250)
    half = 150
    grasp_l, grasp_f = along(po, rz, half - 14), along(po, rz + math.pi, half - 14)
    s.poly(rect(po, rz, 2 * half, 22), BAR, stroke=BAR, opacity=0.5)
    s.text(along(po, rz + math.pi / 2, 62), "the object", BAR, 13, italic=False)
    frame(s, po, rz, "{O}", 46, BAR, label=along(po, rz - 1.2, 30))
    s.text(along(po, rz - 2.0, 30), "p_o", BAR, 15)
    for base, hand, color, i, elbow, label in (
        ((660, 100), grasp_l, LEADER, "l", (710, 200), (700, 40)),
        ((160, 100), grasp_f, FOLLOWER, "f", (105, 200), (150, 40)),
    ):
        yaw = math.radians(12 if i == "l" else -10)
        s.poly(rect(base, yaw, 90, 70), color, stroke=color, opacity=0.18)
        for dx, dy in ((-30, -28), (30, -28), (-30, 28), (30, 28)):
            c = (base[0] + dx * math.cos(yaw) - dy * math.sin(yaw), base[1] + dx * math.sin(yaw) + dy * math.cos(yaw))
            s.circle(c, 7, "white", INK)
        frame(s, base, yaw, "{B_" + i + "}", 30, color, label=along(base, yaw - 2.3, 24))
        shoulder = along(base, yaw + math.pi / 2, 24)
        mid = ((elbow[0] + hand[0]) / 2 + (25 if i == "l" else -25), (elbow[1] + hand[1]) / 2 + 10)
        link_chain(s, shoulder, [elbow, mid, hand], color)
        frame(s, hand, rz, "{G_" + i + "}", 30, color, label=(hand[0], hand[1] + 46))
        s.line(po, hand, INK, 1, dash="3 3", arrow="ink")
        role = "leader" if i == "l" else "follower"
        s.text(label, f"{role}: q_{i}, wrist wrench F_{i}", color, 12.5, italic=False)
    s.text(along(along(po, rz, 70), rz - math.pi / 2, 14), "l_l", INK, 14)
    s.text(along(along(po, rz + math.pi, 70), rz - math.pi / 2, 14), "l_f", INK, 14)
    legend(s, (250, 410), 18, (
        "base: two prismatic joints and a revolute one, then the arm: q_i",
        "p_i = f(q_i): the hand's pose, i ∈ {l, f}   (3.1)",
        "p_o = p_i − l_i: the object's pose from each grasp   (3.2)",
        "ṗ_i = J_oi ṗ_o: rigid grasps   (3.3); each robot senses only q_i and F_i",
    ))
    return s.render()


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    here = pathlib.Path(__file__).resolve().parent
    ap.add_argument("--out", type=pathlib.Path, default=here.parent.parent / "book" / "src" / "images")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    for name, svg in (("scenario-a.svg", scenario_a()), ("scenario-b.svg", scenario_b())):
        (args.out / name).write_text(svg, encoding="utf-8")
        print(args.out / name)


if __name__ == "__main__":
    main()
