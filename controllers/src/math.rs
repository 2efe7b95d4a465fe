//! f32 math that agrees to the bit on every target.
//!
//! Everything transcendental goes through `libm` (pure Rust, no FMA contraction), or through the
//! polynomial [`sincos`] below, which exists because `libm::sinf`/`cosf` work in double precision and
//! cost ~1,300 instructions each on a Cortex-M4F, which has only a single-precision FPU.

use core::f32::consts::{FRAC_2_PI, PI, TAU};

/// Above this magnitude the three-part Cody–Waite reduction loses accuracy; fall back to `libm`.
const SINCOS_FAST_LIMIT: f32 = 8192.0;
// π/2 split into three parts whose products with k < 2^13 are exact in f32 (Cephes' split, doubled).
const PIO2_1: f32 = 1.570_312_5;
const PIO2_2: f32 = 4.837_513e-4;
const PIO2_3: f32 = 7.549_79e-8;

/// Sine and cosine of `x` (radians) in f32, to within ~2 ulp.
///
/// Cody–Waite reduction to r ∈ [−π/4, π/4] by multiples of π/2, then minimax polynomials for sin and
/// cos on that interval (coefficients from Cephes' `sinf`/`cosf`). Non-finite input gives NaN.
#[allow(clippy::excessive_precision)]
pub fn sincos(x: f32) -> (f32, f32) {
    if !x.is_finite() {
        return (f32::NAN, f32::NAN);
    }
    if x.abs() > SINCOS_FAST_LIMIT {
        return (libm::sinf(x), libm::cosf(x));
    }
    let k = libm::rintf(x * FRAC_2_PI);
    let r = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    let z = r * r;
    let s = ((-1.951_529_6e-4 * z + 8.332_160_9e-3) * z - 1.666_665_5e-1) * z * r + r;
    let c = ((2.443_315_7e-5 * z - 1.388_731_6e-3) * z + 4.166_664_6e-2) * z * z - 0.5 * z + 1.0;
    // k is an exact integer with |k| ≤ 5216 here, so the cast is exact.
    match (k as i32) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f32) -> f32 {
    if !a.is_finite() {
        return f32::NAN;
    }
    if a > -PI && a <= PI {
        return a;
    }
    let w = a - TAU * libm::rintf(a / TAU);
    if w <= -PI {
        w + TAU
    } else if w > PI {
        w - TAU
    } else {
        w
    }
}
