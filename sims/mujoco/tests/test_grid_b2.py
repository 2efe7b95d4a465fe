"""The grid study of B2 with grasps that give: its variants change only what they say, a short
slice runs on both plants and they agree, and docs/grasps-on-mujoco.md's table rows are what a
run gives."""

import sys
import tomllib
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(HERE.parent))

import grid_b2  # noqa: E402

B2 = ROOT / "scenarios/manipulator/b2-planar-transport.toml"
DOC = ROOT / "docs/grasps-on-mujoco.md"


def test_a_variant_changes_the_load_shares_the_mass_and_the_grasp_only():
    text = B2.read_text()
    v = grid_b2.variant(text, grid_b2.Case(0.3, 8.0, 5.0e4), 2.0, grid_b2.grasp_lines(5.0e4), 16)
    a, b = tomllib.loads(text), tomllib.loads(v)
    assert b["leader"]["load_share"] == 0.3 and abs(b["follower"]["load_share"] - 0.7) < 1e-12
    assert b["object"]["mass_kg"] == 8.0 and b["object"]["inertia_kgm2"] == [2 * x for x in a["object"]["inertia_kgm2"]]
    assert b["plant"] == {**a["plant"], "grasp_stiffness_n_per_m": 5.0e4, "grasp_stiffness_nm_per_rad": 5.0e3,
                          "grasp_damping_ratio": 0.7}
    assert b["sim"] == {**a["sim"], "duration_s": 2.0, "substeps": 16}
    for key in ("robot", "initial", "impedance", "claims"):
        assert a[key] == b[key], key
    assert a["leader"]["path"] == b["leader"]["path"] and a["follower"]["estimator"] == b["follower"]["estimator"]


def test_a_short_slice_fails_and_holds_alike_on_both_plants():
    # A soft grasp, the follower carrying 70 % of 8 kg: its grasp forces leave 30 N within 2 s on
    # both plants; the leader carrying 80 % of 2 kg on the same grasp holds on both.
    bad, good = grid_b2.study(B2, [grid_b2.Case(0.3, 8.0, 5.0e3), grid_b2.Case(0.8, 2.0, 5.0e3)], 2.5)
    for side in (bad.tacit, bad.mujoco):
        assert not side.claims and side.first_failure == "grasp force", side
        assert 1.6 < side.first_failure_s < 1.9, side
    assert abs(bad.tacit.first_failure_s - bad.mujoco.first_failure_s) < 0.05
    for side in (good.tacit, good.mujoco):
        assert side.claims and side.stable and side.first_failure is None and side.fault_ticks == 0, side
        assert 5.0 < side.max_grasp_force_n < 30.0, side
    assert abs(good.tacit.max_grasp_force_n / good.mujoco.max_grasp_force_n - 1) < 0.02
    assert all(abs(x - y) < 1e-3 for x, y in zip(good.tacit.max_e_track, good.mujoco.max_e_track))
    assert bad.agree() and good.agree()


def test_the_documented_rows_of_the_grid():
    # Three rows of the table, run in full (12 s): the 0.3/0.7 case that diverges, the shipped
    # case, and the follower carrying 70 % of 8 kg on a stiffer grasp.
    doc = DOC.read_text().splitlines()
    cases = [grid_b2.Case(0.3, 4.0, 2.0e4), grid_b2.Case(0.7, 4.0, 2.0e4), grid_b2.Case(0.3, 8.0, 1.0e5)]
    for row in grid_b2.study(B2, cases, 12.0):
        line = grid_b2.table([row], header=False)
        assert line in doc, f"{line} is not in {DOC.name}"


def test_the_documented_least_damping_of_the_shipped_split():
    # docs/grasps-on-mujoco.md, the rule's table: c_l = 0.7, 4 kg at 2·10⁴ N/m holds from ζ = 0.632
    # (ζ_o = 0.316 = 1.05 c_f) on tacit's plant, and the MuJoCo default ζ = 0.7 is above it.
    z = grid_b2.least_damping(B2, grid_b2.Case(0.7, 4.0, 2.0e4), 12.0)
    assert round(z, 3) == 0.632, z


def test_the_mujoco_runner_takes_the_grasp_from_the_files_plant_keys():
    import scenario_b2

    text = B2.read_text()
    o = scenario_b2.Options.from_file(tomllib.loads(grid_b2.variant(text, grid_b2.Case(0.7, 4.0, 5.0e4), 3.0,
                                                                    grid_b2.grasp_lines(5.0e4, 0.3))), 3.0)
    assert (o.grasp_stiffness_n_per_m, o.grasp_stiffness_nm_per_rad, o.grasp_damping_ratio, o.duration_s) == \
        (5.0e4, 5.0e3, 0.3, 3.0)
    assert scenario_b2.Options.from_file(tomllib.loads(text)) == scenario_b2.Options()
