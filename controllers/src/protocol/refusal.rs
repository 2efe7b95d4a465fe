//! Why a `Configure` was refused, as it goes on the wire (protocol 3): the refused key, the rule it
//! broke and the rule's bounds, so that a host can report it without the image's log.

use crate::config::ConfigError;
use crate::protocol::status::Mode;
use core::fmt;
use serde::de::{self, Deserializer, Visitor};
use serde::{Deserialize, Serialize, Serializer};

/// Longest parameter key a [`Refusal`] carries (the longest key of any controller is 32 bytes).
pub const KEY_LEN: usize = 40;

/// A parameter key as spelled in the scenario file and the schema (`rho_f0_n`,
/// `impedance.target_inertia_ratio`): UTF-8, at most [`KEY_LEN`] bytes. On the wire a postcard
/// string: a varint length, then the bytes. A longer key is cut at a character boundary (none is).
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Key {
    bytes: [u8; KEY_LEN],
    len: u8,
}

impl Key {
    /// `s`, cut to [`KEY_LEN`] bytes at a character boundary.
    pub fn new(s: &str) -> Self {
        let mut end = s.len().min(KEY_LEN);
        while !s.is_char_boundary(end) {
            end -= 1;
        }
        let mut bytes = [0u8; KEY_LEN];
        if let (Some(dst), Some(src)) = (bytes.get_mut(..end), s.as_bytes().get(..end)) {
            dst.copy_from_slice(src);
        }
        Key { bytes, len: end as u8 }
    }

    /// The key.
    pub fn as_str(&self) -> &str {
        let b = self.bytes.get(..self.len as usize).unwrap_or(&[]);
        core::str::from_utf8(b).unwrap_or("")
    }
}

impl fmt::Debug for Key {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fmt::Debug::fmt(self.as_str(), f)
    }
}

#[cfg(feature = "defmt")]
impl defmt::Format for Key {
    fn format(&self, f: defmt::Formatter) {
        defmt::write!(f, "{=str}", self.as_str())
    }
}

impl Serialize for Key {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(self.as_str())
    }
}

impl<'de> Deserialize<'de> for Key {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct KeyVisitor;
        impl Visitor<'_> for KeyVisitor {
            type Value = Key;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                write!(f, "a parameter key of at most {KEY_LEN} bytes")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> Result<Key, E> {
                if v.len() > KEY_LEN {
                    return Err(E::invalid_length(v.len(), &self));
                }
                Ok(Key::new(v))
            }
        }
        d.deserialize_str(KeyVisitor)
    }
}

pub use crate::config::rule;

/// The answer to a refused `Configure` (tag 3 of `FromRobot`): the image keeps its mode and the
/// configuration in force, if any.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Refusal {
    /// The refused key.
    pub param: Key,
    /// The rule it broke ([`rule`]).
    pub rule: u8,
    /// The other key of a comparison (`AT_LEAST`, `AT_MOST`, `ABOVE`); empty otherwise.
    pub other: Key,
    /// The interval of `OUT_OF_RANGE` (`lo`, `hi`), the maximum rate of `ABOVE_IMAGE_RATE` (`hi`);
    /// 0 otherwise.
    pub lo: f32,
    /// See `lo`.
    pub hi: f32,
    /// The image's mode, which the refusal left as it was.
    pub mode: Mode,
    /// Rejected frames since boot (saturating), as in the status word.
    pub frame_errors: u16,
}

impl Refusal {
    /// The wire form of `e`, sent by an image in `mode` with `frame_errors` rejected frames.
    pub fn new(e: &ConfigError, mode: Mode, frame_errors: u16) -> Self {
        let (rule, other, lo, hi) = e.reason.wire();
        Refusal { param: Key::new(e.param), rule, other: Key::new(other), lo, hi, mode, frame_errors }
    }

    /// The refused key.
    pub fn param(&self) -> &str {
        self.param.as_str()
    }
}

impl fmt::Display for Refusal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        crate::config::describe(f, self.param(), self.rule, self.other.as_str(), self.lo, self.hi)
    }
}
