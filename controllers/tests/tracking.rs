//! The tracking leader: its on-board reference is a motion of the car-like model, its gains place the
//! linearised error's spectrum, it commands the reference's own inputs at zero error, and it refuses
//! bad parameters by name.

use nalgebra::{Matrix3, Vector2, Vector4};
use tacit_controllers::config::Reason;
use tacit_controllers::mobile::chained::{design_tracking, TrackingGains};
use tacit_controllers::mobile::leader::CarChart;
use tacit_controllers::*;

fn params() -> TrackingParams {
    TrackingParams {
        k1_per_s: 0.5,
        eigenvalues_per_m: [-2.0, -2.0, -2.0],
        speed_x_mps: 0.2,
        reverse: false,
        start_x_m: -5.0,
        start_y_m: 0.0,
        amplitude_m: 0.5,
        wavelength_m: 6.0,
        bar_length_desired_m: 0.98,
        bar_length_natural_m: 1.0,
        position_range_m: 1000.0,
        shaping: Default::default(),
    }
}

/// References with larger speeds and curvatures than the shipped one, forward and reversing.
fn references() -> Vec<TrackingParams> {
    let base = params();
    vec![
        base,
        TrackingParams { reverse: true, start_x_m: 3.0, ..base },
        TrackingParams { speed_x_mps: 1.0, amplitude_m: 0.8, wavelength_m: 4.0, ..base },
        TrackingParams { speed_x_mps: 0.7, amplitude_m: -0.3, wavelength_m: 2.5, reverse: true, ..base },
        TrackingParams { amplitude_m: 0.0, ..base },
    ]
}

/// Central difference of `f` at `t`, in f64.
fn rate<const N: usize>(f: impl Fn(f32) -> [f32; N], t: f32, h: f32) -> [f64; N] {
    let (a, b) = (f(t - h), f(t + h));
    core::array::from_fn(|i| (b[i] as f64 - a[i] as f64) / (2.0 * h as f64))
}

fn close(what: &str, got: f64, want: f64, tol: f64) {
    assert!((got - want).abs() <= tol * (1.0 + want.abs()), "{what}: {got} vs {want}");
}

/// The reference's chained state obeys the chained form (2.62) with its own (u₁d, u₂d): ż₁ = u₁,
/// ż₂ = u₂, ż₃ = z₂u₁, ż₄ = z₃u₁.
#[test]
fn reference_obeys_the_chained_form() {
    let h = 0.02;
    for p in references() {
        let z = |t: f32| {
            let z = p.reference(t).z;
            [z.x, z.y, z.z, z.w]
        };
        let mut t = 0.05f32;
        while t < 40.0 {
            let d = p.reference(t);
            let dz = rate(z, t, h);
            let (u1, u2) = (d.u1 as f64, d.u2 as f64);
            close("ż₁ = u₁", dz[0], u1, 1e-3);
            close("ż₂ = u₂", dz[1], u2, 1e-3);
            close("ż₃ = z₂u₁", dz[2], d.z.y as f64 * u1, 1e-3);
            close("ż₄ = z₃u₁", dz[3], d.z.z as f64 * u1, 1e-3);
            t += 0.73;
        }
    }
}

/// The reference, as a car pose (x, y, θ, φ) through (2.59), moves as the car (2.58) does under the
/// inputs (u, r) that (2.63)–(2.64) give from its (u₁d, u₂d).
#[test]
fn reference_is_a_motion_of_the_car_like_model() {
    let h = 0.02;
    for p in references() {
        let l = p.bar_length_desired_m;
        let pose = |t: f32| p.reference(t).pose(l);
        let mut t = 0.05f32;
        while t < 40.0 {
            let d = p.reference(t);
            let [_, _, theta, phi] = pose(t);
            assert!(theta.abs() < 1.2 && phi.abs() < 1.2, "t = {t}: θ = {theta}, φ = {phi}");
            let chart = CarChart::new(l, theta, phi).expect("the reference stays in the chart of (2.59)");
            let (u, r) = chart.inputs(&Vector2::new(d.u1, d.u2));
            let (u, r, th, ph, l) = (u as f64, r as f64, theta as f64, phi as f64, l as f64);
            let dp = rate(pose, t, h);
            close("ẋ = u cos φ cos θ", dp[0], u * ph.cos() * th.cos(), 1e-3);
            close("ẏ = u cos φ sin θ", dp[1], u * ph.cos() * th.sin(), 1e-3);
            close("θ̇ = u sin φ / l", dp[2], u * ph.sin() / l, 1e-3);
            close("φ̇ = r", dp[3], r, 2e-3);
            // And its chained state is the chart's z at its pose (2.59).
            let z = chart.z(d.z.x, d.z.w);
            assert!((z - d.z).norm() < 1e-4 * (1.0 + d.z.norm()), "t = {t}: {z:?} vs {:?}", d.z);
            t += 0.61;
        }
    }
}

