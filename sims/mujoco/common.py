"""What the MuJoCo runners share: stepping with the derived state kept current, angle wrapping and
writing a run as `tacit run` does."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path


def step(mujoco, m, d) -> None:
    """One physics step, then the position- and velocity-derived quantities (`xpos`, `xquat`, `xmat`,
    `cvel`, what `mj_objectVelocity` reads) brought up to the new `qpos`/`qvel`.

    `mj_step` computes them at the start of the step and then advances `qpos`, so after it the two
    disagree by one step; a runner that read the bar from `qpos` and a hand from `xpos` would mix two
    instants (a grasp spring of 2·10⁴ N/m turns that into a force error of about a newton)."""
    mujoco.mj_step(m, d)
    mujoco.mj_kinematics(m, d)
    mujoco.mj_comPos(m, d)
    mujoco.mj_comVel(m, d)


def wrap(a: float) -> float:
    """`a` in (−π, π]."""
    return math.atan2(math.sin(a), math.cos(a))


def write_run(summary: dict, rows: list, columns: list[str], out: Path | None) -> int:
    """Writes `trace.csv` and `summary.json` into `out` (default `out/<scenario>-mujoco`), prints the
    claims, and returns the exit status: 0 when every claim holds, else 1."""
    out = out or Path("out") / (summary["scenario"] + "-mujoco")
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "trace.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(columns)
        w.writerows(rows)
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    for c in summary["claims"]:
        print(f"  [{'holds' if c['holds'] else 'FAILS'}] {c['claim']}: {c['measured']}")
    print(f"  wrote {out / 'trace.csv'} and {out / 'summary.json'}")
    return 0 if all(c["holds"] for c in summary["claims"]) else 1


def lockstep(sc, timestep_s: float, duration_s: float | None) -> tuple[float, float, int, int]:
    """The run's clock: (rate, control period, physics steps per period, ticks) for `sc` run for
    `duration_s` (its file's duration when None)."""
    rate = sc.control_rate_hz
    dt = 1.0 / rate
    duration = duration_s if duration_s is not None else sc.duration_s
    return rate, dt, max(1, round(dt / timestep_s)), int(round(duration * rate))


def configured(sc, leader, follower):
    """`leader` and `follower` configured with the file's own tables, at its rate."""
    leader.configure(sc.control_rate_hz, sc.leader_params, sc.hold_ticks)
    follower.configure(sc.control_rate_hz, sc.follower_params, sc.hold_ticks)
    return leader, follower
