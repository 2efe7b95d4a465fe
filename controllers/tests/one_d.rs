//! Scenario B in one task coordinate, thesis §3.3 (`manip::one_d`): the impedance law
//! (3.10)–(3.14) against its closed form in f64, with the load share (3.12)–(3.13) summing to the
//! object's whole load; the error factor κ of (3.18) (`docs/n-followers.md` (N.3), (N.5)); the
//! estimator (3.18) and its exact derivative (3.19) (against the closed form, and against a finite
//! difference of (3.18) along a moving error and funnel), with the funnel guard; the projected
//! gradient step of the adaptive mass (`docs/adaptive-mass.md` (A.3)); the leader's sinusoid and
//! the follower's first tick (p_df(0) = p_o(0)).
//!
//! Moved here from tacit-tests: the law part of `mass_projection_is_flagged_and_counted`
//! (`tests/tests/scenario_b_beyond.rs`, as `adapt_mass_lands_on_the_bounds_and_keeps_a_bad_step`) and
//! `b1_follower_bounds_its_gain_and_target_inertia` (`tests/tests/finite_replies.rs`), with the
//! follower of `scenarios/manipulator/b1-sinusoid-1d.toml` written out below.

use tacit_controllers::config::Reason;
use tacit_controllers::manip::one_d::*;
use tacit_controllers::ppc::TRANSFORM_LIMIT;
use tacit_controllers::{flags, Configure, Controller, Mode};

/// The `[follower.impedance]` table of `scenarios/manipulator/b1-sinusoid-1d.toml`.
fn b1_impedance() -> ImpedanceParams {
    ImpedanceParams {
        robot_mass_kg: 1.5,
        object_mass_kg: 1.0,
        gravity_mps2: 0.0,
        load_share: 0.5,
        internal_force_n: 0.0,
        damping_per_s: 1.0,
        stiffness_per_s2: 10.0,
        target_inertia_kg: 1.0,
        grasp_offset_m: -0.5,
        force_range_n: 1000.0,
        position_range_m: 100.0,
        velocity_range_mps: 10.0,
    }
}

/// B1's follower as the scenario loader builds it: the PPC estimator of the file, the default
/// integration, a team of two with c_l = 1 − c_f.
fn b1_follower() -> ManipFollowerParams {
    ManipFollowerParams {
        impedance: b1_impedance(),
        estimator: Estimator::Ppc {
            rho0_m: 0.5,
            rho_inf_m: 0.01,
            decay_per_s: 1.0,
            gain_mps: 0.5,
            integration: Integration::default(),
        },
        team: TeamParams { robots: 2, leader_load_share: 0.5 },
    }
}

/// (3.14) p̈_cmd = p̈_d − D(ṗ_o − ṗ_d) − K(p_o − p_d); (3.12) F_d = F_int − c_i(G_o + M_o p̈_cmd) with
/// G_o = M_o g; (3.11) V = p̈_cmd + M_t⁻¹(F − F_d); (3.10) U = −F + M_i V + M_i g.
fn impedance_closed_form(p: &ImpedanceParams, po: f64, vo: f64, d: (f64, f64, f64), force: f64) -> f64 {
    let (m_i, m_o, g, c) =
        (p.robot_mass_kg as f64, p.object_mass_kg as f64, p.gravity_mps2 as f64, p.load_share as f64);
    let a_cmd = d.2 - p.damping_per_s as f64 * (vo - d.1) - p.stiffness_per_s2 as f64 * (po - d.0);
    let f_d = p.internal_force_n as f64 - c * (m_o * g + m_o * a_cmd);
    let v = a_cmd + (force - f_d) / p.target_inertia_kg as f64;
    -force + m_i * v + m_i * g
}

