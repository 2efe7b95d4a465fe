//! The Scenario A leader's laws, thesis §2.3: the chained-form gain design (2.46), (2.52) (the
//! spectrum of Λ is the one asked for, and bad gains are refused), the open-loop law (2.53)–(2.55)
//! with its ε stop, the car chart (2.59) whose input map (2.63)–(2.64) inverts (2.60)–(2.61), the
//! closed-loop law (2.59)–(2.66) with its b₁ stop (2.72) and its singular chart, each command
//! checked against the law's closed form computed here in f64, and the scripted A1 turns (each turns
//! by its angle). The tracking law is checked in `tracking.rs`, Astolfi's law alone in `chained.rs`.
//!
//! Moved here from `tests/tests/gains.rs` (tacit-tests, now deleted): `n4_gains_give_the_requested_spectrum`,
//! `n3_gains_give_the_requested_spectrum`, `design_refuses_non_positive_k_and_non_negative_eigenvalues`.

use nalgebra::{Matrix2, Matrix3, Vector2};
use tacit_controllers::mobile::chained::{design3, design4};
use tacit_controllers::mobile::leader::{CarChart, MAX_TURNS};
use tacit_controllers::*;

/// Coefficients (c₂, c₁, c₀) of det(sI − A) = s³ + c₂s² + c₁s + c₀.
fn charpoly3(a: &Matrix3<f64>) -> [f64; 3] {
    let minors = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)] + a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)]
        + a[(1, 1)] * a[(2, 2)]
        - a[(1, 2)] * a[(2, 1)];
    [-a.trace(), minors, -a.determinant()]
}

fn target3(l: [f64; 3]) -> [f64; 3] {
    [-(l[0] + l[1] + l[2]), l[0] * l[1] + l[0] * l[2] + l[1] * l[2], -(l[0] * l[1] * l[2])]
}

const CASES_K: [f32; 4] = [0.05, 0.2, 1.0, 3.0];
const CASES_L: [[f32; 3]; 5] =
    [[-0.5, -0.5, -0.5], [-0.3, -1.0, -2.0], [-1.5, -0.7, -0.2], [-4.0, -4.0, -0.1], [-0.9, -1.1, -1.3]];

#[test]
fn n4_gains_give_the_requested_spectrum() {
    for k in CASES_K {
        for l in CASES_L {
            let g = design4(k, l).unwrap();
            let lam: Matrix3<f64> = g.lambda().map(|x| x as f64);
            let got = charpoly3(&lam);
            let want = target3(l.map(|x| x as f64));
            for i in 0..3 {
                let tol = 1e-4 * (1.0 + want[i].abs());
                assert!((got[i] - want[i]).abs() < tol, "k={k} λ={l:?}: coefficient {i}: {} vs {}", got[i], want[i]);
            }
            // And each requested λ is a root: det(λI − Λ) ≈ 0.
            for &li in &l {
                let d = (Matrix3::identity() * li as f64 - lam).determinant();
                assert!(d.abs() < 1e-3 * (1.0 + want[2].abs()), "k={k} λ={l:?}: det({li}I − Λ) = {d}");
            }
            // Distinct eigenvalues can be checked directly.
            if l[0] != l[1] && l[1] != l[2] && l[0] != l[2] {
                let mut ev: Vec<f64> = lam
                    .complex_eigenvalues()
                    .iter()
                    .map(|c| {
                        assert!(c.im.abs() < 1e-3, "complex eigenvalue {c}");
                        c.re
                    })
                    .collect();
                ev.sort_by(f64::total_cmp);
                let mut want: Vec<f64> = l.iter().map(|&x| x as f64).collect();
                want.sort_by(f64::total_cmp);
                for (a, b) in ev.iter().zip(&want) {
                    assert!((a - b).abs() < 1e-3 * (1.0 + b.abs()), "k={k}: eigenvalues {ev:?} vs {want:?}");
                }
            }
        }
    }
}

#[test]
fn n3_gains_give_the_requested_spectrum() {
    for k in CASES_K {
        for l in [[-0.5f32, -0.5], [-0.2, -3.0], [-1.0, -0.1], [-2.5, -2.5]] {
            let g = design3(k, l).unwrap();
            let lam: Matrix2<f64> = g.lambda().map(|x| x as f64);
            let (tr, det) = (lam.trace(), lam.determinant());
            let (l1, l2) = (l[0] as f64, l[1] as f64);
            assert!((tr - (l1 + l2)).abs() < 1e-5 * (1.0 + tr.abs()), "k={k} λ={l:?}: trace {tr}");
            assert!((det - l1 * l2).abs() < 1e-4 * (1.0 + det.abs()), "k={k} λ={l:?}: det {det}");
        }
    }
}