/// The reference starts where it is told, and runs backward when reversing.
#[test]
fn reference_starts_at_its_start_and_runs_its_way() {
    for p in references() {
        let d0 = p.reference(0.0);
        assert_eq!((d0.z.x, d0.z.w), (p.start_x_m, p.start_y_m));
        let sign = if p.reverse { -1.0 } else { 1.0 };
        assert_eq!(d0.u1, sign * p.speed_x_mps);
        assert!(sign * (p.reference(10.0).z.x - p.start_x_m) > 0.0);
    }
}

/// Coefficients (c₂, c₁, c₀) of det(sI − A) = s³ + c₂s² + c₁s + c₀.
fn charpoly3(a: &Matrix3<f64>) -> [f64; 3] {
    let minors = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)] + a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)]
        + a[(1, 1)] * a[(2, 2)]
        - a[(1, 2)] * a[(2, 1)];
    [-a.trace(), minors, -a.determinant()]
}

/// With u₁ = u₁d constant, the (z̃₂, z̃₃, z̃₄) part of the linearised error under the law has its
/// poles at |u₁d|·μᵢ, forward and backward: read the closed loop's matrix off the law itself.
#[test]
fn linearised_error_has_the_requested_poles_forward_and_backward() {
    for mu in [[-2.0f32, -2.0, -2.0], [-0.5, -1.0, -3.0], [-4.0, -0.2, -1.5]] {
        let g: TrackingGains = design_tracking(0.5, mu).unwrap();
        for u1d in [0.2f32, -0.2, 1.5, -0.7] {
            // Column j: the closed loop's response to a unit error in z̃_{j+2}, u₂d = 0.
            let mut a = Matrix3::<f64>::zeros();
            for j in 0..3 {
                let mut e = Vector4::zeros();
                e[j + 1] = 1.0;
                let v = g.law(&e, u1d, 0.0);
                // ż̃₂ = v₂ − u₂d; ż̃₃ = u₁d z̃₂; ż̃₄ = u₁d z̃₃ (linearised about the reference, z̃₁ = 0).
                a[(0, j)] = v.y as f64;
            }
            a[(1, 0)] = u1d as f64;
            a[(2, 1)] = u1d as f64;
            let got = charpoly3(&a);
            let s = (u1d as f64).abs();
            let m = mu.map(|x| x as f64 * s);
            let want = [-(m[0] + m[1] + m[2]), m[0] * m[1] + m[0] * m[2] + m[1] * m[2], -(m[0] * m[1] * m[2])];
            for i in 0..3 {
                close(&format!("μ = {mu:?}, u₁d = {u1d}: coefficient {i}"), got[i], want[i], 1e-5);
            }
            // And the z̃₁ loop: v₁ − u₁d = −k₁z̃₁.
            let v = g.law(&Vector4::new(1.0, 0.0, 0.0, 0.0), u1d, 0.0);
            assert!((v.x - u1d + 0.5).abs() < 1e-6, "v₁ − u₁d = {}", v.x - u1d);
        }
    }
}

fn configured(p: TrackingParams, rate_hz: f32) -> Leader {
    let mut l = Leader::new();
    l.configure(&Configure { control_rate_hz: rate_hz, hold_ticks: 20, params: LeaderParams::Tracking(p) }).unwrap();
    l
}

/// Sensors of a leader whose formation sits exactly on the reference at `t`.
fn on_reference(p: &TrackingParams, t: f32) -> LeaderSensors {
    let l = p.bar_length_desired_m;
    let [x, y, theta, phi] = p.reference(t).pose(l);
    LeaderSensors {
        x_m: x + l * libm::cosf(theta),
        y_m: y + l * libm::sinf(theta),
        theta_rad: theta + phi,
        phi_l_rad: phi,
    }
}

/// On the reference, the feedback vanishes: the leader commands the reference car's own inputs, with
/// r_l = r + u sin φ / L₀ (2.66); off it, it steers back (a lateral error to the left turns it right).
#[test]
fn on_the_reference_the_leader_drives_the_reference_inputs() {
    for p in references() {
        let rate = 100.0;
        let mut leader = configured(p, rate);
        for k in 0..400u32 {
            let t = k as f32 / rate;
            let s = on_reference(&p, t);
            let c = leader.step(&s);
            assert_eq!(c.status.mode, Mode::Running, "t = {t}");
            let d = p.reference(t);
            let [_, _, theta, phi] = d.pose(p.bar_length_desired_m);
            let (u, r) = CarChart::new(p.bar_length_desired_m, theta, phi).unwrap().inputs(&Vector2::new(d.u1, d.u2));
            let r_l = r + u * libm::sinf(phi) / p.bar_length_natural_m;
            assert!((c.u_mps - u).abs() < 2e-4 * (1.0 + u.abs()), "t = {t}: u {} vs {u}", c.u_mps);
            assert!((c.r_radps - r_l).abs() < 2e-3 * (1.0 + r_l.abs()), "t = {t}: r {} vs {r_l}", c.r_radps);
        }
    }
    // A lateral offset to the left of a straight reference makes the leader steer right (r < 0), forward.
    let p = TrackingParams { amplitude_m: 0.0, ..params() };
    let mut s = on_reference(&p, 0.0);
    s.y_m += 0.1;
    let c = configured(p, 100.0).step(&s);
    assert!(c.r_radps < 0.0 && c.u_mps > 0.0, "{c:?}");
}