#[test]
fn the_impedance_law_is_3_10_to_3_14() {
    let base = b1_impedance();
    let variants = [
        base,
        ImpedanceParams { gravity_mps2: -9.81, internal_force_n: 3.0, load_share: 0.3, ..base },
        ImpedanceParams {
            target_inertia_kg: 4.0,
            robot_mass_kg: 6.0,
            damping_per_s: 3.0,
            stiffness_per_s2: 2.5,
            ..base
        },
    ];
    for p in variants {
        for (po, vo, d, force) in [
            (0.1f32, -0.2f32, (0.3f32, 0.1f32, -0.5f32), 2.0f32),
            (-1.0, 0.5, (0.0, 0.0, 0.0), -7.5),
            (0.0, 0.0, (0.0, 0.0, 0.0), 0.0),
            (2.0, 1.5, (1.0, -1.0, 3.0), 40.0),
        ] {
            let u = impedance_law(&p, po, vo, d, force);
            let want =
                impedance_closed_form(&p, po as f64, vo as f64, (d.0 as f64, d.1 as f64, d.2 as f64), force as f64);
            assert!(
                (u as f64 - want).abs() < 1e-4 * (1.0 + want.abs()),
                "{p:?} at {po}, {vo}, {d:?}, {force}: {u} vs {want}"
            );
        }
    }
}

/// The load share (3.12)–(3.13): at rest on the desired trajectory (p̈_cmd = p̈_d), F_d,i read back
/// from the law's own U (with F = 0, (3.10)–(3.11) give F_d = M_t(p̈_cmd + g − U/M_i)) is
/// F_int,i − c_i M_o(g + p̈_d), and with c_l + c_f = 1 and F_int,l + F_int,f = 0 the two sum to
/// −M_o(g + p̈_d): the robots carry the whole object between them.
#[test]
fn the_two_shares_carry_the_whole_load() {
    let g = -9.81f64;
    let leader = ImpedanceParams {
        gravity_mps2: g as f32,
        load_share: 0.3,
        internal_force_n: 4.0,
        target_inertia_kg: 2.0,
        ..b1_impedance()
    };
    let follower = ImpedanceParams { load_share: 0.7, internal_force_n: -4.0, robot_mass_kg: 2.5, ..leader };
    let a_d = 0.8f64;
    let mut sum = 0.0f64;
    for p in [leader, follower] {
        let u = impedance_law(&p, 0.2, 0.0, (0.2, 0.0, a_d as f32), 0.0) as f64;
        let (m_i, m_t) = (p.robot_mass_kg as f64, p.target_inertia_kg as f64);
        let f_d = m_t * (a_d + g - u / m_i);
        let want = p.internal_force_n as f64 - p.load_share as f64 * p.object_mass_kg as f64 * (g + a_d);
        assert!((f_d - want).abs() < 1e-4, "c_i = {}: F_d = {f_d}, (3.12) gives {want}", p.load_share);
        sum += f_d;
    }
    let m_o = leader.object_mass_kg as f64;
    assert!((sum + m_o * (g + a_d)).abs() < 2e-4, "ΣF_d = {sum}, −M_o(g + p̈) = {}", -m_o * (g + a_d));
}

/// κ = (N + r)/(1 + r c_l) (N.5): the thesis's 3/(c_l + 1) for N = 2, r = 1 (3.18); it is 1/w_l,
/// the leader's weight of the settled object (N.3), and the weights w_i = (1 + r c_i)/(N + r) sum to 1.
#[test]
fn the_error_factor_is_n5() {
    for c_l in [0.2f32, 0.5, 0.8] {
        let k = error_factor(2.0, 1.0, c_l);
        assert!((k - 3.0 / (c_l + 1.0)).abs() < 1e-6, "c_l = {c_l}: {k}");
    }
    for (n, r, c_l) in [(3.0f32, 0.5f32, 0.4f32), (5.0, 2.0, 0.2), (14.0, 1.0, 0.1)] {
        let k = error_factor(n, r, c_l) as f64;
        let (n, r, c_l) = (n as f64, r as f64, c_l as f64);
        assert!((k - (n + r) / (1.0 + r * c_l)).abs() < 1e-5 * k);
        // Equal follower shares: c_f = (1 − c_l)/(N − 1).
        let c_f = (1.0 - c_l) / (n - 1.0);
        let w_l = (1.0 + r * c_l) / (n + r);
        let w_f = (1.0 + r * c_f) / (n + r);
        assert!((w_l + (n - 1.0) * w_f - 1.0).abs() < 1e-12);
        assert!((k * w_l - 1.0).abs() < 1e-6, "κ = {k}, 1/w_l = {}", 1.0 / w_l);
    }
}

