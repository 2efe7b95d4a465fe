//! The frame codec shared by firmware and host: postcard payload, CRC-32, COBS framing.
//!
//! On the wire a frame is `COBS(postcard(Frame { seq, msg }) ‖ crc32_le) 0x00`. The CRC
//! (CRC-32/ISO-HDLC) covers the postcard bytes. The decoder takes one byte at a time into a fixed
//! buffer, so it needs no allocation, resynchronises at the next `0x00` after garbage, and returns a
//! typed [`FrameError`] for each way a frame can be wrong.
//!
//! `docs/protocol.md` is the public description of every byte, with the session rules; the test
//! vectors in `docs/protocol-vectors.txt` are checked against this code.

use crate::protocol::controller::Configure;
use core::fmt;
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

pub use super::identity::{fnv1a32, schema, Identity, Role, Task};

/// Largest payload (postcard bytes + 4 CRC bytes) of any frame: sized for the largest `Configure`,
/// B3's leader: a 9-joint DH table with its impedance, posture, 8 waypoints, 4 obstacles and the
/// mass adaptation, at most 984 bytes (`docs/protocol.md`; a test in `tests/tests/protocol_framing.rs` checks it fits).
pub const MAX_PAYLOAD: usize = 1024;
/// Largest encoded frame, COBS overhead and the `0x00` delimiter included.
pub const MAX_FRAME: usize = corncobs::max_encoded_len(MAX_PAYLOAD);
/// CRC-32/ISO-HDLC. The MCU uses the 1 KiB byte-wise table; hosts use slice-by-16 (16 KiB), which
/// measured 25% faster per tick on the `bytes` link. Both compute the same checksum.
#[cfg(target_os = "none")]
const CRC: crc::Crc<u32, crc::Table<1>> = crc::Crc::<u32, crc::Table<1>>::new(&crc::CRC_32_ISO_HDLC);
#[cfg(not(target_os = "none"))]
const CRC: crc::Crc<u32, crc::Table<16>> = crc::Crc::<u32, crc::Table<16>>::new(&crc::CRC_32_ISO_HDLC);
const CRC_LEN: usize = 4;

/// The protocol version an image reports in its [`Identity`]. Version 2 added `Hello`/`Identity`,
/// the `Rejected` reply, the tagged reply enum and serial-number sequence arithmetic; version 3
/// answers a refused `Configure` with [`FromRobot::Refused`] (the key and the rule) instead of a
/// command flagged `CONFIG_REJECTED`, and adds the `OVERRUN` flag.
pub const PROTOCOL_VERSION: u16 = 3;

/// One frame: a sequence number and a message.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Frame<M> {
    /// Sequence number (compared in serial-number arithmetic, wraps).
    pub seq: u32,
    /// The message.
    pub msg: M,
}

/// What the simulator sends a robot: its configuration once, then per tick a sensor frame and a
/// `Tick`.
///
/// `Tick` stands for the robot's own control timer in the simulator's lockstep: it carries no data,
/// and the robot runs one control period on it (see the `Endpoint`, `endpoint.rs`). The simulator
/// sends it after a lone delimiter, so that a damaged sensor frame before it cannot swallow it, and
/// never damages it: it is the clock, not traffic on the wire.
///
/// `Hello` asks the image what it is: it is answered at once with [`FromRobot::Identity`], whatever
/// the image's role, so a host can check that it speaks to the right one before it configures it.
/// `Hello` and `Configure` start a session: they are accepted whatever their sequence number, and
/// the frames after them must follow it (see [`SeqPolicy::Session`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum ToRobot<P, S> {
    /// Tag 0: the off-line configuration.
    Configure(Configure<P>),
    /// Tag 1: one sensor frame.
    Sensors(S),
    /// Tag 2: run one control period (the lockstep clock).
    Tick,
    /// Tag 3: ask the image's identity.
    Hello,
}

