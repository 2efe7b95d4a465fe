//! The Scenario A follower's law, thesis §2.2: the force/torque commands (2.25)–(2.26) on the
//! normalised errors (2.27)–(2.28), checked against their closed form in f64; the funnel guard (a
//! normalised error at or past ±1 gives a finite, clipped, flagged command); the step running the law
//! on the performance functions ρ_f(t), ρ_τ(t) of (2.19), (2.22); and the gain limit that keeps every
//! command finite. The transform itself is checked in `ppc.rs`.
//!
//! Moved here from `tests/tests/bad_input.rs` (tacit-tests): `funnel_exit_saturates_and_flags` and
//! `extreme_gains_are_refused_and_the_limit_gives_a_finite_command`, with the `[follower]` table of
//! `scenarios/mobile/a1-follower-manoeuvres.toml` written out below.

use proptest::prelude::*;
use tacit_controllers::config::Reason;
use tacit_controllers::mobile::follower::{follower_law, GAIN_LIMIT};
use tacit_controllers::ppc::{Performance, TRANSFORM_LIMIT, XI_LIMIT};
use tacit_controllers::*;

/// The `[follower]` table of `scenarios/mobile/a1-follower-manoeuvres.toml` (thesis §2.2.3:
/// ρ = (ρ₀ − 0.1)e^{−0.5t} + 0.1, k_f = k_τ = 0.1).
fn a1() -> FollowerParams {
    FollowerParams {
        force_desired_n: 10.0,
        force_max_n: 50.0,
        torque_max_nm: 30.0,
        rho_f0_n: 50.0,
        rho_f_inf_n: 0.1,
        rho_f_decay_per_s: 0.5,
        rho_tau0_nm: 30.0,
        rho_tau_inf_nm: 0.1,
        rho_tau_decay_per_s: 0.5,
        k_f_mps: 0.1,
        k_tau_radps: 0.1,
        force_range_n: 200.0,
        torque_range_nm: 100.0,
        position_range_m: 1000.0,
    }
}

/// The a1 follower at 5 kHz, as `tests/tests/bad_input.rs` configured it.
fn configured_follower() -> Follower {
    let mut f = Follower::new();
    f.configure(&Configure { control_rate_hz: 5000.0, hold_ticks: 20, params: a1() }).unwrap();
    f
}

/// ln((1 + ξ)/(1 − ξ)) in f64.
fn ln_ratio(xi: f64) -> f64 {
    ((1.0 + xi) / (1.0 - xi)).ln()
}

/// u_f = −k_f ln((1 + ξ_f)/(1 − ξ_f)) (2.25), r_f = k_τ ln((1 + ξ_τ)/(1 − ξ_τ)) (2.26), with
/// ξ_f = 2e_f/ρ_f, e_f = F − F_d − ρ_f/2 (2.27) and ξ_τ = T/ρ_τ (2.28), inside both funnels.
#[test]
fn the_law_is_the_closed_form_of_2_25_to_2_28() {
    let p = FollowerParams { k_f_mps: 0.3, k_tau_radps: 0.7, ..a1() };
    let mut checked = 0;
    for rho_f in [50.0f32, 7.5, 0.1] {
        for rho_tau in [30.0f32, 2.0, 0.1] {
            // F over (F_d, F_d + ρ_f) and T over (−ρ_τ, ρ_τ), the funnels' interiors, away from their edges.
            for i in 1..20 {
                for j in 1..20 {
                    let force = p.force_desired_n + rho_f * i as f32 / 20.0;
                    let torque = rho_tau * (j as f32 / 10.0 - 1.0);
                    let law = follower_law(&p, force, torque, rho_f, rho_tau);
                    let e_f = force as f64 - p.force_desired_n as f64 - 0.5 * rho_f as f64;
                    let xi_f = 2.0 * e_f / rho_f as f64;
                    let xi_tau = torque as f64 / rho_tau as f64;
                    let u = -(p.k_f_mps as f64) * ln_ratio(xi_f);
                    let r = p.k_tau_radps as f64 * ln_ratio(xi_tau);
                    assert!((law.xi_f as f64 - xi_f).abs() < 1e-5, "ξ_f {} vs {xi_f}", law.xi_f);
                    assert!((law.xi_tau as f64 - xi_tau).abs() < 1e-5, "ξ_τ {} vs {xi_tau}", law.xi_tau);
                    assert!(
                        (law.u_mps as f64 - u).abs() < 1e-4 * (1.0 + u.abs()),
                        "F = {force}: u {} vs {u}",
                        law.u_mps
                    );
                    assert!(
                        (law.r_radps as f64 - r).abs() < 1e-4 * (1.0 + r.abs()),
                        "T = {torque}: r {} vs {r}",
                        law.r_radps
                    );
                    assert_eq!(law.flags, 0, "inside both funnels");
                    checked += 1;
                }
            }
        }
    }
    assert_eq!(checked, 9 * 19 * 19);
    // The signs the thesis's proof needs: too much compression backs off (u < 0), a positive torque turns (r > 0).
    let law = follower_law(&p, 40.0, 8.0, 50.0, 30.0);
    assert!(law.u_mps < 0.0 && law.r_radps > 0.0, "{law:?}");
}

