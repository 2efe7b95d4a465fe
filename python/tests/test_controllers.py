"""The controllers stepped from Python: the same commands, bit for bit, as in the simulator's run."""

import math

import numpy as np
import pytest

import tacit
from conftest import A5, B1

F32 = np.float32


def follower_for(sc):
    f = tacit.Follower()
    f.configure(sc.control_rate_hz, sc.follower_params, hold_ticks=sc.hold_ticks)
    return f


def test_follower_commands_equal_the_runs_bit_for_bit(a5_short):
    sc = tacit.load(A5)
    f = follower_for(sc)
    tr = a5_short.trace
    u, r, word = [], [], []
    # The simulator's follower sensor model: F, T and its own odometry, rounded to f32.
    for F, T, x, y, th in zip(tr["F"], tr["T"], tr["x_f"], tr["y_f"], tr["theta_f"]):
        c = f.step(F, T, x, y, th)
        u.append(c.u_mps)
        r.append(c.r_radps)
        word.append(c.status_word)
    assert f.tick == len(tr["t"]) == 3000
    np.testing.assert_array_equal(np.array(u, dtype=F32), tr["u_f"].astype(F32))
    np.testing.assert_array_equal(np.array(r, dtype=F32), tr["r_f"].astype(F32))
    np.testing.assert_array_equal(np.array(word), tr["status_f"].astype(np.int64))
    # Not trivially equal: the follower moved, both ways.
    assert np.ptp(tr["u_f"]) > 0.1


def test_leader_commands_equal_the_runs_bit_for_bit(a5_short):
    sc = tacit.load(A5)
    leader = tacit.Leader()
    leader.configure(sc.control_rate_hz, sc.leader_params, hold_ticks=sc.hold_ticks)
    tr = a5_short.trace
    got = [leader.step(x, y, th, phi) for x, y, th, phi in zip(tr["x_l"], tr["y_l"], tr["theta_l"], tr["phi_l"])]
    np.testing.assert_array_equal(np.array([c.u_mps for c in got], dtype=F32), tr["u_l"].astype(F32))
    np.testing.assert_array_equal(np.array([c.r_radps for c in got], dtype=F32), tr["r_l"].astype(F32))
    np.testing.assert_array_equal(np.array([c.status_word for c in got]), tr["status_l"].astype(np.int64))
    assert leader.tick == 3000


def test_a_refused_configuration_names_its_key_and_changes_nothing():
    params = tacit.load(A5).follower_params
    f = tacit.Follower()
    with pytest.raises(tacit.ConfigError) as e:
        f.configure(1000.0, {**params, "force_max_n": 5.0})
    assert e.value.param == "force_max_n"
    assert str(e.value) == "`force_max_n` must be > `force_desired_n`"
    assert not f.configured
    c = f.step(40.0, 8.0)
    assert c.mode == "Unconfigured" and c.flag_names == ["NOT_CONFIGURED"]
    assert (c.u_mps, c.r_radps) == (0.0, 0.0)
    with pytest.raises(tacit.ConfigError) as e:
        f.configure(0.0, params)
    assert e.value.param == "control_rate_hz"
    with pytest.raises(tacit.ConfigError) as e:
        f.configure(1000.0, {**params, "rho_f_inf_n": math.nan})
    assert e.value.param == "rho_f_inf_n" and "finite" in str(e.value)


@pytest.mark.parametrize(
    "change,words,param",
    [
        (lambda p: {k: v for k, v in p.items() if k != "k_f_mps"}, "missing field `k_f_mps`", None),
        (lambda p: {**p, "k_f": 1.0}, "unknown field `k_f`", "k_f"),
        (lambda p: {**p, "k_f_mps": "fast"}, "`k_f_mps`: .*not str", "k_f_mps"),
    ],
)
def test_a_dict_of_the_wrong_shape_is_a_config_error(change, words, param):
    params = tacit.load(A5).follower_params
    f = tacit.Follower()
    with pytest.raises(tacit.ConfigError, match=words) as e:
        f.configure(1000.0, change(params))
    assert e.value.param == param
    assert not f.configured


def test_a_nan_reading_is_a_fault_not_a_crash():
    f = follower_for(tacit.load(A5))
    assert f.step(40.0, 8.0).mode == "Running"
    for bad in [dict(force_n=math.nan, torque_nm=8.0), dict(force_n=40.0, torque_nm=math.inf), dict(force_n=1e9, torque_nm=0.0)]:
        c = f.step(**bad)
        assert c.mode == "Fault"
        assert c.flags & tacit.FLAGS["SENSOR_FAULT"]
        assert (c.u_mps, c.r_radps) == (0.0, 0.0)
    c = f.step(40.0, 8.0, odom_x_m=math.nan)
    assert c.mode == "Fault" and "SENSOR_FAULT" in c.flag_names
    # Not latched.
    c = f.step(40.0, 8.0)
    assert c.mode == "Running" and c.u_mps < 0 and c.r_radps > 0
    assert f.tick == 6