/// (3.18) ṗ_df = k ln((1 + ξ)/(1 − ξ)), ξ = e/ρ, and its exact derivative
/// p̈_df = k·2/(1 − ξ²)·(ė/ρ − ξρ̇/ρ) with ė = κ(ṗ_o − ṗ_df) ((3.19) with the ρ̇ term).
#[test]
fn the_estimator_is_3_18_and_its_exact_derivative() {
    let (k, kappa) = (0.5f64, 1.5f64);
    for (e, v_o, rho, rho_dot) in [(0.1f64, 0.2f64, 0.5f64, -0.3f64), (-0.3, -1.0, 0.4, -0.01), (0.0, 0.7, 0.01, 0.0)] {
        let (v, a, xi, fl) = ppc_estimate(k as f32, kappa as f32, e as f32, v_o as f32, rho as f32, rho_dot as f32);
        let xi_w = e / rho;
        let v_w = k * ((1.0 + xi_w) / (1.0 - xi_w)).ln();
        let e_dot = kappa * (v_o - v_w);
        let a_w = k * 2.0 / (1.0 - xi_w * xi_w) * (e_dot / rho - xi_w * rho_dot / rho);
        assert_eq!(fl, 0);
        assert!((xi as f64 - xi_w).abs() < 1e-6);
        assert!((v as f64 - v_w).abs() < 1e-5 * (1.0 + v_w.abs()), "ṗ_df {v} vs {v_w}");
        assert!((a as f64 - a_w).abs() < 1e-4 * (1.0 + a_w.abs()), "p̈_df {a} vs {a_w}");
    }
}

/// p̈_df is the time derivative of (3.18): along e(t) = κ(p_o(t) − p_df(t)) with a decaying
/// ρ(t) = (ρ₀ − ρ_∞)e^{−lt} + ρ_∞, a central difference of ṗ_df agrees with the returned p̈_df,
/// ρ̇ term included (without it, this check fails by the size of that term).
#[test]
fn the_estimators_acceleration_is_the_derivative_of_its_velocity() {
    let (k, kappa, l) = (0.5f64, 1.5f64, 1.0f64);
    let rho = |t: f64| 0.49 * (-l * t).exp() + 0.01;
    let rho_dot = |t: f64| -l * 0.49 * (-l * t).exp();
    // The object's and the estimate's motion: e(t) = κ(p_o − p_df) chosen inside the funnel.
    let e = |t: f64| 0.3 * rho(t) * (2.0 * t).sin();
    let v = |t: f64| {
        let xi = e(t) / rho(t);
        k * ((1.0 + xi) / (1.0 - xi)).ln()
    };
    let h = 1e-4;
    for t in [0.3f64, 1.0, 2.2] {
        // ė = κ(ṗ_o − ṗ_df) fixes ṗ_o given ė and ṗ_df.
        let e_dot = (e(t + h) - e(t - h)) / (2.0 * h);
        let v_o = e_dot / kappa + v(t);
        let (_, a, _, _) =
            ppc_estimate(k as f32, kappa as f32, e(t) as f32, v_o as f32, rho(t) as f32, rho_dot(t) as f32);
        let fd = (v(t + h) - v(t - h)) / (2.0 * h);
        let without_rho_dot = {
            let xi = e(t) / rho(t);
            k * 2.0 / (1.0 - xi * xi) * e_dot / rho(t)
        };
        assert!((a as f64 - fd).abs() < 2e-3 * (1.0 + fd.abs()), "t = {t}: p̈_df {a} vs d/dt ṗ_df {fd}");
        assert!((without_rho_dot - fd).abs() > 10.0 * (a as f64 - fd).abs(), "t = {t}: the ρ̇ term is not visible here");
    }
}

