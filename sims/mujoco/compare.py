"""Runs the four files the report compares on MuJoCo (A1-1khz, A5-1khz, A8 and B2) and writes each
run's trace.csv and summary.json into OUT/<scenario>/, for `tacit report --mujoco OUT`.

    python3 sims/mujoco/compare.py --out out/mujoco            # whole runs and the grid, minutes
    python3 sims/mujoco/compare.py --out out/mujoco --seconds 3 --grid-starts 0
    tacit report --mujoco out/mujoco

It also runs the grid study of unseen starts (`grid_a.py`, `REPORT_GRID`: each 1 kHz follower tuning
under every leader law, `--grid-starts` starts of `--grid-seconds` each, on tacit's plain and
identified plants and on MuJoCo) and writes it to OUT/grid-a.json, which the report shows too.

The report runs tacit's own plant over the same number of ticks and sets each claim side by side.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

import grid_a  # noqa: E402
import grid_b2  # noqa: E402
import scenario_a  # noqa: E402
import scenario_b2  # noqa: E402
from common import write_run  # noqa: E402

# The files, as `tacit report` names them (host-sim/src/report/mujoco.rs, FILES).
FILES = [
    ("mobile/a1-follower-manoeuvres-1khz.toml", scenario_a),
    ("mobile/a5-closed-loop-backward-pos-1khz.toml", scenario_a),
    ("mobile/a8-closed-loop-tracking.toml", scenario_a),
    ("manipulator/b2-planar-transport.toml", scenario_b2),
]


def write_json(path: Path, data) -> None:
    """`data` as JSON at `path`, whole or not at all (written beside it, then renamed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".partial")
    tmp.write_text(json.dumps(data, indent=1))
    tmp.replace(path)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("out/mujoco"), help="folder of the runs (default out/mujoco)")
    ap.add_argument("--seconds", type=float, default=None, help="run each this long instead of its file's duration")
    ap.add_argument("--scenarios", type=Path, default=ROOT / "scenarios", help="the scenario folder")
    ap.add_argument("--grid-starts", type=int, default=30, help="starts per entry of the grid study (0: no grid)")
    ap.add_argument("--grid-seconds", type=float, default=8.0, help="length of each grid run (s)")
    ap.add_argument("--grid-b2-shares", type=grid_b2.floats, default=grid_b2.LOAD_SHARES,
                    help="B2's grid: the leader's load shares, comma-separated (with --grid-starts 0: no grid)")
    ap.add_argument("--grid-b2-masses", type=grid_b2.floats, default=grid_b2.MASSES_KG, help="B2's grid: masses (kg)")
    ap.add_argument("--grid-b2-stiffnesses", type=grid_b2.floats, default=[5.0e3, 2.0e4, 1.0e5],
                    help="B2's grid: grasp stiffnesses (N/m)")
    ap.add_argument("--grid-b2-seconds", type=float, default=12.0, help="length of each B2 grid run (s)")
    a = ap.parse_args(argv)
    for rel, runner in FILES:
        path = a.scenarios / rel
        start = time.monotonic()
        r = runner.run(str(path), runner.Options(duration_s=a.seconds))
        print(f"{r.summary['scenario']}: {r.summary['steps']} ticks on MuJoCo in {time.monotonic() - start:.1f} s")
        write_run(r.summary, r.rows, runner.COLUMNS, a.out / r.summary["scenario"])
    if a.grid_starts > 0:
        start = time.monotonic()
        grid = grid_a.report_grid(a.scenarios, a.grid_starts, a.grid_seconds)
        write_json(a.out / "grid-a.json", grid)
        print(f"grid study: {len(grid['grids'])} entries × {a.grid_starts} starts in {time.monotonic() - start:.0f} s")
        start = time.monotonic()
        cases = grid_b2.grid(a.grid_b2_shares, a.grid_b2_masses, a.grid_b2_stiffnesses)
        rows = grid_b2.study(a.scenarios / "manipulator/b2-planar-transport.toml", cases, a.grid_b2_seconds,
                             log=lambda *_, **__: None)
        b2 = {"seconds": a.grid_b2_seconds, "damping_ratio": grid_b2.DAMPING_RATIO,
              "rows": [grid_b2.asdict(r) for r in rows]}
        write_json(a.out / "grid-b2.json", b2)
        print(f"B2 grid: {len(rows)} cases, the plants agree on {sum(r.agree() for r in rows)}, "
              f"in {time.monotonic() - start:.0f} s")
    # A claim that fails here is a finding of the comparison, not an error of this tool.
    print(f"next: tacit report --mujoco {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