#[test]
fn tracking_leader_faults_on_bad_sensors_and_at_the_chart_singularity() {
    let p = params();
    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        for field in 0..4 {
            let mut s = on_reference(&p, 0.0);
            match field {
                0 => s.x_m = bad,
                1 => s.y_m = bad,
                2 => s.theta_rad = bad,
                _ => s.phi_l_rad = bad,
            }
            let c = configured(p, 1000.0).step(&s);
            assert_eq!((c.status.mode, c.u_mps, c.r_radps), (Mode::Fault, 0.0, 0.0), "field {field} = {bad}");
            assert!(c.status.flags & flags::SENSOR_FAULT != 0);
        }
    }
    // |φ_l| = π/2 (jack-knife): the car model no longer holds.
    let s = LeaderSensors { x_m: 0.0, y_m: 0.0, theta_rad: 1.6, phi_l_rad: 1.6 };
    let c = configured(p, 1000.0).step(&s);
    assert_eq!((c.status.mode, c.u_mps, c.r_radps), (Mode::Fault, 0.0, 0.0));
    assert!(c.status.flags & flags::SINGULAR != 0);
}

/// Every parameter is checked; the refusal names the key, and the leader stays unconfigured.
#[test]
fn bad_tracking_parameters_are_refused_by_name() {
    let base = params();
    let nan = f32::NAN;
    let cases: Vec<(TrackingParams, &str, Option<Reason>)> = vec![
        (TrackingParams { k1_per_s: 0.0, ..base }, "k1_per_s", Some(Reason::NotPositive)),
        (TrackingParams { k1_per_s: nan, ..base }, "k1_per_s", Some(Reason::NotFinite)),
        (
            TrackingParams { eigenvalues_per_m: [-1.0, 0.0, -1.0], ..base },
            "eigenvalues_per_m",
            Some(Reason::NotNegative),
        ),
        (
            TrackingParams { eigenvalues_per_m: [-1.0, -1.0, 0.5], ..base },
            "eigenvalues_per_m",
            Some(Reason::NotNegative),
        ),
        (TrackingParams { eigenvalues_per_m: [nan, -1.0, -1.0], ..base }, "eigenvalues_per_m", Some(Reason::NotFinite)),
        (TrackingParams { speed_x_mps: 0.0, ..base }, "speed_x_mps", Some(Reason::NotPositive)),
        (TrackingParams { speed_x_mps: -0.2, ..base }, "speed_x_mps", Some(Reason::NotPositive)),
        (TrackingParams { speed_x_mps: f32::INFINITY, ..base }, "speed_x_mps", Some(Reason::NotFinite)),
        (TrackingParams { start_x_m: 2000.0, ..base }, "start_x_m", None),
        (TrackingParams { start_y_m: nan, ..base }, "start_y_m", Some(Reason::NotFinite)),
        (TrackingParams { amplitude_m: f32::NEG_INFINITY, ..base }, "amplitude_m", Some(Reason::NotFinite)),
        (TrackingParams { wavelength_m: 0.0, ..base }, "wavelength_m", Some(Reason::NotPositive)),
        (TrackingParams { wavelength_m: -6.0, ..base }, "wavelength_m", Some(Reason::NotPositive)),
        (
            TrackingParams { bar_length_desired_m: 1.2, ..base },
            "bar_length_desired_m",
            Some(Reason::AtMost("bar_length_natural_m")),
        ),
        (TrackingParams { bar_length_desired_m: 0.0, ..base }, "bar_length_desired_m", Some(Reason::NotPositive)),
        (TrackingParams { bar_length_natural_m: nan, ..base }, "bar_length_natural_m", Some(Reason::NotFinite)),
        (TrackingParams { position_range_m: 0.0, ..base }, "position_range_m", Some(Reason::NotPositive)),
    ];
    for (p, key, reason) in cases {
        let e = LeaderParams::Tracking(p).validate().expect_err(key);
        assert_eq!(e.param, key, "{p:?}");
        if let Some(r) = reason {
            assert_eq!(e.reason, r, "{key}");
        }
        let mut l = Leader::new();
        let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: LeaderParams::Tracking(p) };
        assert_eq!(l.configure(&cfg).unwrap_err().param, key);
        assert_eq!(l.step(&on_reference(&base, 0.0)).status.mode, Mode::Unconfigured);
    }
    // The base case is accepted (so each refusal above is the mutated key's doing).
    assert!(LeaderParams::Tracking(base).validate().is_ok());
}
