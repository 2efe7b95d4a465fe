//! Prescribed performance: performance functions, normalised errors and the funnel transform.

use crate::config::{self, ConfigError, Reason};
use serde::{Deserialize, Serialize};

/// Largest |ξ| fed to the transform. Past it the input is clipped and flagged.
///
/// 1 − 2⁻²⁰ is exactly representable in f32 and keeps 1 − |ξ| ≥ 2⁻²⁰, so the transform stays finite.
pub const XI_LIMIT: f32 = 1.0 - 1.0 / 1_048_576.0;

/// The transform's value at [`XI_LIMIT`]: ln((2 − 2⁻²⁰)/2⁻²⁰) = ln(2²¹ − 1) ≈ 14.556. Commands never
/// exceed gain × this.
pub const TRANSFORM_LIMIT: f32 = 14.556_087;

/// ρ(t) = (ρ₀ − ρ_∞)·e^{−l t} + ρ_∞, thesis §2.2.3 (performance function of (2.19), (2.22)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Performance {
    /// ρ₀: initial width.
    pub initial: f32,
    /// ρ_∞: steady-state width.
    pub steady: f32,
    /// l: decay rate (1/s).
    pub decay_per_s: f32,
}

impl Performance {
    /// Refuses ρ_∞ ≤ 0, ρ₀ < ρ_∞, l ≤ 0 or any non-finite value. `names` are (ρ₀, ρ_∞, l) keys.
    pub fn validate(&self, names: [&'static str; 3]) -> Result<(), ConfigError> {
        let [n0, ninf, nl] = names;
        config::positive(n0, self.initial)?;
        config::positive(ninf, self.steady)?;
        config::positive(nl, self.decay_per_s)?;
        if self.initial < self.steady {
            return Err(ConfigError { param: n0, reason: Reason::AtLeast(ninf) });
        }
        Ok(())
    }

    /// ρ at time `t_s` (seconds).
    pub fn at(&self, t_s: f32) -> f32 {
        (self.initial - self.steady) * libm::expf(-self.decay_per_s * t_s) + self.steady
    }
}

/// Ticks between re-anchorings of e^{−l t} in [`PerformanceClock`].
pub const ANCHOR_TICKS: u32 = 256;

/// ρ(t) tick by tick, with no `expf` after construction: e^{−l t} is advanced by one multiplication
/// per tick, and every [`ANCHOR_TICKS`] ticks it is reset to an anchor that advances by
/// e^{−l·256·dt}, so the per-tick rounding never accumulates past one anchor interval.
///
/// After j anchors the decaying part is off by at most about (256 + 2j) ulp, relative; since it decays as
/// e^{−l t} while j grows as t, the absolute error stays below (ρ₀ − ρ_∞)·6·10⁻⁸·(256 + 1/(128·l·dt)).
/// Every target computes the same bits. Use [`Performance::at`] for ρ at an arbitrary time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PerformanceClock {
    perf: Performance,
    factor: f32,
    anchor_factor: f32,
    /// e^{−l t} at the next anchor tick.
    anchor: f32,
    decay: f32,
    /// Ticks left before the next anchor tick.
    countdown: u32,
}

impl PerformanceClock {
    /// A clock for `perf` sampled every `dt_s` seconds; its first [`advance`](Self::advance) gives ρ(0).
    pub fn new(perf: Performance, dt_s: f32) -> Self {
        PerformanceClock {
            perf,
            factor: libm::expf(-perf.decay_per_s * dt_s),
            anchor_factor: libm::expf(-perf.decay_per_s * (ANCHOR_TICKS as f32 * dt_s)),
            // Tick 0 is the first anchor tick, and e⁰ = 1 exactly.
            anchor: 1.0,
            decay: 1.0,
            countdown: 0,
        }
    }

    /// ρ at the next tick: ρ(0) on the first call, then ρ(dt), ρ(2·dt), … One multiplication each.
    #[inline]
    pub fn advance(&mut self) -> f32 {
        if self.countdown == 0 {
            self.decay = self.anchor;
            self.anchor *= self.anchor_factor;
            self.countdown = ANCHOR_TICKS - 1;
        } else {
            self.decay *= self.factor;
            self.countdown -= 1;
        }
        (self.perf.initial - self.perf.steady) * self.decay + self.perf.steady
    }
}

/// The funnel transform of one normalised error, with what the guard did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transformed {
    /// ln((1+ξ)/(1−ξ)), or its saturated value.
    pub value: f32,
    /// |ξ| ≥ 1 (or ξ is NaN): the error is outside its funnel.
    pub exited: bool,
    /// The input was clipped to ±[`XI_LIMIT`].
    pub saturated: bool,
}

/// ln((1+ξ)/(1−ξ)) = 2·atanh ξ, the transform of (2.25)–(2.26), guarded.
///
/// Computed as sign(ξ)·log1p(2|ξ|/(1−|ξ|)): for |ξ| ≥ ½ the subtraction 1 − |ξ| is exact, and log1p keeps
/// full precision for small ξ. Odd symmetry avoids log1p(−1 + δ) for ξ → −1.
///
/// Guard: |ξ| > [`XI_LIMIT`] is clipped to ±XI_LIMIT (value ±[`TRANSFORM_LIMIT`]) and flagged
/// `saturated`; |ξ| ≥ 1 is also flagged `exited`. NaN gives 0, flagged both. Never NaN, never ∞.
#[inline(always)]
pub fn transform(xi: f32) -> Transformed {
    if xi.is_nan() {
        return Transformed { value: 0.0, exited: true, saturated: true };
    }
    let a = xi.abs();
    let exited = a >= 1.0;
    let saturated = a > XI_LIMIT;
    let a = if saturated { XI_LIMIT } else { a };
    // (On the M4F this measured ~20 instructions cheaper per call than logf of the ratio.)
    let v = libm::log1pf(2.0 * a / (1.0 - a));
    Transformed { value: if xi < 0.0 { -v } else { v }, exited, saturated }
}
