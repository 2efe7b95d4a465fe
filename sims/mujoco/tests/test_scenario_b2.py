"""Scenario B2 on MuJoCo: the unchanged arm controllers on MuJoCo's chains built from the file's DH
table, each hand holding the bar through a stiff grasp whose wrench is the wrist reading."""

import math
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(HERE.parent))

import scenario_b2  # noqa: E402

B2 = str(ROOT / "scenarios/manipulator/b2-planar-transport.toml")


def test_the_hands_start_on_their_grasps():
    """MuJoCo's chains are the controllers' model: at tacit's initial joints (its inverse kinematics)
    each hand sits on its grasp, so the springs start slack."""
    r = scenario_b2.run(B2, scenario_b2.Options(duration_s=0.0))
    col = {c: i for i, c in enumerate(scenario_b2.COLUMNS)}
    first = r.rows[0]
    for c in ("fx_l", "fy_l", "mz_l", "fx_f", "fy_f", "mz_f"):
        assert abs(first[col[c]]) < 1e-2, (c, first[col[c]])


def test_b2_claims_hold_on_mujoco_for_three_seconds():
    r = scenario_b2.run(B2, scenario_b2.Options(duration_s=3.0))
    assert r.summary["steps"] == 3000
    bad = [c for c in r.summary["claims"] if not c["holds"]]
    assert not bad, bad
    # The squeeze builds up in the springs: the leader's and follower's grasp forces along the bar
    # end opposite, about the 10 N set point.
    col = {c: i for i, c in enumerate(scenario_b2.COLUMNS)}
    last = r.rows[-1]
    assert last[col["fx_l"]] * last[col["fx_f"]] < 0, last
    assert 5.0 < abs(last[col["fx_l"]]) < 20.0, last
    assert all(math.isfinite(x) for x in last)