#[test]
fn design_refuses_non_positive_k_and_non_negative_eigenvalues() {
    assert!(design3(0.0, [-1.0, -1.0]).is_err());
    assert!(design4(-0.2, [-1.0, -1.0, -1.0]).is_err());
    assert!(design4(0.2, [-1.0, 0.0, -1.0]).is_err());
    assert!(design3(0.2, [0.5, -1.0]).is_err());
    assert!(design4(f32::NAN, [-1.0, -1.0, -1.0]).is_err());
}

fn configured(params: LeaderParams, rate: f32) -> Leader {
    let mut l = Leader::new();
    l.configure(&Configure { control_rate_hz: rate, hold_ticks: 20, params }).unwrap();
    l
}

fn sensors(x_m: f32, y_m: f32, theta_rad: f32, phi_l_rad: f32) -> LeaderSensors {
    LeaderSensors { x_m, y_m, theta_rad, phi_l_rad }
}

fn close(got: f32, want: f64, what: &str) {
    assert!((got as f64 - want).abs() < 2e-5 * (1.0 + want.abs()), "{what}: {got} vs {want}");
}

/// The open-loop law (2.55): u_l = −k x_l / cos θ_l, r_l = cos²θ_l (p₂ tan θ_l + p₃ y_l / x_l), the
/// chained form (2.53) under Astolfi's law (2.51) mapped back by (2.54); zero once |k x_l| ≤ ε.
#[test]
fn open_loop_commands_are_2_55() {
    let p = OpenLoopParams {
        k_per_s: 0.2,
        eigenvalues_per_s: [-0.5, -0.7],
        stop_epsilon_mps: 0.01,
        position_range_m: 1000.0,
        shaping: Default::default(),
    };
    let g = design3(p.k_per_s, p.eigenvalues_per_s).unwrap();
    let (k, p2, p3) = (p.k_per_s as f64, g.p.x as f64, g.p.y as f64);
    let mut l = configured(LeaderParams::OpenLoop(p), 100.0);
    for (x, y, th) in [(4.0f32, 1.0f32, 0.3f32), (-3.0, 0.5, -1.2), (2.0, -2.0, 2.8), (0.5, 0.1, 0.0)] {
        let c = l.step(&sensors(x, y, th, 0.0));
        assert_eq!(c.status.mode, Mode::Running);
        let (xd, yd, t) = (x as f64, y as f64, th as f64);
        close(c.u_mps, -k * xd / t.cos(), "u_l (2.55)");
        close(c.r_radps, t.cos().powi(2) * (p2 * t.tan() + p3 * yd / xd), "r_l (2.55)");
    }
    // |k x_l| ≤ ε: stopped, zero command; just above it the law runs again.
    let c = l.step(&sensors(0.049, 1.0, 0.3, 0.0));
    assert_eq!((c.status.mode, c.u_mps, c.r_radps), (Mode::Stopped, 0.0, 0.0));
    assert_eq!(l.step(&sensors(0.051, 1.0, 0.3, 0.0)).status.mode, Mode::Running);
    // θ_l = π/2: cos θ_l = 0, (2.53) is singular.
    let c = l.step(&sensors(4.0, 1.0, core::f32::consts::FRAC_PI_2, 0.0));
    assert_eq!(c.status.mode, Mode::Fault);
    assert_ne!(c.status.flags & flags::SINGULAR, 0);
}