/// The variant tags of [`ToRobot`], as postcard writes them (a one-byte varint).
pub mod tag {
    /// [`super::ToRobot::Configure`].
    pub const CONFIGURE: u8 = 0;
    /// [`super::ToRobot::Sensors`].
    pub const SENSORS: u8 = 1;
    /// [`super::ToRobot::Tick`].
    pub const TICK: u8 = 2;
    /// [`super::ToRobot::Hello`].
    pub const HELLO: u8 = 3;
}

/// Why a frame was rejected: the answer to a frame that could not be used.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub struct Rejection {
    /// [`FrameError::kind`] of the error.
    pub error: u8,
    /// The rejected frame's sequence number, when its CRC checked (errors `Decode`, `TrailingBytes`,
    /// `OutOfOrder`); `None` when it could not be read.
    pub seq: Option<u32>,
    /// For `OutOfOrder`: the last sequence number the robot accepted.
    pub last_seq: Option<u32>,
    /// Rejected frames since boot (saturating), as in the status word.
    pub frame_errors: u16,
}

pub use super::refusal::Refusal;

/// Robot → host: a command, an identity, a rejection, or a refused configuration.
///
/// The frame's `seq` says which frame a reply answers: for a `Command`, the sensor frame the tick
/// stepped on (0 before the first; an earlier one while a frame is held), for an `Identity` the
/// `Hello`, for a `Configure`'s answer (`Command` or `Refused`) the `Configure`, for a `Rejected` the
/// rejected frame when its sequence number could be read (else 0).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FromRobot<C> {
    /// Tag 0: the answer to an accepted `Configure` (mode `Ready`) or a `Tick`.
    Command(C),
    /// Tag 1: the answer to a `Hello`.
    Identity(Identity),
    /// Tag 2: the answer to a frame that was rejected.
    Rejected(Rejection),
    /// Tag 3: the answer to a `Configure` that decoded but was refused: which key, which rule.
    Refused(Refusal),
}

/// Deserializes exactly `bytes`: a message followed by anything is refused with `TrailingBytes`.
pub(crate) fn exact<T: DeserializeOwned>(bytes: &[u8]) -> Result<T, FrameError> {
    let (v, rest): (T, &[u8]) = postcard::take_from_bytes(bytes).map_err(|_| FrameError::Decode)?;
    if rest.is_empty() {
        Ok(v)
    } else {
        Err(FrameError::TrailingBytes { extra: rest.len().min(255) as u8 })
    }
}

/// Every way an incoming frame can be wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum FrameError {
    /// More than [`MAX_FRAME`] bytes arrived without a delimiter; they were dropped.
    Oversized,
    /// The bytes between delimiters are not valid COBS.
    Cobs,
    /// The decoded frame is shorter than a CRC: a truncated frame.
    TooShort {
        /// Decoded length (bytes).
        len: u8,
    },
    /// The CRC does not match the payload.
    Crc {
        /// The CRC the frame carries.
        expected: u32,
        /// The CRC computed over the received payload.
        found: u32,
    },
    /// The CRC matched but postcard could not decode the message (unknown variant, bad varint, …).
    Decode,
    /// The message decoded with bytes left over.
    TrailingBytes {
        /// Bytes left over (at most 255: saturating).
        extra: u8,
    },
    /// The sequence number does not follow the last accepted one (serial-number arithmetic: it is
    /// equal to it, or up to 2³¹ behind it).
    OutOfOrder {
        /// The last accepted sequence number.
        last: u32,
        /// This frame's sequence number.
        got: u32,
    },
}

impl FrameError {
    /// A small integer per kind, for counters: 0..[`FrameError::KINDS`].
    pub fn kind(&self) -> usize {
        match self {
            FrameError::Oversized => 0,
            FrameError::Cobs => 1,
            FrameError::TooShort { .. } => 2,
            FrameError::Crc { .. } => 3,
            FrameError::Decode => 4,
            FrameError::TrailingBytes { .. } => 5,
            FrameError::OutOfOrder { .. } => 6,
        }
    }
    /// How many kinds there are.
    pub const KINDS: usize = 7;

