"""One start of the grid study on MuJoCo, with and without the follower's force noise: whether the
funnel holds, its least margin 1 − |ξ|, and how much the wheels slip. What docs/wheels-on-mujoco.md
cites for the starts on which tacit's identified plant and MuJoCo disagree.

    python3 sims/mujoco/noise_slip.py scenarios/mobile/a5-closed-loop-backward-pos-robot.toml \\
        --leader-from scenarios/mobile/a4-closed-loop-forward-pos.toml --shaping 1 2 --start 0 --seconds 1.2

`--start K` is the K-th of `grid_a.starts` (30 starts, spread 1.5 m, seed 1, as the report's grid);
the file's `[faults]` are applied on MuJoCo as in the grid, once as they are and once with the
noise of the `force_n` channel set to 0.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
from pathlib import Path

import grid_a
import scenario_a


def without_force_noise(text: str) -> str:
    """`text` with the follower's `force_n` channel noiseless (its other faults kept)."""
    return re.sub(r'(channel = "force_n"\nnoise_sigma = )\S+', r"\g<1>0.0", text)


def measure(text: str, start: grid_a.Start, seconds: float) -> dict:
    """The MuJoCo run of `text` from `start`: funnel kept, least margin, and the wheels' slip."""
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "start.toml"
        path.write_text(grid_a.variant(text, start, seconds))
        r = scenario_a.run(str(path), scenario_a.Options(duration_s=seconds, faults=True))
    claims = {c["claim"]: c["holds"] for c in r.summary["claims"]}
    funnel = next(v for k, v in claims.items() if grid_a.FUNNEL in k)
    return {"funnel": funnel, "min_margin": r.summary["min_funnel_margin"], **r.summary["wheel_slip"]}


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--leader-from", type=Path, help="take the [leader] law and [initial] start of this file")
    ap.add_argument("--shaping", type=float, nargs=2, metavar=("ACCEL", "YAW_ACCEL"))
    ap.add_argument("--start", type=int, default=0, help="which of the grid's 30 starts")
    ap.add_argument("--seconds", type=float, default=8.0)
    a = ap.parse_args(argv)
    text = a.scenario.read_text()
    if a.leader_from is not None:
        text = grid_a.with_leader_of(text, a.leader_from.read_text())
    text = grid_a.shaped(text, tuple(a.shaping) if a.shaping else None)
    start = grid_a.starts(text, 30, 1.5, 1)[a.start]
    print(f"start {a.start}: x_l {start.x_l_m:.3f} m, y_l {start.y_l_m:.3f} m, θ {start.theta_rad:.3f} rad, "
          f"{a.seconds} s on MuJoCo")
    for label, t in (("with the file's noise", text), ("without the force noise", without_force_noise(text))):
        m = measure(t, start, a.seconds)
        print(f"  {label}: funnel {'kept' if m['funnel'] else 'broken'}, least margin {m['min_margin']:.3f}, "
              f"slip over 1 cm/s on {m['ticks_over_0.01_mps']} ticks (largest {m['max_mps']:.2f} m/s, "
              f"after 1 s {m['max_after_1s_mps']:.3f} m/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
