//! Typed refusal of bad parameters. The parameter names are the scenario-file keys.

use core::fmt;

/// Why a parameter was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Reason {
    /// NaN or infinite.
    NotFinite,
    /// Must be > 0.
    NotPositive,
    /// Must be < 0 (eigenvalues of Λ, thesis (2.52)).
    NotNegative,
    /// Must be ≥ the named other parameter.
    AtLeast(&'static str),
    /// Must be ≤ the named other parameter.
    AtMost(&'static str),
    /// Must be > the named other parameter.
    Above(&'static str),
    /// Above the highest control rate this image sustains (a timer-driven board's measured limit).
    AboveImageRate {
        /// The image's maximum rate (Hz).
        max_hz: f32,
    },
    /// Outside the allowed interval [lo, hi].
    OutOfRange {
        /// Lower end of the interval.
        lo: f32,
        /// Upper end of the interval.
        hi: f32,
    },
}

/// A refused configuration: which parameter, and why.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct ConfigError {
    /// Parameter name, as spelled in the scenario file.
    pub param: &'static str,
    /// Why it was refused.
    pub reason: Reason,
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // One sentence for both sides of the wire: the image's log and a host reading a `Refusal`.
        let r = crate::protocol::refusal::Refusal::new(self, crate::protocol::status::Mode::Unconfigured, 0);
        crate::protocol::refusal::describe(f, self.param, r.rule, r.other.as_str(), r.lo, r.hi)
    }
}

impl core::error::Error for ConfigError {}

/// Checks that `v` is finite and > 0.
pub fn positive(param: &'static str, v: f32) -> Result<(), ConfigError> {
    finite(param, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(ConfigError { param, reason: Reason::NotPositive })
    }
}

/// Checks that `v` is finite.
pub fn finite(param: &'static str, v: f32) -> Result<(), ConfigError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(ConfigError { param, reason: Reason::NotFinite })
    }
}

/// Checks that `v` is finite and in [lo, hi].
pub fn in_range(param: &'static str, v: f32, lo: f32, hi: f32) -> Result<(), ConfigError> {
    finite(param, v)?;
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ConfigError { param, reason: Reason::OutOfRange { lo, hi } })
    }
}

/// The control rate every controller accepts: 1 Hz to 1 MHz.
pub fn control_rate(v: f32) -> Result<(), ConfigError> {
    in_range("control_rate_hz", v, 1.0, 1.0e6)
}