    /// The name of error kind `kind` (as in a [`Rejection`]), `"unknown"` past the last.
    pub const fn kind_name(kind: u8) -> &'static str {
        match kind {
            0 => "oversized",
            1 => "COBS",
            2 => "too short",
            3 => "CRC",
            4 => "decode",
            5 => "trailing bytes",
            6 => "out of order",
            _ => "unknown",
        }
    }
}

impl Role {
    /// `"leader"` or `"follower"`.
    pub const fn name(self) -> &'static str {
        match self {
            Role::Leader => "leader",
            Role::Follower => "follower",
        }
    }
}

impl Task {
    /// A short name: `"mobile"` (Scenario A), `"coordinate"` (B1/B4/B5), `"planar"` (B2), `"spatial"` (B3).
    pub const fn name(self) -> &'static str {
        match self {
            Task::Mobile => "mobile",
            Task::Coordinate => "coordinate",
            Task::Planar => "planar",
            Task::Spatial => "spatial",
        }
    }
}

impl fmt::Display for Identity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} {} (protocol {}, schema {:#010x}, max payload {} B)",
            self.task.name(),
            self.role.name(),
            self.protocol,
            self.schema,
            self.max_payload
        )
    }
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            FrameError::Oversized => write!(f, "frame longer than {MAX_FRAME} bytes, dropped"),
            FrameError::Cobs => write!(f, "invalid COBS encoding"),
            FrameError::TooShort { len } => write!(f, "truncated frame ({len} bytes, shorter than its CRC)"),
            FrameError::Crc { expected, found } => {
                write!(f, "CRC mismatch (frame says {expected:#010x}, payload gives {found:#010x})")
            }
            FrameError::Decode => write!(f, "payload does not decode as the expected message"),
            FrameError::TrailingBytes { extra } => write!(f, "{extra} bytes after the message"),
            FrameError::OutOfOrder { last, got } => {
                write!(f, "sequence number {got} does not follow {last}")
            }
        }
    }
}

impl core::error::Error for FrameError {}

/// Why a frame could not be encoded.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum EncodeError {
    /// The message is larger than [`MAX_PAYLOAD`] or the output buffer is too small.
    TooLarge,
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            EncodeError::TooLarge => {
                write!(f, "message larger than {MAX_PAYLOAD} bytes, or the output buffer is too small")
            }
        }
    }
}

impl core::error::Error for EncodeError {}

/// Encodes `Frame { seq, msg }` into `out`, delimiter included; returns the byte count.
///
/// Clears a [`MAX_PAYLOAD`] scratch buffer per call; a loop that encodes every tick keeps an
/// [`Encoder`] instead.
pub fn encode<M: Serialize>(seq: u32, msg: &M, out: &mut [u8]) -> Result<usize, EncodeError> {
    Encoder::new().encode(seq, msg, out)
}

/// A frame encoder that owns its scratch buffer, so that encoding a small frame costs what the
/// frame does and not a clear of [`MAX_PAYLOAD`] bytes.
#[derive(Clone, Debug)]
pub struct Encoder {
    scratch: [u8; MAX_PAYLOAD],
}

impl Default for Encoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Encoder {
    /// An encoder with a zeroed scratch buffer.
    pub const fn new() -> Self {
        Encoder { scratch: [0; MAX_PAYLOAD] }
    }

    /// Encodes `Frame { seq, msg }` into `out`, delimiter included; returns the byte count.
    pub fn encode<M: Serialize>(&mut self, seq: u32, msg: &M, out: &mut [u8]) -> Result<usize, EncodeError> {
        let payload = &mut self.scratch;
        let body_len = postcard::to_slice(&Frame { seq, msg }, &mut payload[..MAX_PAYLOAD - CRC_LEN])
            .map_err(|_| EncodeError::TooLarge)?
            .len();
        let crc = CRC.checksum(payload.get(..body_len).ok_or(EncodeError::TooLarge)?);
        let total = body_len + CRC_LEN;
        payload.get_mut(body_len..total).ok_or(EncodeError::TooLarge)?.copy_from_slice(&crc.to_le_bytes());
        let src = payload.get(..total).ok_or(EncodeError::TooLarge)?;
        // corncobs panics on a short output buffer: check its worst case first. It writes the delimiter.
        if out.len() < corncobs::max_encoded_len(total) {
            return Err(EncodeError::TooLarge);
        }
        Ok(corncobs::encode_buf(src, out))
    }
}

