"""The grid study of unseen starts: its starts are drawn around the file's own and reproducible, each
start runs on the three plants, and MuJoCo's side applies the file's latency and noise."""

import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[2]
sys.path.insert(0, str(HERE.parent))

import grid_a  # noqa: E402
import scenario_a  # noqa: E402

A5K = ROOT / "scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml"


def test_starts_are_seeded_and_within_their_spread():
    text = A5K.read_text()
    a, b = grid_a.starts(text, 5, 1.5, 7), grid_a.starts(text, 5, 1.5, 7)
    assert a == b and grid_a.starts(text, 5, 1.5, 8) != a
    base = grid_a.starts(text, 1, 0.0, 1)[0]
    for s in a:
        assert abs(s.x_l_m - base.x_l_m) <= 1.5 and abs(s.y_l_m - base.y_l_m) <= 1.5
    v = grid_a.variant(text, a[0], 2.0, "max_accel_mps2 = 6.0\n")
    assert f"x_l_m = {a[0].x_l_m!r}" in v and "duration_s = 2.0" in v and "[plant]\nmax_accel_mps2 = 6.0\n" in v


def test_latency_delays_each_robots_reading_and_noise_is_seeded():
    faults = {"seed": 3, "leader": {"latency_ticks": 2}, "follower": {"sensor": [{"channel": "force_n", "noise_sigma": 0.5}]}}
    s = scenario_a.Sensed(faults)
    got = [s.leader(k, 0.0, 0.0, 0.0)[0] for k in range(5)]
    assert got == [0, 0, 0, 1, 2]
    f1 = [s.follower(10.0, 1.0) for _ in range(3)]
    s2 = scenario_a.Sensed(faults)
    assert f1 == [s2.follower(10.0, 1.0) for _ in range(3)]
    assert all(t == 1.0 for _, t in f1) and any(f != 10.0 for f, _ in f1)
    clean = scenario_a.Sensed(None)
    assert clean.follower(10.0, 1.0) == (10.0, 1.0) and clean.leader(1.0, 2.0, 3.0, 4.0) == (1.0, 2.0, 3.0, 4.0)


def test_a_short_study_runs_every_start_on_the_three_plants():
    limits = {"motor_lag_s": 0.01, "max_accel_mps2": 6.0, "max_yaw_accel_radps2": 50.0}
    rows = grid_a.study(A5K, 3, 2.0, 1.0, 1, limits)
    assert len(rows) == 3
    for r in rows:
        for side in (r.tacit, r.limited, r.mujoco):
            assert len(side) == 2 and all(isinstance(v, bool) for v in side)
    assert 0.0 <= grid_a.agreement(rows, "limited") <= 1.0


def _row(name):
    limits = {"motor_lag_s": 0.0088, "max_accel_mps2": 6.319, "max_yaw_accel_radps2": 56.211,
              "robot_mass_kg": 9.49, "robot_yaw_inertia_kgm2": 0.2342}
    rows = grid_a.study(ROOT / "scenarios/mobile" / f"{name}.toml", 30, 8.0, 1.5, 1, limits)
    return [sum(getattr(r, side)[0] for r in rows) for side in ("tacit", "limited", "mujoco")], rows


def test_the_documented_rows_of_the_grid_study():
    # docs/wheels-on-mujoco.md's table: the rows of A5-1khz and of the retuned robot-grade A1.
    held, rows = _row("a5-closed-loop-backward-pos-1khz")
    assert held == [30, 30, 30], held
    held, rows = _row("a1-follower-manoeuvres-robot")
    assert held == [30, 30, 30], held
    assert grid_a.agreement(rows, "limited") == 1.0


def _margin(path: Path, theta: float) -> float:
    text = grid_a.variant(path.read_text(), grid_a.Start(2.0, 0.0, theta), 1.0)
    tmp = HERE / f".heading-{theta}.toml"
    tmp.write_text(text)
    try:
        r = scenario_a.run(str(tmp), scenario_a.Options(duration_s=1.0))
    finally:
        tmp.unlink()
    return r.summary["min_funnel_margin"]


def test_the_robots_physics_does_not_depend_on_their_heading():
    # With MuJoCo's default pyramidal friction cone a wheel's traction depended on the direction it
    # pushed in, and the same start turned by 0.7 rad came nearer the funnel's edge (margin 1 − |ξ|
    # of 0.05 against 0.19 at 0 rad); elliptic cones are isotropic.
    path = ROOT / "scenarios/mobile/a1-follower-manoeuvres-1khz.toml"
    margins = [_margin(path, th) for th in (0.0, 0.7, 1.5, 3.0)]
    assert max(margins) - min(margins) < 2e-3, margins


def test_a_follower_tuning_runs_under_another_leader_law_from_that_laws_start():
    mobile = ROOT / "scenarios/mobile"
    text = grid_a.with_leader_of((mobile / "a5-closed-loop-backward-pos-robot.toml").read_text(),
                                 (mobile / "a2-open-loop-forward.toml").read_text())
    import tomllib
    doc = tomllib.loads(text)
    own = tomllib.loads((mobile / "a5-closed-loop-backward-pos-robot.toml").read_text())
    law = tomllib.loads((mobile / "a2-open-loop-forward.toml").read_text())
    assert doc["leader"] == law["leader"] and doc["initial"] == law["initial"]
    assert doc["follower"] == own["follower"] and doc["faults"] == own["faults"] and doc["plant"] == own["plant"]
    g = grid_a.report_grid(ROOT / "scenarios", 1, 0.5, grid=[("a5-closed-loop-backward-pos-robot", "a2-open-loop-forward", (1.0, 2.0))],
                           progress=lambda _: None)
    assert g["starts"] == 1 and set(g["identified"]) == {"motor_lag_s", "max_accel_mps2", "max_yaw_accel_radps2",
                                                          "robot_mass_kg", "robot_yaw_inertia_kgm2"}
    (entry,) = g["grids"]
    assert entry["leader_from"] == "a2-open-loop-forward" and len(entry["rows"]) == 1
    assert entry["shaping"] == [1.0, 2.0]
    shaped = tomllib.loads(grid_a.shaped(text, (1.0, 2.0)))
    assert shaped["leader"]["shaping"] == {"max_accel_mps2": 1.0, "max_yaw_accel_radps2": 2.0}
    assert grid_a.shaped(text, None) == text
    assert set(entry["rows"][0]) == {"start", "tacit", "limited", "mujoco", "mujoco_first_break_s"}


def test_the_noise_diagnostic_silences_the_force_channel_only():
    import tomllib
    import noise_slip
    text = (ROOT / "scenarios/mobile/a5-closed-loop-backward-pos-robot.toml").read_text()
    quiet = tomllib.loads(noise_slip.without_force_noise(text))
    sigma = {s["channel"]: s["noise_sigma"] for s in quiet["faults"]["follower"]["sensor"]}
    assert sigma == {"force_n": 0.0, "torque_nm": 0.25}
    assert quiet["faults"]["follower"]["latency_ticks"] == 2
