//! Unit checks of `tacit_controllers::math`.

use core::f32::consts::PI;
use tacit_controllers::math::*;
#[test]
fn sincos_matches_f64_reference() {
    let mut worst = 0.0f64;
    let mut x = -200.0f32;
    while x < 200.0 {
        let (s, c) = sincos(x);
        let xs = x as f64;
        worst = worst.max((s as f64 - libm::sin(xs)).abs());
        worst = worst.max((c as f64 - libm::cos(xs)).abs());
        x += 0.001_37;
    }
    assert!(worst < 3.0e-7, "worst abs error {worst}");
}

#[test]
fn sincos_large_and_bad_inputs() {
    let (s, c) = sincos(1.0e6);
    assert!((s as f64 - libm::sin(1.0e6)).abs() < 1e-6);
    assert!((c as f64 - libm::cos(1.0e6)).abs() < 1e-6);
    assert!(sincos(f32::NAN).0.is_nan());
    assert!(sincos(f32::INFINITY).1.is_nan());
}

#[test]
fn wrap_angle_range() {
    for a in [-10.0f32, -PI, PI, 3.5, 100.0, -0.1, 7.0 * PI] {
        let w = wrap_angle(a);
        assert!(w > -PI && w <= PI, "{a} -> {w}");
        let (s1, c1) = sincos(a);
        let (s2, c2) = sincos(w);
        assert!((s1 - s2).abs() < 1e-4 && (c1 - c2).abs() < 1e-4);
    }
}