def test_the_leader_reports_a_singular_joint_and_a_stop():
    leader = tacit.Leader()
    leader.configure(1000.0, tacit.load(A5).leader_params)
    assert leader.step(4.0, 1.0, 0.3, 0.0).mode == "Running"
    c = leader.step(4.0, 1.0, 0.3, math.pi / 2)
    assert c.mode == "Fault" and "SINGULAR" in c.flag_names and (c.u_mps, c.r_radps) == (0.0, 0.0)
    assert leader.step(0.98, 0.0, 0.0, 0.0).mode == "Stopped"
    c = leader.step(math.nan, 0.0, 0.0, 0.0)
    assert c.mode == "Fault" and "SENSOR_FAULT" in c.flag_names


def test_leader_laws_and_their_refusals():
    leader = tacit.Leader()
    scripted = {"law": "scripted", "speed_mps": 0.25, "position_range_m": 1000.0,
                "turns": [{"start_s": 1.0, "duration_s": 2.0, "angle_rad": 0.5}]}
    leader.configure(1000.0, scripted)
    c = leader.step(0.0, 0.0, 0.0, 0.0)
    assert c.mode == "Running" and c.u_mps == pytest.approx(0.25) and c.r_radps == 0.0
    with pytest.raises(tacit.ConfigError, match="at most 4") as e:
        leader.configure(1000.0, {**scripted, "turns": scripted["turns"] * 5})
    assert e.value.param == "turns"
    with pytest.raises(tacit.ConfigError, match="must be one of") as e:
        leader.configure(1000.0, {**scripted, "law": "teleport"})
    assert e.value.param == "law"
    with pytest.raises(tacit.ConfigError, match="missing"):
        leader.configure(1000.0, {"speed_mps": 0.25})
    with pytest.raises(tacit.ConfigError, match="eigenvalues") as e:
        leader.configure(1000.0, {**tacit.load(A5).leader_params, "eigenvalues_per_s": [-0.5, 0.5, -0.5]})
    assert e.value.param.startswith("eigenvalues")
    with pytest.raises(tacit.ConfigError, match="dict"):
        leader.configure(1000.0, [1, 2, 3])


def test_the_b1_pair_from_python():
    sc = tacit.load(B1)
    leader, follower = tacit.ManipLeader(), tacit.ManipFollower()
    leader.configure(sc.control_rate_hz, sc.leader_params)
    follower.configure(sc.control_rate_hz, sc.follower_params)
    c = leader.step(0.0, 0.0, 0.0)
    assert c.mode == "Running" and math.isfinite(c.force_n)
    c = follower.step(1.0, 0.0, 0.0)
    assert c.mode == "Running" and math.isfinite(c.desired_m)
    c = follower.step(math.nan, 0.0, 0.0)
    assert c.mode == "Fault" and "SENSOR_FAULT" in c.flag_names and c.force_n == 0.0
    with pytest.raises(tacit.ConfigError):
        follower.configure(sc.control_rate_hz, sc.leader_params)
    assert follower.tick == 2 and leader.tick == 1


def test_the_b1_pair_commands_equal_the_runs_bit_for_bit():
    tomllib = pytest.importorskip("tomllib")  # Python ≥ 3.11
    sc = tacit.load(B1)
    plant = tomllib.loads(B1.read_text())["plant"]
    tr = tacit.run(sc, duration_s=2.0).trace
    leader, follower = tacit.ManipLeader(), tacit.ManipFollower()
    leader.configure(sc.control_rate_hz, sc.leader_params, hold_ticks=sc.hold_ticks)
    follower.configure(sc.control_rate_hz, sc.follower_params, hold_ticks=sc.hold_ticks)
    got = []
    # The simulator's sensor model: the object's position plus each grasp offset, its velocity, each
    # wrist force, rounded to f32.
    for p, v, f_l, f_f in zip(tr["p_o"], tr["v_o"], tr["F_l"], tr["F_f"]):
        got.append((leader.step(p + plant["leader_grasp_offset_m"], v, f_l),
                    follower.step(p + plant["follower_grasp_offset_m"], v, f_f)))
    for k, column in enumerate(["U_l", "U_f"]):
        np.testing.assert_array_equal(np.array([c[k].force_n for c in got], dtype=F32), tr[column].astype(F32))
    for k, column in enumerate(["status_l", "status_f"]):
        np.testing.assert_array_equal(np.array([c[k].status_word for c in got]), tr[column].astype(np.int64))
    np.testing.assert_array_equal(np.array([c[1].desired_m for c in got]), tr["p_df"])
    assert np.ptp(tr["U_f"]) > 1.0