/// What [`Decoder::feed_with`] yields for a completed frame: its `seq` and parsed message, or why
/// it was rejected.
pub type Parsed<T> = Result<(u32, T), FrameError>;

/// Whether the decoder checks sequence numbers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeqPolicy {
    /// Robot side, for [`ToRobot`] frames: the first frame after boot, and every `Configure` or
    /// `Hello` frame, is accepted whatever its `seq` and starts the sequence there; every other frame
    /// must follow the last accepted one in serial-number arithmetic (RFC 1982): `seq − last`,
    /// wrapping, in 1..2³¹. So `0xFFFF_FFFF` is followed by `0`, and a host that restarts from 0
    /// begins with a `Hello` or `Configure`.
    Session,
    /// Host side: replies echo the frame they answer; the link checks them.
    Any,
}

/// Whether `seq` follows `last` in serial-number arithmetic (RFC 1982, 32 bits): it is 1 to 2³¹ − 1
/// ahead, wrapping.
pub const fn follows(seq: u32, last: u32) -> bool {
    let d = seq.wrapping_sub(last);
    d != 0 && d < 0x8000_0000
}

/// Counters of what a decoder has seen.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DecodeStats {
    /// Frames accepted.
    pub frames: u32,
    /// Frames rejected, by [`FrameError::kind`].
    pub errors: [u32; FrameError::KINDS],
    /// Sequence numbers skipped between accepted frames (frames lost upstream).
    pub seq_gaps: u32,
    /// Empty frames (two delimiters in a row), which senders may use to resynchronise.
    pub empty: u32,
}

impl DecodeStats {
    /// All rejected frames.
    pub fn total_errors(&self) -> u32 {
        self.errors.iter().fold(0u32, |a, &b| a.saturating_add(b))
    }
}

/// An allocation-free streaming frame decoder.
#[derive(Clone, Debug)]
pub struct Decoder {
    buf: heapless::Vec<u8, MAX_FRAME>,
    overflow: bool,
    policy: SeqPolicy,
    last_seq: Option<u32>,
    /// The `seq` of the frame being decoded, once its CRC checked (for the rejection's answer).
    last_body_seq: Option<u32>,
    stats: DecodeStats,
}

impl Decoder {
    /// A decoder with the given sequence policy.
    pub const fn new(policy: SeqPolicy) -> Self {
        Decoder {
            buf: heapless::Vec::new(),
            overflow: false,
            policy,
            last_seq: None,
            last_body_seq: None,
            stats: DecodeStats { frames: 0, errors: [0; FrameError::KINDS], seq_gaps: 0, empty: 0 },
        }
    }

    /// What the decoder has seen so far.
    pub fn stats(&self) -> &DecodeStats {
        &self.stats
    }

    /// The last accepted sequence number, if any.
    pub fn last_seq(&self) -> Option<u32> {
        self.last_seq
    }

    /// Feeds one byte. Returns `Some` when a delimiter closes a non-empty frame.
    pub fn push<M: DeserializeOwned>(&mut self, byte: u8) -> Option<Result<Frame<M>, FrameError>> {
        self.feed(&[byte]).1
    }

    /// Feeds bytes up to and including the first delimiter. Returns how many bytes were consumed and,
    /// if a delimiter closed a non-empty frame, the frame or why it was rejected. Call again with the
    /// rest of the slice to continue.
    pub fn feed<M: DeserializeOwned>(&mut self, bytes: &[u8]) -> (usize, Option<Result<Frame<M>, FrameError>>) {
        let (used, r) = self.feed_with(bytes, exact::<M>);
        (used, r.map(|r| r.map(|(seq, msg)| Frame { seq, msg })))
    }

