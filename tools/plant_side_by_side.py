#!/usr/bin/env python3
"""B2 and B3 wall time per simulated tick, two builds side by side in one run.

Alternates `tacit run <file> --no-plots` with each build on its own checkout's scenario file,
`--runs` times each, timing each process from start to exit, and prints the minimum and median of
each and the ratio of the minima. Used for the guide's benchmark table (book/src/budgets.md) against an older commit:

    git worktree add /tmp/wt-base 273069c
    CARGO_TARGET_DIR=/tmp/wt-base-target cargo build --release -p tacit-sim
    cargo build --release -p tacit-sim
    python3 tools/plant_side_by_side.py --base /tmp/wt-base-target/release/tacit /tmp/wt-base

`--same-file` runs both builds on this checkout's files instead (the code alone, not the files).
`--checkout DIR` takes this build's files from another checkout (or any folder with
`scenarios/manipulator/`), e.g. one whose B3 file sets RK4, to time the code alone on a file the base
build can also read.
"""

import argparse
import pathlib
import statistics
import subprocess
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--base", nargs=2, metavar=("TACIT", "CHECKOUT"), required=True,
                    help="the other build's binary and its checkout (for its scenario files)")
    ap.add_argument("--bin", default=str(ROOT / "target/release/tacit"), help="this build's binary")
    ap.add_argument("--runs", type=int, default=7)
    ap.add_argument("--same-file", action="store_true", help="both builds on this checkout's files")
    ap.add_argument("--checkout", type=pathlib.Path, default=ROOT,
                    help="where this build's scenario files come from (default: this checkout)")
    ap.add_argument("--scenarios", nargs="+", default=["b2-planar-transport", "b3-spatial-transport"])
    a = ap.parse_args()
    base_bin, base_checkout = a.base
    builds = {
        "base": (base_bin, a.checkout if a.same_file else pathlib.Path(base_checkout)),
        "now": (a.bin, a.checkout),
    }
    with tempfile.TemporaryDirectory() as tmp:
        for sc in a.scenarios:
            times = {k: [] for k in builds}
            for _ in range(a.runs):
                for k, (binary, checkout) in builds.items():
                    f = checkout / "scenarios" / "manipulator" / f"{sc}.toml"
                    start = time.perf_counter()
                    subprocess.run([binary, "run", str(f), "--no-plots", "--out", f"{tmp}/{k}-{sc}"],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
                    times[k].append(time.perf_counter() - start)
            cells = ", ".join(f"{k} min {min(v):.3f} s, median {statistics.median(v):.3f} s" for k, v in times.items())
            print(f"{sc}: {cells}; base / now {min(times['base']) / min(times['now']):.2f}x")


if __name__ == "__main__":
    main()