/// (2.63)–(2.64) invert the input change (2.60)–(2.61): v₁ = u cos φ cos θ,
/// v₂ = (3/l²) sec⁴θ sin θ sin²φ sec φ · u + (1/l) sec³θ sec²φ · r; and z is (2.59).
#[test]
fn the_car_charts_inputs_invert_2_60_and_2_61() {
    let l = 0.98f64;
    for (th, ph) in [(0.3f64, 0.2f64), (-1.0, 0.9), (0.05, -1.2), (1.3, -0.4)] {
        let c = CarChart::new(l as f32, th as f32, ph as f32).unwrap();
        let z = c.z(2.0, -1.5);
        let sec = 1.0 / th.cos();
        close(z.x, 2.0, "z₁ = x");
        close(z.y, sec.powi(3) * ph.tan() / l, "z₂ = sec³θ tan φ / l");
        close(z.z, th.tan(), "z₃ = tan θ");
        close(z.w, -1.5, "z₄ = y");
        for v in [Vector2::new(0.4f32, -0.3f32), Vector2::new(-1.0, 2.0)] {
            let (u, r) = c.inputs(&v);
            let (u, r) = (u as f64, r as f64);
            let v1 = u * ph.cos() * th.cos();
            let v2 = 3.0 / (l * l) * sec.powi(4) * th.sin() * ph.sin().powi(2) / ph.cos() * u
                + sec.powi(3) / (ph.cos().powi(2) * l) * r;
            assert!((v1 - v.x as f64).abs() < 1e-4 * (1.0 + v1.abs()), "θ={th} φ={ph}: v₁ {v1} vs {}", v.x);
            assert!((v2 - v.y as f64).abs() < 1e-4 * (1.0 + v2.abs()), "θ={th} φ={ph}: v₂ {v2} vs {}", v.y);
        }
    }
    // The chart ends where (2.59) does: |θ| = π/2 and |φ| = π/2 (a jack-knife).
    assert!(CarChart::new(1.0, core::f32::consts::FRAC_PI_2, 0.1).is_none());
    assert!(CarChart::new(1.0, 0.1, -core::f32::consts::FRAC_PI_2).is_none());
}

/// The closed-loop law: the formation's car is at θ = θ_l − φ_l with its rear point
/// (x, y) = p_l − L_d(cos θ, sin θ); z by (2.59), v by Astolfi's law (2.51) for n = 4, (u, r) by
/// (2.63)–(2.64) and r_l = r + u_l sin φ_l / L₀ (2.66); zero once |z₁| ≤ b₁ (2.72).
#[test]
fn closed_loop_commands_are_2_59_to_2_66_with_the_b1_stop() {
    let p = ClosedLoopParams {
        k_per_s: 0.2,
        eigenvalues_per_s: [-0.5, -0.6, -0.7],
        stop_bound_m: 0.01,
        bar_length_desired_m: 0.98,
        bar_length_natural_m: 1.0,
        position_range_m: 1000.0,
        shaping: Default::default(),
    };
    let g = design4(p.k_per_s, p.eigenvalues_per_s).unwrap();
    let (k, p2, p3, p4) = (p.k_per_s as f64, g.p.x as f64, g.p.y as f64, g.p.z as f64);
    let (ld, l0) = (p.bar_length_desired_m as f64, p.bar_length_natural_m as f64);
    let mut l = configured(LeaderParams::ClosedLoop(p), 1000.0);
    for (xl, yl, thl, phl) in [(4.0f32, 1.0f32, 0.3f32, 0.0f32), (-3.0, -0.5, 0.5, 0.4), (2.5, 0.8, -0.2, -0.6)] {
        let c = l.step(&sensors(xl, yl, thl, phl));
        assert_eq!(c.status.mode, Mode::Running);
        let phi = phl as f64;
        let th = thl as f64 - phi;
        let (x, y) = (xl as f64 - ld * th.cos(), yl as f64 - ld * th.sin());
        let sec = 1.0 / th.cos();
        let z = [x, sec.powi(3) * phi.tan() / ld, th.tan(), y];
        let v1 = -k * z[0];
        let v2 = p2 * z[1] + p3 * z[2] / z[0] + p4 * z[3] / (z[0] * z[0]);
        let u = v1 / (phi.cos() * th.cos());
        let r = -(3.0 / ld) * phi.sin().powi(2) * th.tan() * sec * v1 + ld * phi.cos().powi(2) * th.cos().powi(3) * v2;
        close(c.u_mps, u, "u (2.63)");
        close(c.r_radps, r + u * phi.sin() / l0, "r_l (2.64), (2.66)");
    }
    // The rear point within b₁ of x = 0: stopped (2.72).
    let c = l.step(&sensors(0.98 + 0.009, 0.3, 0.0, 0.0));
    assert_eq!((c.status.mode, c.u_mps, c.r_radps), (Mode::Stopped, 0.0, 0.0));
    assert_eq!(l.step(&sensors(0.98 + 0.011, 0.3, 0.0, 0.0)).status.mode, Mode::Running);
    // φ_l = π/2: the chart (2.59) is singular.
    let c = l.step(&sensors(4.0, 1.0, 0.3, core::f32::consts::FRAC_PI_2));
    assert_eq!((c.status.mode, c.u_mps, c.r_radps), (Mode::Fault, 0.0, 0.0));
    assert_ne!(c.status.flags & flags::SINGULAR, 0);
}

