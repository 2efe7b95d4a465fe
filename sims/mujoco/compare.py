"""Runs the four files the report compares on MuJoCo (A1-1khz, A5-1khz, A8 and B2) and writes each
run's trace.csv and summary.json into OUT/<scenario>/, for `tacit report --mujoco OUT`.

    python3 sims/mujoco/compare.py --out out/mujoco            # whole runs, about a minute
    python3 sims/mujoco/compare.py --out out/mujoco --seconds 3
    tacit report --mujoco out/mujoco

The report runs tacit's own plant over the same number of ticks and sets each claim side by side.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
sys.path.insert(0, str(HERE))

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


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", type=Path, default=Path("out/mujoco"), help="folder of the runs (default out/mujoco)")
    ap.add_argument("--seconds", type=float, default=None, help="run each this long instead of its file's duration")
    ap.add_argument("--scenarios", type=Path, default=ROOT / "scenarios", help="the scenario folder")
    a = ap.parse_args(argv)
    for rel, runner in FILES:
        path = a.scenarios / rel
        start = time.monotonic()
        r = runner.run(str(path), runner.Options(duration_s=a.seconds))
        print(f"{r.summary['scenario']}: {r.summary['steps']} ticks on MuJoCo in {time.monotonic() - start:.1f} s")
        write_run(r.summary, r.rows, runner.COLUMNS, a.out / r.summary["scenario"])
    # A claim that fails here is a finding of the comparison, not an error of this tool.
    print(f"next: tacit report --mujoco {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
