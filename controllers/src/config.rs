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

impl Reason {
    /// The rule's wire form: its [`rule`] code, the other key of a comparison (else empty) and the
    /// bounds it has (else 0): what a `Refusal` carries.
    pub fn wire(&self) -> (u8, &'static str, f32, f32) {
        match *self {
            Reason::NotFinite => (rule::NOT_FINITE, "", 0.0, 0.0),
            Reason::NotPositive => (rule::NOT_POSITIVE, "", 0.0, 0.0),
            Reason::NotNegative => (rule::NOT_NEGATIVE, "", 0.0, 0.0),
            Reason::AtLeast(o) => (rule::AT_LEAST, o, 0.0, 0.0),
            Reason::AtMost(o) => (rule::AT_MOST, o, 0.0, 0.0),
            Reason::Above(o) => (rule::ABOVE, o, 0.0, 0.0),
            Reason::OutOfRange { lo, hi } => (rule::OUT_OF_RANGE, "", lo, hi),
            Reason::AboveImageRate { max_hz } => (rule::ABOVE_IMAGE_RATE, "", 0.0, max_hz),
        }
    }
}

/// The rule a refused parameter broke, as a number: protocol 3's `Refusal.rule`, one per [`Reason`].
pub mod rule {
    /// NaN or infinite.
    pub const NOT_FINITE: u8 = 0;
    /// Must be > 0.
    pub const NOT_POSITIVE: u8 = 1;
    /// Must be < 0.
    pub const NOT_NEGATIVE: u8 = 2;
    /// Must be ≥ the parameter named in `other`.
    pub const AT_LEAST: u8 = 3;
    /// Must be ≤ the parameter named in `other`.
    pub const AT_MOST: u8 = 4;
    /// Must be > the parameter named in `other`.
    pub const ABOVE: u8 = 5;
    /// Must lie in [`lo`, `hi`].
    pub const OUT_OF_RANGE: u8 = 6;
    /// Above `hi`, the highest control rate this image sustains.
    pub const ABOVE_IMAGE_RATE: u8 = 7;
}

/// The sentence for a refusal, from its wire form: [`ConfigError`]'s words, on either side of the
/// wire (the image's log, and a host reading a `Refusal`).
pub fn describe(f: &mut fmt::Formatter<'_>, param: &str, rule: u8, other: &str, lo: f32, hi: f32) -> fmt::Result {
    write!(f, "`{param}` ")?;
    match rule {
        rule::NOT_FINITE => write!(f, "must be a finite number"),
        rule::NOT_POSITIVE => write!(f, "must be > 0"),
        rule::NOT_NEGATIVE => write!(f, "must be < 0 (eigenvalues must lie in the open left half-plane)"),
        rule::AT_LEAST => write!(f, "must be ≥ `{other}`"),
        rule::AT_MOST => write!(f, "must be ≤ `{other}`"),
        rule::ABOVE => write!(f, "must be > `{other}`"),
        rule::OUT_OF_RANGE => write!(f, "must lie in [{lo}, {hi}]"),
        rule::ABOVE_IMAGE_RATE => write!(f, "must be ≤ {hi} Hz, the most this image sustains"),
        r => write!(f, "was refused (rule {r}, unknown to this host)"),
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let (rule, other, lo, hi) = self.reason.wire();
        describe(f, self.param, rule, other, lo, hi)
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
