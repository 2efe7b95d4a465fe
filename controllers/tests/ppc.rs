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
    // Swept over decay rates and control rates, for 40 s of ticks (800 000 at 20 kHz): the error bound
    // of the doc comment, (ρ₀ − ρ_∞)·6·10⁻⁸·(256 + 1/(128·l·dt)), must hold at every tick.
    for decay_per_s in [0.05f32, 0.5, 2.0, 20.0, 200.0] {
        for rate_hz in [100.0f32, 500.0, 1000.0, 5000.0, 20_000.0] {
            let p = Performance { initial: 50.0, steady: 0.1, decay_per_s };
            let dt = 1.0 / rate_hz;
            let bound = 49.9 * 6e-8 * (256.0 + 1.0 / (128.0 * decay_per_s as f64 * dt as f64));
            let mut c = PerformanceClock::new(p, dt);
            let mut worst = 0.0f64;
            for k in 0..(40.0 * rate_hz) as u32 {
                let exact = 49.9 * libm::exp(-(decay_per_s as f64) * k as f64 * dt as f64) + 0.1;
                worst = worst.max((c.advance() as f64 - exact).abs());
            }
            // f32 rounding of ρ itself is part of any f32 evaluation: allow 2 ulp of ρ₀ on top.
            let allowed = bound + 2.0 * 50.0 * f32::EPSILON as f64;
            assert!(worst <= allowed, "l = {decay_per_s}, {rate_hz} Hz: worst error {worst:e} > {allowed:e}");
        }
    }
    // The first tick is ρ₀ exactly, and at the j-th anchor tick (every 256th) the error has not
    // accumulated across the interval: at most about 2j + 2 ulp of the decaying part.
    let p = Performance { initial: 50.0, steady: 0.1, decay_per_s: 2.0 };
    let dt = 1.0 / 20_000.0;
    let mut c = PerformanceClock::new(p, dt);
    assert_eq!(c.advance(), 50.0);
    for k in 1..=(256 * 64u32) {
        let rho = c.advance();
        if k % ANCHOR_TICKS == 0 {
            let j = (k / ANCHOR_TICKS) as f32;
            let exact = p.at(k as f32 * dt);
            let allowed = (2.0 * j + 2.0) * 49.9 * f32::EPSILON + 2.0 * 50.0 * f32::EPSILON;
            assert!((rho - exact).abs() <= allowed, "anchor tick {k}: {rho} vs {exact}");
        }
    }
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
