"""A Scenario A file from starts it was not tuned for, on three plants: tacit's own (the robots move
as commanded, or through the file's lag), tacit's with the wheels identified from MuJoCo
(`identify_drive.py`: their lag, in place of the file's, their acceleration limits, and the masses the
bar's force and torque push), and MuJoCo's with the file's `[faults]` applied too (its latency and sensor
noise; see `scenario_a.Options.faults`). For each start: whether the follower keeps its funnel
(Theorem 2.1) and the contact holds on each, and on MuJoCo when the funnel first breaks; then how
often each of tacit's plants predicts MuJoCo's verdict.

The starts are the file's `[initial]` moved by a seeded uniform draw: x_l and y_l by up to ±`--spread`
m, θ by up to ±0.4 rad (φ_l, F and T as the file has them). Each run is `--seconds` long (the
funnel breaks, when it does, within the first second or two).

Run: ``python3 sims/mujoco/grid_a.py scenarios/mobile/a5-closed-loop-backward-pos-robot.toml --starts 30``
(the tacit side runs the `tacit` binary: `$TACIT_BIN`, else `target/release/tacit`).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
from dataclasses import dataclass, asdict
from pathlib import Path

import numpy as np

import identify_drive
import scenario_a

ROOT = Path(__file__).resolve().parents[2]
FUNNEL = "Theorem 2.1"


@dataclass
class Start:
    x_l_m: float
    y_l_m: float
    theta_rad: float


@dataclass
class Verdicts:
    """One start on the three plants: (funnel kept, contact held) on each, and MuJoCo's first break."""

    start: Start
    tacit: tuple[bool, bool]
    limited: tuple[bool, bool]
    mujoco: tuple[bool, bool]
    mujoco_first_break_s: float | None


def starts(text: str, n: int, spread: float, seed: int) -> list[Start]:
    """`n` starts around the file's own, drawn with `seed`."""
    ini = dict(re.findall(r"^(x_l_m|y_l_m|theta_rad) = (\S+)$", text.split("[initial]", 1)[1], re.M))
    rng = np.random.default_rng(seed)
    base = Start(float(ini["x_l_m"]), float(ini["y_l_m"]), float(ini["theta_rad"]))
    return [
        Start(base.x_l_m + rng.uniform(-spread, spread), base.y_l_m + rng.uniform(-spread, spread),
              base.theta_rad + rng.uniform(-0.4, 0.4))
        for _ in range(n)
    ]


def _top(header: str) -> str:
    """The top-level table a header line opens: `leader` for `[leader]` and `[[leader.turns]]`."""
    return header.strip("[] \n").split(".")[0]


def chunks(text: str) -> list[tuple[str, str]]:
    """`text` cut before every table header, each piece with its top-level table's name (`""` for
    the keys before the first header)."""
    parts = re.split(r"(?m)^(?=\[)", text)
    return [(_top(p.split("\n", 1)[0]) if p.startswith("[") else "", p) for p in parts]


def with_leader_of(text: str, other: str) -> str:
    """`text` (its follower, plant, rate and faults) with the `[leader]` (and its sub-tables) and
    `[initial]` of `other`: one follower tuning under another leader law, from that law's start."""
    taken = [c for name, c in chunks(other) if name in ("leader", "initial")]
    out, placed = [], False
    for name, c in chunks(text):
        if name in ("leader", "initial"):
            if not placed:
                out.extend(t if t.endswith("\n\n") else t.rstrip("\n") + "\n\n" for t in taken)
                placed = True
            continue
        out.append(c)
    return "".join(out)


def variant(text: str, s: Start, seconds: float, plant_lines: str = "") -> str:
    """`text` started at `s`, `seconds` long, with `plant_lines` added to its `[plant]` table."""
    head, ini = text.split("[initial]", 1)
    for key, v in asdict(s).items():
        ini = re.sub(rf"^{key} = \S+$", f"{key} = {v!r}", ini, count=1, flags=re.M)
    head = re.sub(r"^duration_s = \S+$", f"duration_s = {seconds!r}", head, count=1, flags=re.M)
    for line in plant_lines.splitlines():
        # A key the file sets (its own `motor_lag_s`) gives way to the identified value.
        head = re.sub(rf"^{line.split(' = ')[0]} = .*\n", "", head, flags=re.M)
    head = head.replace("[plant]\n", "[plant]\n" + plant_lines, 1)
    return head + "[initial]" + ini