    /// [`Self::feed`], with the message (the frame's body after its `seq`, CRC already checked) handed
    /// to `parse` rather than deserialized into a value here. The sequence policy is checked before
    /// `parse` runs and recorded only if it succeeds; the counters are kept as for `feed`. A caller
    /// whose message type is large uses this to act on it without moving it around.
    pub fn feed_with<T>(
        &mut self,
        bytes: &[u8],
        parse: impl FnOnce(&[u8]) -> Result<T, FrameError>,
    ) -> (usize, Option<Parsed<T>>) {
        let Some(end) = bytes.iter().position(|&b| b == 0) else {
            self.append(bytes);
            return (bytes.len(), None);
        };
        self.append(bytes.get(..end).unwrap_or(&[]));
        self.last_body_seq = None;
        let result = if self.overflow {
            Some(Err(FrameError::Oversized))
        } else if self.buf.is_empty() {
            self.stats.empty = self.stats.empty.saturating_add(1);
            None
        } else {
            Some(self.decode_buffer(parse))
        };
        self.buf.clear();
        self.overflow = false;
        match &result {
            Some(Ok(_)) => self.stats.frames = self.stats.frames.saturating_add(1),
            Some(Err(e)) => {
                if let Some(c) = self.stats.errors.get_mut(e.kind()) {
                    *c = c.saturating_add(1);
                }
            }
            None => {}
        }
        (end + 1, result)
    }

    /// The sequence number of the frame the last `feed` completed, if its CRC checked (also for a
    /// frame rejected after that: `Decode`, `TrailingBytes`, `OutOfOrder`).
    pub fn completed_seq(&self) -> Option<u32> {
        self.last_body_seq
    }

    fn append(&mut self, bytes: &[u8]) {
        if !self.overflow && self.buf.extend_from_slice(bytes).is_err() {
            self.overflow = true;
        }
    }

    fn decode_buffer<T>(&mut self, parse: impl FnOnce(&[u8]) -> Result<T, FrameError>) -> Result<(u32, T), FrameError> {
        let len = corncobs::decode_in_place(&mut self.buf).map_err(|_| FrameError::Cobs)?;
        let data = self.buf.get(..len).ok_or(FrameError::Cobs)?;
        if len <= CRC_LEN {
            return Err(FrameError::TooShort { len: len as u8 });
        }
        let (body, crc_bytes) = data.split_at(len - CRC_LEN);
        let mut c = [0u8; CRC_LEN];
        c.copy_from_slice(crc_bytes);
        let expected = u32::from_le_bytes(c);
        let found = CRC.checksum(body);
        if expected != found {
            return Err(FrameError::Crc { expected, found });
        }
        // `Frame { seq, msg }` is postcard's varint seq followed by the message.
        let (seq, msg): (u32, &[u8]) = postcard::take_from_bytes(body).map_err(|_| FrameError::Decode)?;
        self.last_body_seq = Some(seq);
        // `ToRobot`'s tag is the first byte of the message (a one-byte varint for tags < 128).
        let starts_session = matches!(msg.first(), Some(&tag::CONFIGURE) | Some(&tag::HELLO));
        let checked = self.policy == SeqPolicy::Session && !starts_session;
        if checked {
            if let Some(last) = self.last_seq {
                if !follows(seq, last) {
                    return Err(FrameError::OutOfOrder { last, got: seq });
                }
            }
        }
        let value = parse(msg)?;
        if self.policy == SeqPolicy::Session {
            if let (true, Some(last)) = (checked, self.last_seq) {
                self.stats.seq_gaps = self.stats.seq_gaps.saturating_add(seq.wrapping_sub(last) - 1);
            }
            self.last_seq = Some(seq);
        }
        Ok((seq, value))
    }
}