/// Outside the estimator's funnel (|e| ≥ ρ) the transform is clipped: ṗ_df = ±k·TRANSFORM_LIMIT,
/// finite, with `FUNNEL_EXIT_FORCE` and `SATURATED`.
#[test]
fn the_estimator_guard_clips_and_flags() {
    for (e, sign) in [(0.6f32, 1.0f32), (-2.0, -1.0)] {
        let (v, a, xi, fl) = ppc_estimate(0.5, 1.5, e, 0.1, 0.5, -0.2);
        assert_eq!(fl, flags::FUNNEL_EXIT_FORCE | flags::SATURATED);
        assert!((v - sign * 0.5 * TRANSFORM_LIMIT).abs() < 1e-5, "{v}");
        assert!(a.is_finite() && xi.abs() >= 1.0);
    }
}

/// The projected gradient step (A.3): M̂⁺ = M̂ − γΔtφz inside [min_kg, max_kg].
#[test]
fn adapt_mass_is_the_projected_gradient_step() {
    let a = MassAdaptation { gain: 2.0, min_kg: 0.5, max_kg: 2.0, followers_mass_kg: 1.0 };
    for (m, phi, z) in [(1.0f32, 9.81f32, 0.3f32), (1.5, -9.81, 2.0), (0.7, 0.2, -5.0)] {
        let (m1, projected) = adapt_mass(&a, m, 0.001, phi, z);
        let want = m as f64 - 2.0 * 0.001 * phi as f64 * z as f64;
        assert!(!projected && (m1 as f64 - want).abs() < 1e-6, "{m1} vs {want}");
    }
}

/// The law itself: a step past a bound lands on it and reports it; a non-finite step changes nothing.
/// (Moved from `mass_projection_is_flagged_and_counted` in `tests/tests/scenario_b_beyond.rs`.)
#[test]
fn adapt_mass_lands_on_the_bounds_and_keeps_a_bad_step() {
    let a = MassAdaptation { gain: 1.0, min_kg: 0.5, max_kg: 2.0, followers_mass_kg: 1.0 };
    assert_eq!(adapt_mass(&a, 1.0, 0.001, 9.81, -1e6), (2.0, true));
    assert_eq!(adapt_mass(&a, 1.0, 0.001, 9.81, 1e6), (0.5, true));
    assert_eq!(adapt_mass(&a, 1.0, 0.001, 9.81, f32::NAN), (1.0, false));
    let (m1, p) = adapt_mass(&a, 1.0, 0.001, 9.81, 1.0);
    assert!(!p && m1 < 1.0);
}

/// The leader's on-board trajectory p_dl = p₀ + vt + A sin(2πft) with its two derivatives.
#[test]
fn the_leaders_sinusoid_and_its_derivatives() {
    let s = SinusoidParams { offset_m: 0.2, velocity_mps: 0.05, amplitude_m: 0.5, frequency_hz: 0.1 };
    let w = 2.0 * std::f64::consts::PI * 0.1;
    for t in [0.0f64, 1.3, 2.5, 7.9, 31.0] {
        let (p, v, a) = s.at(t as f32);
        assert!((p as f64 - (0.2 + 0.05 * t + 0.5 * (w * t).sin())).abs() < 1e-5, "p at {t}");
        assert!((v as f64 - (0.05 + 0.5 * w * (w * t).cos())).abs() < 1e-5, "ṗ at {t}");
        assert!((a as f64 + 0.5 * w * w * (w * t).sin()).abs() < 1e-5, "p̈ at {t}");
    }
}

