//! Unit checks of `tacit_controllers::ppc`.

use tacit_controllers::ppc::*;
#[test]
fn transform_matches_reference_and_is_odd() {
    let mut x = -0.999f32;
    while x < 0.999 {
        let t = transform(x);
        let reference = libm::log((1.0 + x as f64) / (1.0 - x as f64));
        assert!((t.value as f64 - reference).abs() <= 1e-6 * (1.0 + reference.abs()), "{x}");
        assert_eq!(transform(-x).value, -t.value);
        assert!(!t.exited && !t.saturated);
        x += 0.000_7;
    }
}

#[test]
fn guard_saturates_and_flags() {
    for x in [1.0f32, -1.0, 1.5, -7.0, f32::INFINITY, f32::NEG_INFINITY] {
        let t = transform(x);
        assert!(t.exited && t.saturated, "{x}");
        assert_eq!(t.value.abs(), transform(XI_LIMIT).value);
    }
    assert!((transform(XI_LIMIT).value - TRANSFORM_LIMIT).abs() < 1e-5);
    let n = transform(f32::NAN);
    assert!(n.exited && n.value == 0.0);
}

#[test]
fn performance_clock_tracks_the_exact_function() {
    let p = Performance { initial: 50.0, steady: 0.1, decay_per_s: 2.0 };
    let dt = 1.0 / 20_000.0;
    for phase in [0, 1, 128, 255] {
        let mut c = PerformanceClock::with_phase(p, dt, phase);
        let mut worst = 0.0f64;
        for k in 0..400_000u32 {
            let exact = 49.9 * libm::exp(-2.0 * k as f64 * dt as f64) + 0.1;
            worst = worst.max((c.at_tick(k) as f64 - exact).abs() / exact);
        }
        assert!(worst < 3e-5, "phase {phase}: worst relative error {worst}");
        assert_eq!(PerformanceClock::with_phase(p, dt, phase).at_tick(0), 50.0);
    }
    let mut c = PerformanceClock::new(p, dt);
    // Out-of-sequence ticks are evaluated exactly.
    assert_eq!(c.at_tick(7), p.at(7.0 * dt));
}

#[test]
fn performance_function_shape() {
    let p = Performance { initial: 50.0, steady: 0.1, decay_per_s: 0.5 };
    assert_eq!(p.at(0.0), 50.0);
    assert!((p.at(2.0) - (49.9 * libm::expf(-1.0) + 0.1)).abs() < 1e-5);
    assert!((p.at(1000.0) - 0.1).abs() < 1e-7);
    assert!(p.validate(["a", "b", "c"]).is_ok());
    let bad = Performance { initial: 0.05, ..p };
    assert_eq!(bad.validate(["a", "b", "c"]).unwrap_err().param, "a");
}