@pytest.mark.parametrize("path", sorted((A5.parent).glob("*.toml")), ids=lambda p: p.stem)
def test_every_scenario_a_files_tables_configure_its_controllers(path):
    sc = tacit.load(path)
    leader, follower = tacit.Leader(), tacit.Follower()
    leader.configure(sc.control_rate_hz, sc.leader_params, hold_ticks=sc.hold_ticks)
    follower.configure(sc.control_rate_hz, sc.follower_params, hold_ticks=sc.hold_ticks)
    assert leader.configured and follower.configured
    assert sc.leader_params["law"] in {"open-loop", "closed-loop", "scripted", "tracking"}
    # F = 40 N, T = 8 N·m: every A file's initial contact.
    assert follower.step(40.0, 8.0).mode == "Running"


ARMS = [
    ("b2-planar-transport.toml", tacit.PlanarArmLeader, tacit.PlanarArmFollower, 3, 6),
    ("b3-spatial-transport.toml", tacit.SpatialArmLeader, tacit.SpatialArmFollower, 6, 9),
]


@pytest.mark.parametrize("name,Leader,Follower,r,n", ARMS, ids=["b2", "b3"])
def test_the_arms_first_commands_equal_the_runs_bit_for_bit(name, Leader, Follower, r, n):
    # The trace has no joint states after the first tick, so this checks the first: from the file's
    # initial joints and the trace's first wrist wrenches, the run's first task forces and status words.
    sc = tacit.load(B1.parent / name)
    tr = tacit.run(sc, duration_s=0.01).trace
    axes = [c[len("F_l_"):] for c in tr.columns if c.startswith("F_l_")]
    assert len(axes) == r
    j = sc.initial_joints
    assert len(j["leader"]["q"]) == n and len(j["follower"]["qd"]) == n
    for who, Ctrl, params, s in [("leader", Leader, sc.leader_params, "l"), ("follower", Follower, sc.follower_params, "f")]:
        c = Ctrl()
        c.configure(sc.control_rate_hz, params, hold_ticks=sc.hold_ticks)
        cmd = c.step(j[who]["q"], np.array(j[who]["qd"]), [tr[f"F_{s}_{a}"][0] for a in axes])
        assert cmd.mode == "Running"
        want = np.array([tr[f"U_{s}_{a}"][0] for a in axes], dtype=F32)
        np.testing.assert_array_equal(cmd.task_force.astype(F32), want)
        assert cmd.status_word == tr[f"status_{s}"][0]
        assert cmd.torque.shape == (n,) and np.all(np.isfinite(cmd.torque))
        assert np.any(want != 0)


@pytest.mark.parametrize("name,Leader,Follower,r,n", ARMS, ids=["b2", "b3"])
def test_the_arms_refuse_bad_input(name, Leader, Follower, r, n):
    sc = tacit.load(B1.parent / name)
    j = sc.initial_joints["follower"]
    f = Follower()
    assert f.step(j["q"], j["qd"], [0.0] * r).mode == "Unconfigured"
    with pytest.raises(tacit.ConfigError):
        f.configure(sc.control_rate_hz, sc.leader_params)
    f.configure(sc.control_rate_hz, sc.follower_params)
    with pytest.raises(ValueError, match=f"q: {n - 1} values given; it takes {n}"):
        f.step(j["q"][:-1], j["qd"], [0.0] * r)
    with pytest.raises(ValueError, match="wrench"):
        f.step(j["q"], j["qd"], [0.0] * (r + 1))
    c = f.step(j["q"], j["qd"], [math.nan] * r)
    assert c.mode == "Fault" and "SENSOR_FAULT" in c.flag_names and not np.any(c.torque)
    assert f.step(j["q"], j["qd"], [0.0] * r).mode == "Running"
    assert f.tick == 2


def test_every_flag_bit_has_its_name_overrun_included():
    # The timer-driven images set OVERRUN (bit 12); a status word read from a free-run trace must be
    # nameable. The bits are distinct single bits.
    assert tacit.FLAGS["OVERRUN"] == 1 << 12
    bits = list(tacit.FLAGS.values())
    assert len(set(bits)) == len(bits) and all(b & (b - 1) == 0 for b in bits)
