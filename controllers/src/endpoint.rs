//! The robot side of a link: bytes in, controller step, bytes out. Firmware runs exactly this.

use crate::controller::{Controller, Reply as _};
use crate::status::{flags, Mode};
use crate::wire::{DecodeStats, Decoder, Encoder, Frame, FrameError, SeqPolicy, ToRobot};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// What a controller's robot receives.
type Inbound<C> = ToRobot<<C as Controller>::Params, <C as Controller>::Sensors>;

/// What the endpoint did with a completed frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// A `Configure` frame was applied (Ok) or refused (Err).
    Configured(Result<(), crate::config::ConfigError>),
    /// A `Sensors` frame was stepped.
    Stepped,
    /// A frame was rejected.
    Rejected(FrameError),
}

/// A reply written to the caller's buffer: its length, and what caused it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reply {
    pub len: usize,
    pub event: Event,
}

/// One robot's controller behind the frame codec.
///
/// Every completed frame gets exactly one reply: the command for a `Sensors` frame, a zero command
/// with mode `Ready` (or flag `CONFIG_REJECTED`) for a `Configure` frame, and for a rejected frame the
/// last command again with `FRAME_ERROR` set and the error counted in `frame_errors`.
#[derive(Debug)]
pub struct Endpoint<C: Controller> {
    ctrl: C,
    decoder: Decoder,
    encoder: Encoder,
    last: C::Command,
    last_seq: u32,
    frame_errors: u16,
    error_since_reply: bool,
}

impl<C> Endpoint<C>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    /// An endpoint around a fresh controller.
    pub fn new(ctrl: C) -> Self {
        Endpoint {
            ctrl,
            decoder: Decoder::new(SeqPolicy::Increasing),
            encoder: Encoder::new(),
            last: <C::Command as crate::controller::Reply>::idle(Mode::Unconfigured, 0),
            last_seq: 0,
            frame_errors: 0,
            error_since_reply: false,
        }
    }

    /// The controller inside.
    pub fn controller(&self) -> &C {
        &self.ctrl
    }

    /// The last command answered (for a rejected frame: the one repeated).
    pub fn last_command(&self) -> &C::Command {
        &self.last
    }

    /// Rejected frames since boot (saturating), as reported in the status word.
    pub fn frame_errors(&self) -> u16 {
        self.frame_errors
    }

    /// The decoder's counters.
    pub fn stats(&self) -> &DecodeStats {
        self.decoder.stats()
    }

    /// Feeds one received byte; when it completes a frame, writes the reply into `out` (at least
    /// [`MAX_FRAME`](crate::wire::MAX_FRAME) bytes) and returns it.
    pub fn push(&mut self, byte: u8, out: &mut [u8]) -> Option<Reply> {
        self.feed(&[byte], out).1
    }

    /// Feeds received bytes up to the first frame they complete; returns how many were consumed and,
    /// if a frame completed, the reply written into `out` (at least [`MAX_FRAME`](crate::wire::MAX_FRAME) bytes). Call again
    /// with the rest.
    pub fn feed(&mut self, bytes: &[u8], out: &mut [u8]) -> (usize, Option<Reply>) {
        let (used, frame) = self.decoder.feed::<ToRobot<C::Params, C::Sensors>>(bytes);
        (used, frame.and_then(|f| self.answer(f, out)))
    }

    fn answer(&mut self, frame: Result<Frame<Inbound<C>>, FrameError>, out: &mut [u8]) -> Option<Reply> {
        let (seq, mut cmd, event) = match frame {
            Ok(Frame { seq, msg: ToRobot::Configure(cfg) }) => {
                let r = self.ctrl.configure(&cfg);
                let cmd = match r {
                    Ok(()) => C::Command::idle(Mode::Ready, 0),
                    Err(_) => C::Command::idle(self.last.status().mode, flags::CONFIG_REJECTED),
                };
                self.last = cmd;
                (seq, cmd, Event::Configured(r))
            }
            Ok(Frame { seq, msg: ToRobot::Sensors(s) }) => {
                let cmd = self.ctrl.step(&s);
                self.last = cmd;
                (seq, cmd, Event::Stepped)
            }
            Err(e) => {
                self.frame_errors = self.frame_errors.saturating_add(1);
                self.error_since_reply = true;
                (self.last_seq, self.last, Event::Rejected(e))
            }
        };
        if !matches!(event, Event::Rejected(_)) {
            self.last_seq = seq;
        }
        if self.error_since_reply {
            cmd.status_mut().flags |= flags::FRAME_ERROR;
        }
        if !matches!(event, Event::Rejected(_)) {
            self.error_since_reply = false;
        }
        cmd.status_mut().frame_errors = self.frame_errors;
        // A Command always fits MAX_FRAME; with a smaller buffer, answering nothing is the safe failure.
        let len = self.encoder.encode(seq, &cmd, out).ok()?;
        Some(Reply { len, event })
    }
}