/// Outside a funnel (|ξ| ≥ 1) the guard clips ξ to ±XI_LIMIT, so the command is ∓k·TRANSFORM_LIMIT,
/// and raises the funnel's exit flag and `SATURATED`; between XI_LIMIT and 1 it clips without an exit.
#[test]
fn outside_a_funnel_the_command_is_clipped_and_flagged() {
    let p = a1();
    let (rho_f, rho_tau) = (2.0f32, 1.0f32);
    // F = F_d + 2ρ_f: ξ_f = 3.
    let law = follower_law(&p, p.force_desired_n + 2.0 * rho_f, 0.0, rho_f, rho_tau);
    assert_eq!(law.flags, flags::FUNNEL_EXIT_FORCE | flags::SATURATED);
    assert!((law.u_mps + p.k_f_mps * TRANSFORM_LIMIT).abs() < 1e-6, "{law:?}");
    assert_eq!(law.r_radps, 0.0);
    // F = F_d − ρ_f: ξ_f = −3, the other side.
    let law = follower_law(&p, p.force_desired_n - rho_f, 0.0, rho_f, rho_tau);
    assert_eq!(law.flags, flags::FUNNEL_EXIT_FORCE | flags::SATURATED);
    assert!((law.u_mps - p.k_f_mps * TRANSFORM_LIMIT).abs() < 1e-6, "{law:?}");
    // T = −1.5ρ_τ with F on the funnel's centre line (ξ_f = 0).
    let law = follower_law(&p, p.force_desired_n + 0.5 * rho_f, -1.5 * rho_tau, rho_f, rho_tau);
    assert_eq!(law.flags, flags::FUNNEL_EXIT_TORQUE | flags::SATURATED);
    assert!((law.r_radps + p.k_tau_radps * TRANSFORM_LIMIT).abs() < 1e-6, "{law:?}");
    assert_eq!(law.u_mps, 0.0);
    // ξ_τ between XI_LIMIT and 1: clipped, but still inside the funnel.
    let xi = 1.0 - 1.0 / 4_194_304.0;
    assert!(xi > XI_LIMIT && xi < 1.0);
    let law = follower_law(&p, p.force_desired_n + 0.5 * rho_f, xi * rho_tau, rho_f, rho_tau);
    assert_eq!(law.flags, flags::SATURATED);
}