/// The scripted A1 leader: constant u, and r = (2·angle/D)·sin²(π(t − t₀)/D) during each turn, so
/// that each turn changes the heading by exactly its angle (∫r dt = angle) and nothing between turns.
#[test]
fn scripted_turns_turn_by_their_angle() {
    let turns = [
        Turn { start_s: 1.0, duration_s: 2.0, angle_rad: core::f32::consts::FRAC_PI_2 },
        Turn { start_s: 5.0, duration_s: 4.0, angle_rad: -1.0 },
        Turn::default(),
        Turn::default(),
    ];
    assert_eq!(turns.len(), MAX_TURNS);
    let p =
        ScriptedParams { speed_mps: 0.25, turns, turn_count: 2, position_range_m: 1000.0, shaping: Default::default() };
    let rate = 1000.0;
    let mut l = configured(LeaderParams::Scripted(p), rate);
    let (mut first, mut second, mut between) = (0.0f64, 0.0f64, 0.0f64);
    for k in 0..10_000u32 {
        let t = k as f64 / rate as f64;
        let c = l.step(&sensors(0.0, 0.0, 0.0, 0.0));
        assert_eq!(c.status.mode, Mode::Running);
        assert_eq!(c.u_mps, 0.25);
        let want = if (1.0..3.0).contains(&t) {
            std::f64::consts::PI * (std::f64::consts::PI * (t - 1.0) / 2.0).sin().powi(2) / 2.0
        } else if (5.0..9.0).contains(&t) {
            -0.5 * (std::f64::consts::PI * (t - 5.0) / 4.0).sin().powi(2)
        } else {
            0.0
        };
        assert!((c.r_radps as f64 - want).abs() < 1e-5, "t = {t}: r {} vs {want}", c.r_radps);
        let dr = c.r_radps as f64 / rate as f64;
        match t {
            t if (1.0..3.0).contains(&t) => first += dr,
            t if (5.0..9.0).contains(&t) => second += dr,
            _ => between += dr,
        }
    }
    assert!((first - std::f64::consts::FRAC_PI_2).abs() < 1e-4, "first turn: {first}");
    assert!((second + 1.0).abs() < 1e-4, "second turn: {second}");
    assert!(between.abs() < 1e-4, "between the turns: {between}");
}

/// Command shaping (controllers/src/mobile/shaping.rs): from rest, a shaped scripted leader ramps its
/// speed at a·T per tick, flagged `SATURATED` while the limit binds, and then sends the law's own
/// commands unflagged; the turn's yaw rate, slower than its limit, passes unchanged. A negative limit
/// is refused naming its key.
#[test]
fn a_shaped_leader_ramps_to_the_laws_command_and_then_sends_it() {
    let turns =
        [Turn { start_s: 1.0, duration_s: 2.0, angle_rad: 1.0 }, Turn::default(), Turn::default(), Turn::default()];
    let shaping = Shaping { max_accel_mps2: 1.0, max_yaw_accel_radps2: 10.0 };
    let p = ScriptedParams { speed_mps: 0.25, turns, turn_count: 1, position_range_m: 1000.0, shaping };
    let rate = 1000.0;
    let mut shaped = configured(LeaderParams::Scripted(p), rate);
    let mut plain = configured(LeaderParams::Scripted(ScriptedParams { shaping: Shaping::default(), ..p }), rate);
    for k in 0..3000u32 {
        let (c, want) = (shaped.step(&sensors(0.0, 0.0, 0.0, 0.0)), plain.step(&sensors(0.0, 0.0, 0.0, 0.0)));
        if k < 249 {
            assert!((c.u_mps - 0.001 * (k + 1) as f32).abs() < 1e-5, "tick {k}: u {}", c.u_mps);
            assert_eq!(c.status.flags & flags::SATURATED, flags::SATURATED, "tick {k}");
        } else if k > 250 {
            assert_eq!((c.u_mps, c.r_radps, c.status.flags), (want.u_mps, want.r_radps, 0), "tick {k}");
        }
    }
    let bad = ScriptedParams { shaping: Shaping { max_accel_mps2: -1.0, max_yaw_accel_radps2: 0.0 }, ..p };
    let e = Leader::new().configure(&Configure {
        control_rate_hz: rate,
        hold_ticks: 20,
        params: LeaderParams::Scripted(bad),
    });
    assert_eq!(e.unwrap_err().param, "shaping.max_accel_mps2");
}