def tacit_verdict(path: Path, out: Path) -> tuple[bool, bool]:
    """(funnel kept, contact held) of `tacit run` of `path` in-process."""
    exe = os.environ.get("TACIT_BIN", str(ROOT / "target/release/tacit"))
    subprocess.run([exe, "run", str(path), "--no-plots", "--out", str(out)], capture_output=True, check=False)
    summary = json.loads((out / "summary.json").read_text())
    claims = {c["claim"]: c["holds"] for c in summary["claims"]}
    funnel = next(v for k, v in claims.items() if FUNNEL in k)
    return funnel, summary["metrics"]["contact_failure_ticks"] == 0


def mujoco_verdict(path: Path, seconds: float) -> tuple[tuple[bool, bool], float | None]:
    """(funnel kept, contact held) on MuJoCo, and when the funnel first broke."""
    r = scenario_a.run(str(path), scenario_a.Options(duration_s=seconds, faults=True))
    claims = {c["claim"]: c["holds"] for c in r.summary["claims"]}
    funnel = next(v for k, v in claims.items() if FUNNEL in k)
    contact = next(v for k, v in claims.items() if k.startswith("the contact holds"))
    col = {c: i for i, c in enumerate(scenario_a.COLUMNS)}
    first = next((row[0] for row in r.rows[1:] if abs(row[col["xi_f"]]) >= 1 or abs(row[col["xi_tau"]]) >= 1), None)
    return (funnel, contact), first


def shaped(text: str, shaping: tuple[float, float] | None) -> str:
    """`text` with its leader's commands shaped (`[leader.shaping]`: the largest u̇ in m/s² and ṙ in
    rad/s²), or as it is for `None`."""
    if shaping is None:
        return text
    return text.rstrip("\n") + f"\n\n[leader.shaping]\nmax_accel_mps2 = {shaping[0]}\nmax_yaw_accel_radps2 = {shaping[1]}\n"


def study(path: Path, n: int, seconds: float, spread: float, seed: int, limits: dict,
          leader_from: Path | None = None, shaping: tuple[float, float] | None = None) -> list[Verdicts]:
    text = path.read_text()
    if leader_from is not None:
        text = with_leader_of(text, leader_from.read_text())
    text = shaped(text, shaping)
    plant_lines = "".join(f"{k} = {v}\n" for k, v in limits.items())
    out = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for k, s in enumerate(starts(text, n, spread, seed)):
            plain, limited = tmp / f"s{k}.toml", tmp / f"s{k}-limited.toml"
            plain.write_text(variant(text, s, seconds))
            limited.write_text(variant(text, s, seconds, plant_lines))
            mj, first = mujoco_verdict(plain, seconds)
            out.append(Verdicts(s, tacit_verdict(plain, tmp / f"o{k}"), tacit_verdict(limited, tmp / f"o{k}l"), mj, first))
    return out


# The leader shaping the grid tries on the forward laws: 1 m/s² and 2 rad/s², well inside the wheels'
# limits, so that the follower, which the bar pushes back while it pushes the leader on, keeps up.
FORWARD_SHAPING = (1.0, 2.0)

# The report's grid (`compare.py --grid-starts N`): each follower tuning of the 1 kHz files under every
# leader law of Scenario A, from the law's own start: closed-loop backward (A5) and forward (A4),
# open-loop forward (A2) and backward (A3), and the scripted manoeuvres (A1); the forward laws also
# with their commands shaped. Entries: (file, leader law's file or None, shaping or None).
FOLLOWERS = ("a5-closed-loop-backward-pos-1khz", "a5-closed-loop-backward-pos-robot")
FORWARD = ("a4-closed-loop-forward-pos", "a2-open-loop-forward")
REPORT_GRID = [
    (follower, law, None)
    for follower in FOLLOWERS
    for law in (None, *FORWARD, "a3-open-loop-backward")
] + [(follower, law, FORWARD_SHAPING) for follower in FOLLOWERS for law in FORWARD] + [
    ("a5-closed-loop-backward-pos-robot-500hz", None, None),
    ("a1-follower-manoeuvres-1khz", None, None),
    ("a1-follower-manoeuvres-robot", None, None),
]