/// Each step runs (2.25)–(2.26) on ρ_f(t), ρ_τ(t) at t = k·Δt (the first step at t = 0), and reports
/// the funnel margin 1 − max(|ξ_f|, |ξ_τ|).
#[test]
fn each_step_runs_the_law_on_the_performance_functions() {
    let p = a1();
    let rate = 1000.0f32;
    let mut f = Follower::new();
    f.configure(&Configure { control_rate_hz: rate, hold_ticks: 20, params: p }).unwrap();
    let perf_f = Performance { initial: p.rho_f0_n, steady: p.rho_f_inf_n, decay_per_s: p.rho_f_decay_per_s };
    let perf_tau = Performance { initial: p.rho_tau0_nm, steady: p.rho_tau_inf_nm, decay_per_s: p.rho_tau_decay_per_s };
    for k in 0..3000u32 {
        let t = k as f64 / rate as f64;
        let rho_f = 49.9 * (-0.5 * t).exp() + 0.1;
        let rho_tau = 29.9 * (-0.5 * t).exp() + 0.1;
        assert!(
            (perf_f.at(t as f32) as f64 - rho_f).abs() < 1e-5 && (perf_tau.at(t as f32) as f64 - rho_tau).abs() < 1e-5
        );
        // Readings that stay inside both shrinking funnels: F on the centre line, T at a third of ρ_τ.
        let force = p.force_desired_n as f64 + 0.5 * rho_f + 0.1 * rho_f * (0.01 * k as f64).sin();
        let torque = rho_tau / 3.0;
        let c = f.step(&FollowerSensors { force_n: force as f32, torque_nm: torque as f32, ..Default::default() });
        assert_eq!(c.status.mode, Mode::Running);
        let xi_f = 2.0 * (force - p.force_desired_n as f64 - 0.5 * rho_f) / rho_f;
        let xi_tau = torque / rho_tau;
        let u = -(p.k_f_mps as f64) * ln_ratio(xi_f);
        let r = p.k_tau_radps as f64 * ln_ratio(xi_tau);
        assert!((c.u_mps as f64 - u).abs() < 1e-5, "tick {k}: u {} vs {u}", c.u_mps);
        assert!((c.r_radps as f64 - r).abs() < 1e-5, "tick {k}: r {} vs {r}", c.r_radps);
        let margin = 1.0 - xi_f.abs().max(xi_tau.abs());
        assert!((c.status.funnel_margin as f64 - margin).abs() < 1e-5, "tick {k}");
    }
    assert_eq!(f.tick(), 3000);
}

proptest! {
    /// Plausible-range sensors far outside the funnel: finite, flagged commands.
    /// (Moved from `tests/tests/bad_input.rs`.)
    #[test]
    fn funnel_exit_saturates_and_flags(force in -50.0f32..150.0, torque in -60.0f32..60.0) {
        let mut f = configured_follower();
        for _ in 0..200_000 { f.step(&FollowerSensors { force_n: 10.05, ..Default::default() }); }
        let cmd = f.step(&FollowerSensors { force_n: force, torque_nm: torque, ..Default::default() });
        prop_assert!(cmd.u_mps.is_finite() && cmd.r_radps.is_finite());
        let outside = !(force - 10.0 > 0.0 && force - 10.0 < 0.1000001) || torque.abs() >= 0.1000001;
        if outside {
            prop_assert!(cmd.status.flags & (flags::FUNNEL_EXIT_FORCE | flags::FUNNEL_EXIT_TORQUE) != 0);
            prop_assert!(cmd.status.funnel_margin <= 0.0);
        }
        prop_assert!(cmd.u_mps.abs() <= 0.1 * TRANSFORM_LIMIT + 1e-6);
    }
}

/// Found by `cargo xtask fuzz`: extreme gains (k_f = 3.4·10³⁸) overflowed the follower's command to
/// +∞. Gains above `GAIN_LIMIT` are now refused at `Configure`, naming the key, and at the limit
/// itself the most saturated command is still finite. (Moved from `tests/tests/bad_input.rs`.)
#[test]
fn extreme_gains_are_refused_and_the_limit_gives_a_finite_command() {
    for (key, set) in [
        ("k_f_mps", (|p: &mut FollowerParams, v| p.k_f_mps = v) as fn(&mut FollowerParams, f32)),
        ("k_tau_radps", |p: &mut FollowerParams, v| p.k_tau_radps = v),
    ] {
        let mut p = a1();
        set(&mut p, 3.4e38);
        let e =
            Follower::new().configure(&Configure { control_rate_hz: 5000.0, hold_ticks: 20, params: p }).unwrap_err();
        assert_eq!(e.param, key);
        assert!(matches!(e.reason, Reason::OutOfRange { hi, .. } if hi == GAIN_LIMIT), "{e:?}");
        set(&mut p, GAIN_LIMIT);
        let mut f = Follower::new();
        f.configure(&Configure { control_rate_hz: 5000.0, hold_ticks: 20, params: p }).unwrap();
        // Far outside both funnels: both transforms saturate.
        for (force_n, torque_nm) in [(200.0, 50.0), (-200.0, -50.0)] {
            let c = f.step(&FollowerSensors { force_n, torque_nm, ..Default::default() });
            assert!(c.u_mps.is_finite() && c.r_radps.is_finite(), "{c:?}");
            assert!(c.status.flags & flags::SATURATED != 0, "{c:?}");
        }
    }
}
