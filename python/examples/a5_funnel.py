"""A5 at 1 kHz from Python: run it, then plot the follower's force error F − F_d inside its funnel.

The follower's force funnel is 0 < F − F_d < ρ_f(t) (ξ_f = 2(F − F_d − ρ_f/2)/ρ_f in (−1, 1)),
so it is drawn as the band between 0 and ρ_f. Run it from the repository root:

    python3 python/examples/a5_funnel.py [out.png]
"""

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # no display needed: the figure goes to a file
import matplotlib.pyplot as plt

import tacit

ROOT = Path(__file__).resolve().parents[2]


def main(out: Path) -> None:
    sc = tacit.load(ROOT / "scenarios" / "mobile" / "a5-closed-loop-backward-pos-1khz.toml")
    run = tacit.run(sc)  # 40 s, 40 000 ticks, in-process
    tr = run.trace
    e = tr["F"] - sc.follower_params["force_desired_n"]
    print(f"{run.summary['scenario']}: {run.status}, {run.summary['steps']} ticks, "
          f"funnel violations after the first sample: {run.summary['funnel_violations_after_first']}")

    fig, ax = plt.subplots(figsize=(8, 4), layout="constrained")
    ax.fill_between(tr["t"], 0.0, tr["rho_f"], color="tab:red", alpha=0.15, label="funnel 0 < F − F_d < ρ_f")
    ax.plot(tr["t"], tr["rho_f"], color="tab:red", lw=1, label="ρ_f")
    ax.plot(tr["t"], e, color="tab:blue", lw=1.2, label="F − F_d")
    ax.set(xlabel="t (s)", ylabel="force error (N)", title=f"{sc.name}: force error in its funnel")
    ax.set_yscale("symlog", linthresh=0.1)  # the first second and the sub-newton tail, both readable
    fig.legend(loc="outside lower center", ncols=3)  # below the axes: it covers no data
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("a5_funnel.png"))