def report_grid(scenarios: Path, n: int, seconds: float, spread: float = 1.5, seed: int = 1,
                grid=REPORT_GRID, progress=print) -> dict:
    """Every entry of `grid` (file, leader law's file or None, shaping or None) over `n` starts: what
    `tacit report --mujoco` reads from `grid-a.json`."""
    limits = identify_drive.identify()["plant"]
    out = {"identified": limits, "starts": n, "seconds": seconds, "spread_m": spread, "seed": seed, "grids": []}
    for file, law, shaping in grid:
        mobile = scenarios / "mobile"
        rows = study(mobile / f"{file}.toml", n, seconds, spread, seed, limits,
                     None if law is None else mobile / f"{law}.toml", shaping)
        out["grids"].append({"file": file, "leader_from": law, "shaping": None if shaping is None else list(shaping),
                             "rows": [asdict(r) for r in rows]})
        progress(f"grid: {file}{'' if law is None else ' under ' + law}{_shaping_label(shaping)}: funnel kept on "
                 f"MuJoCo from {sum(r.mujoco[0] for r in rows)} of {len(rows)} starts")
    return out


def _shaping_label(shaping) -> str:
    return "" if not shaping else f", shaped to {shaping[0]} m/s², {shaping[1]} rad/s²"


def agreement(rows: list[Verdicts], side: str) -> float:
    """The share of starts whose funnel verdict on tacit's `side` plant is MuJoCo's."""
    return sum(getattr(r, side)[0] == r.mujoco[0] for r in rows) / max(1, len(rows))


def table(grid: dict) -> str:
    """The markdown table of a `report_grid` result, as docs/wheels-on-mujoco.md shows it."""
    lines = ["| follower tuning | leader law | tacit | limited | MuJoCo | agreement (plain, limited) |",
             "|---|---|---:|---:|---:|---:|"]
    for e in grid["grids"]:
        rows = [Verdicts(Start(**r["start"]), tuple(r["tacit"]), tuple(r["limited"]), tuple(r["mujoco"]),
                         r["mujoco_first_break_s"]) for r in e["rows"]]
        held = [sum(getattr(r, side)[0] for r in rows) for side in ("tacit", "limited", "mujoco")]
        law = ("its own" if e["leader_from"] is None else e["leader_from"]) + _shaping_label(e.get("shaping"))
        lines.append(f"| {e['file']} | {law} | {held[0]} | {held[1]} | {held[2]} | "
                     f"{agreement(rows, 'tacit'):.0%}, {agreement(rows, 'limited'):.0%} |")
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--starts", type=int, default=30)
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--spread", type=float, default=1.5, help="largest offset of x_l and y_l (m)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--leader-from", type=Path, help="take the [leader] law and [initial] start of this file instead")
    ap.add_argument("--shaping", type=float, nargs=2, metavar=("ACCEL", "YAW_ACCEL"),
                    help="shape the leader's commands: the largest u̇ (m/s²) and ṙ (rad/s²)")
    ap.add_argument("--out", type=Path, help="write every start's verdicts as JSON here")
    ap.add_argument("--table", action="store_true",
                    help="print the markdown table of the grid-a.json given as SCENARIO (compare.py writes it)")
    a = ap.parse_args(argv)
    if a.table:
        print(table(json.loads(a.scenario.read_text())))
        return 0
    limits = identify_drive.identify()["plant"]
    shaping = tuple(a.shaping) if a.shaping else None
    rows = study(a.scenario, a.starts, a.seconds, a.spread, a.seed, limits, a.leader_from, shaping)
    held = {side: sum(getattr(r, side)[0] for r in rows) for side in ("tacit", "limited", "mujoco")}
    law = (f" under the leader of {a.leader_from.name}" if a.leader_from else "") + _shaping_label(shaping)
    print(f"{a.scenario.name}{law}: {len(rows)} starts, {a.seconds} s each; identified {limits}")
    for side, label in (("tacit", "tacit's plant"), ("limited", "tacit's limited plant"), ("mujoco", "MuJoCo")):
        print(f"  funnel kept on {label}: {held[side]} of {len(rows)}")
    print(f"  tacit's plant predicts MuJoCo's verdict on {agreement(rows, 'tacit'):.0%} of the starts, "
          f"the limited plant on {agreement(rows, 'limited'):.0%}")
    if a.out:
        a.out.write_text(json.dumps([asdict(r) for r in rows], indent=1))
        print(f"  wrote {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
