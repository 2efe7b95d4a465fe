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

/// Ticks between exact re-evaluations of e^{−l t} in [`PerformanceClock`].
pub const ANCHOR_TICKS: u32 = 256;

/// ρ(t) tick by tick, cheaply: e^{−l t} is advanced by one multiplication per tick and re-anchored
/// with an exact `expf` every [`ANCHOR_TICKS`] ticks, so rounding cannot accumulate (relative error of
/// the decaying part ≤ 256 ulp ≈ 1.5·10⁻⁵) and every target computes the same bits.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PerformanceClock {
    perf: Performance,
    dt_s: f32,
    factor: f32,
    decay: f32,
    next_tick: u32,
    phase: u32,
}

impl PerformanceClock {
    /// A clock for `perf` sampled every `dt_s` seconds.
    pub fn new(perf: Performance, dt_s: f32) -> Self {
        Self::with_phase(perf, dt_s, 0)
    }

    /// The same, re-anchoring on ticks ≡ `phase` (mod [`ANCHOR_TICKS`]); two clocks with different
    /// phases never both pay for an `expf` on the same tick.
    pub fn with_phase(perf: Performance, dt_s: f32, phase: u32) -> Self {
        PerformanceClock {
            perf,
            dt_s,
            factor: libm::expf(-perf.decay_per_s * dt_s),
            decay: 1.0,
            // No tick has been seen: the first one is always evaluated exactly.
            next_tick: u32::MAX,
            phase: phase % ANCHOR_TICKS,
        }
    }

    /// ρ at `tick`. Sequential ticks cost one multiplication; any other tick is evaluated exactly.
    pub fn at_tick(&mut self, tick: u32) -> f32 {
        if tick % ANCHOR_TICKS == self.phase || tick != self.next_tick {
            self.decay = libm::expf(-self.perf.decay_per_s * (tick as f32 * self.dt_s));
        } else {
            self.decay *= self.factor;
        }
        self.next_tick = tick.wrapping_add(1);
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