/// The follower's first tick: p_df(0) = p_o(0) = position − l_i (§3.3, (3.2)), so e = 0, ṗ_df = 0,
/// p̈_df = 2kκṗ_o/ρ₀ (3.19), and the command is (3.10)–(3.14) on (p_df, 0, p̈_df).
#[test]
fn the_followers_first_tick_starts_the_estimate_at_the_object() {
    let params = b1_follower();
    let mut f = ManipFollower::new();
    f.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params }).unwrap();
    let (position, velocity, force) = (0.3f32, 0.2f32, 1.5f32);
    let c = f.step(&ManipSensors { position_m: position, velocity_mps: velocity, force_n: force });
    assert_eq!(c.status.mode, Mode::Running);
    let po = position as f64 + 0.5;
    assert!((c.desired_m as f64 - po).abs() < 1e-6, "p_df(0) = {}", c.desired_m);
    let kappa = error_factor(2.0, 1.0, 0.5) as f64;
    let a_df = 0.5 * 2.0 * kappa * velocity as f64 / 0.5;
    let want = impedance_closed_form(&params.impedance, po, velocity as f64, (po, 0.0, a_df), force as f64);
    assert!((c.force_n as f64 - want).abs() < 1e-4 * (1.0 + want.abs()), "U {} vs {want}", c.force_n);
    assert_eq!(c.status.funnel_margin, 1.0, "ξ = 0");
}

/// `estimator.gain_mps = 1e30` and `target_inertia_kg = 1e-45` were accepted, and the next
/// `Fault`/`NON_FINITE` reply carried `funnel_margin = NaN`. Both are refused now, naming the key
/// and the interval, and at the limits every reply field is finite.
/// (Moved from `tests/tests/finite_replies.rs`.)
#[test]
fn b1_follower_bounds_its_gain_and_target_inertia() {
    let cfg = |params| Configure { control_rate_hz: 1000.0, hold_ticks: 20, params };
    let mut p = b1_follower();
    if let Estimator::Ppc { gain_mps, .. } = &mut p.estimator {
        *gain_mps = 1e30;
    }
    let e = ManipFollower::new().configure(&cfg(p)).unwrap_err();
    assert_eq!(e.param, "gain_mps");
    assert!(matches!(e.reason, Reason::OutOfRange { hi, .. } if hi == ESTIMATOR_GAIN_MAX), "{e:?}");
    let mut p = b1_follower();
    p.impedance.target_inertia_kg = 1e-45;
    let e = ManipFollower::new().configure(&cfg(p)).unwrap_err();
    assert_eq!(e.param, "target_inertia_kg");
    let m_o = p.impedance.object_mass_kg;
    assert_eq!(e.reason, Reason::OutOfRange { lo: 0.1 * m_o, hi: 1000.0 * m_o });
    // At the limits, far from the funnel and the force range's edge: finite, and a fault's margin is 1.
    let mut p = b1_follower();
    p.impedance.target_inertia_kg = 0.1 * m_o;
    if let Estimator::Ppc { gain_mps, .. } = &mut p.estimator {
        *gain_mps = ESTIMATOR_GAIN_MAX;
    }
    let mut f = ManipFollower::new();
    f.configure(&cfg(p)).unwrap();
    for k in 0..2000 {
        let x = if k % 2 == 0 { 99.0 } else { -99.0 };
        let c = f.step(&ManipSensors { position_m: x, velocity_mps: -x / 10.0, force_n: 999.0 });
        let fields = [c.force_n, c.desired_m, c.object_mass_kg, c.status.funnel_margin];
        assert!(fields.iter().all(|v| v.is_finite()), "tick {k}: {c:?}");
        if c.status.mode != Mode::Running {
            assert_eq!(c.status.funnel_margin, 1.0, "tick {k}: {c:?}");
        }
    }
}
