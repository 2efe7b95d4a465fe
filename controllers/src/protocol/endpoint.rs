//! The robot side of a link: bytes in, controller step, bytes out. Firmware runs exactly this.

use crate::protocol::controller::Configure;
use crate::protocol::controller::{Controller, Reply as _};
use crate::protocol::status::{flags, Mode};
use crate::protocol::wire::{
    exact, tag, DecodeStats, Decoder, Encoder, FrameError, FromRobot, Identity, Refusal, Rejection, SeqPolicy,
    MAX_PAYLOAD, PROTOCOL_VERSION,
};
use serde::de::DeserializeOwned;
use serde::Serialize;

/// A received message, once parsed (a `Configure` is applied while parsing).
enum Inbound<S> {
    Configured(Result<(), crate::config::ConfigError>),
    Sensors(S),
    Tick,
    Hello,
}

// `feed` parses `ToRobot`'s variant tags by hand: postcard writes an enum's variant index as a
// varint before its payload, and the variants are, in order, Configure (0), Sensors (1), Tick (2),
// Hello (3). `controllers/tests/wire_tags.rs` checks that order against postcard's own encoding.

/// What the endpoint did with a completed frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Event {
    /// A `Configure` frame was applied (Ok) or refused (Err); it is answered at once.
    Configured(Result<(), crate::config::ConfigError>),
    /// A `Sensors` frame was accepted; the next control tick steps on it.
    Received,
    /// A frame was rejected: counted, and answered with [`FromRobot::Rejected`] (the next
    /// command's status word reports it too).
    Rejected(FrameError),
    /// A `Tick` frame ran one control period, answered with the command.
    Ticked(Tick),
    /// A `Hello` frame, answered with the image's [`Identity`].
    Identified,
}

/// A reply written to the caller's buffer: its length, what caused it, and what the actuator-enable
/// line must do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Reply {
    /// Bytes of the reply frame in the caller's buffer (0: nothing to send).
    pub len: usize,
    /// The frame that caused it, and what the endpoint did with it.
    pub event: Event,
    /// The actuator-enable policy: `Some(true)` only after a tick that ran the law (mode
    /// `Running`), `Some(false)` after a tick that did not or an accepted `Configure` (mode
    /// `Ready`), `None` (leave the line as it is) for everything else, a refused `Configure`
    /// included. Nothing but a tick that ran the law may raise the line.
    pub enable: Option<bool>,
}

/// What one control tick did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Tick {
    /// Stepped on a sensor frame that arrived since the last tick.
    Fresh,
    /// No new frame: stepped on the last one again (the k-th time in a row, k ≤ `hold_ticks`).
    Held(u16),
    /// No new frame for more than `hold_ticks` ticks: zero command, `LinkLost`; the controller's
    /// clock is paused until frames return.
    LinkLost,
    /// No configuration, or no sensor frame yet since it: the idle command.
    Idle,
}

/// A tick's reply: its length in the caller's buffer, and what the tick did.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct TickReply {
    /// Bytes of the reply frame in the caller's buffer (0: `out` was too small, nothing to send).
    pub len: usize,
    /// What the tick did.
    pub tick: Tick,
}

/// The missing-frame policy of one robot, shared by the [`Endpoint`] and the simulator's in-process
/// link so that both behave the same (see [`Endpoint`] for the rules).
#[derive(Clone, Copy, Debug)]
pub struct FramePolicy<S> {
    held: Option<(u32, S)>,
    fresh: bool,
    missed: u16,
    hold_ticks: u16,
    configured: bool,
}

impl<S: Copy> Default for FramePolicy<S> {
    fn default() -> Self {
        Self::new()
    }
}

impl<S: Copy> FramePolicy<S> {
    /// A policy with no configuration and no frame held: every tick is `Idle`.
    pub const fn new() -> Self {
        FramePolicy { held: None, fresh: false, missed: 0, hold_ticks: 0, configured: false }
    }

    /// A configuration was accepted: forget any held frame.
    pub fn configured(&mut self, hold_ticks: u16) {
        *self = FramePolicy { hold_ticks, configured: true, ..FramePolicy::new() };
    }

    /// A sensor frame arrived (frame `seq`).
    pub fn received(&mut self, seq: u32, s: S) {
        self.held = Some((seq, s));
        self.fresh = true;
    }

    /// Runs one control period of `ctrl`: the command, the `seq` of the frame it used, and what it did.
    pub fn tick<C: Controller<Sensors = S>>(&mut self, ctrl: &mut C) -> (u32, C::Command, Tick) {
        match self.held {
            Some((seq, s)) if self.configured => {
                if self.fresh {
                    self.fresh = false;
                    if self.missed > self.hold_ticks {
                        ctrl.resume();
                    }
                    self.missed = 0;
                    (seq, ctrl.step(&s), Tick::Fresh)
                } else if self.missed < self.hold_ticks {
                    self.missed += 1;
                    let mut c = ctrl.step(&s);
                    c.status_mut().flags |= flags::STALE;
                    (seq, c, Tick::Held(self.missed))
                } else {
                    self.missed = self.missed.saturating_add(1);
                    (seq, C::Command::idle(Mode::LinkLost, flags::LINK_LOST), Tick::LinkLost)
                }
            }
            _ => {
                let (mode, f) =
                    if self.configured { (Mode::Ready, 0) } else { (Mode::Unconfigured, flags::NOT_CONFIGURED) };
                (0, C::Command::idle(mode, f), Tick::Idle)
            }
        }
    }
}

/// The identity an image running `C` reports to `Hello`, and the one a host expects of it.
pub fn identity_of<C: Controller>() -> Identity {
    Identity {
        protocol: PROTOCOL_VERSION,
        role: C::ROLE,
        task: C::TASK,
        schema: C::SCHEMA,
        max_payload: MAX_PAYLOAD as u16,
    }
}

/// One robot's controller behind the frame codec, driven by its own control clock.
///
/// Frames arrive asynchronously through [`Endpoint::feed`]; the control loop runs on
/// [`Endpoint::tick`], once per period: on a `Tick` frame in the simulator's lockstep (a timer
/// interrupt would call it on a robot). The semantics, identical on host and firmware:
///
/// - a `Configure` frame is applied and answered at once (a command in mode `Ready`), or refused and
///   answered with [`FromRobot::Refused`] (the key and the rule; mode and configuration unchanged);
/// - a `Sensors` frame is kept for the next tick; a tick steps on it and answers with the command;
/// - a tick with no new frame steps on the last one again, for at most `hold_ticks` ticks in a row
///   (flag `STALE`); after that it answers zero with mode `LinkLost` (flag `LINK_LOST`) and pauses
///   the controller's clock, until a frame returns and the next tick steps on it;
/// - a `Hello` frame is answered at once with the image's [`Identity`];
/// - a rejected frame (COBS, CRC, decode, order, size) is counted and answered with
///   [`FromRobot::Rejected`]; the next command also carries `FRAME_ERROR` and the count in
///   `frame_errors`. A lone delimiter (an empty frame) is not a frame and is not answered.
#[derive(Debug)]
pub struct Endpoint<C: Controller> {
    ctrl: C,
    decoder: Decoder,
    encoder: Encoder,
    last: C::Command,
    policy: FramePolicy<C::Sensors>,
    frame_errors: u16,
    error_since_reply: bool,
}

/// A `Configure` frame's payload decoded and applied. Never inlined: the decoded parameters (4–6 KB
/// for the arms) then live in this function's frame, not in `feed`'s, so a tick, which goes through
/// `feed` on every frame, does not carry them on its stack.
#[inline(never)]
fn configure<C: Controller>(
    ctrl: &mut C,
    policy: &mut FramePolicy<C::Sensors>,
    rest: &[u8],
) -> Result<Inbound<C::Sensors>, FrameError>
where
    C::Params: DeserializeOwned,
{
    let cfg: Configure<C::Params> = exact(rest)?;
    let r = ctrl.configure(&cfg);
    if r.is_ok() {
        policy.configured(cfg.hold_ticks);
    }
    Ok(Inbound::Configured(r))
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
            decoder: Decoder::new(SeqPolicy::Session),
            encoder: Encoder::new(),
            last: <C::Command as crate::protocol::controller::Reply>::idle(Mode::Unconfigured, 0),
            policy: FramePolicy::new(),
            frame_errors: 0,
            error_since_reply: false,
        }
    }

    /// The controller inside.
    pub fn controller(&self) -> &C {
        &self.ctrl
    }

    /// The controller inside, to change what it is built with (a board's rate limit); its
    /// configuration goes through `Configure` frames only.
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.ctrl
    }

    /// The last command answered.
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

    /// Feeds one received byte; see [`Self::feed`].
    pub fn push(&mut self, byte: u8, out: &mut [u8]) -> Option<Reply> {
        self.feed(&[byte], out).1
    }

    /// The identity this image reports to `Hello`.
    pub fn identity(&self) -> Identity {
        identity_of::<C>()
    }

    /// Feeds received bytes up to the first frame they complete; returns how many were consumed and,
    /// if a frame completed, what happened. The answer (to a `Configure`, `Tick`, `Hello` or a
    /// rejected frame) is written into `out` (at least [`MAX_FRAME`](crate::protocol::wire::MAX_FRAME) bytes)
    /// and `len` is its length; a `Sensors` frame is not answered (`len` 0). Call again with the rest.
    pub fn feed(&mut self, bytes: &[u8], out: &mut [u8]) -> (usize, Option<Reply>) {
        // The message is parsed variant by variant, straight from the frame buffer, and a
        // `Configure` is applied right there: a `Sensors` or `Tick` frame never materialises the
        // (large) `ToRobot` enum whose size is set by the parameters.
        let (ctrl, policy) = (&mut self.ctrl, &mut self.policy);
        let (used, frame) = self.decoder.feed_with(bytes, |msg| {
            let (tag, rest): (u32, &[u8]) = postcard::take_from_bytes(msg).map_err(|_| FrameError::Decode)?;
            let tag = u8::try_from(tag).map_err(|_| FrameError::Decode)?;
            match tag {
                tag::CONFIGURE => configure(ctrl, policy, rest),
                tag::SENSORS => Ok(Inbound::Sensors(exact(rest)?)),
                tag::TICK | tag::HELLO if !rest.is_empty() => {
                    Err(FrameError::TrailingBytes { extra: rest.len().min(255) as u8 })
                }
                tag::TICK => Ok(Inbound::Tick),
                tag::HELLO => Ok(Inbound::Hello),
                _ => Err(FrameError::Decode),
            }
        });
        (used, frame.map(|f| self.accept(f, out)))
    }

    fn accept(&mut self, frame: Result<(u32, Inbound<C::Sensors>), FrameError>, out: &mut [u8]) -> Reply {
        match frame {
            Ok((seq, Inbound::Configured(Ok(())))) => {
                let cmd = C::Command::idle(Mode::Ready, 0);
                self.last = cmd;
                let len = self.answer(seq, cmd, out);
                Reply { len, event: Event::Configured(Ok(())), enable: Some(false) }
            }
            Ok((seq, Inbound::Configured(Err(e)))) => {
                // The mode and the configuration in force stay; so does a pending FRAME_ERROR.
                let refusal = Refusal::new(&e, self.last.status().mode, self.frame_errors);
                let len = self.encoder.encode(seq, &FromRobot::<C::Command>::Refused(refusal), out);
                Reply { len: len.unwrap_or(0), event: Event::Configured(Err(e)), enable: None }
            }
            Ok((seq, Inbound::Sensors(s))) => {
                self.policy.received(seq, s);
                Reply { len: 0, event: Event::Received, enable: None }
            }
            Ok((_, Inbound::Tick)) => {
                let t = self.tick(out);
                let running = self.last.status().mode == Mode::Running;
                Reply { len: t.len, event: Event::Ticked(t.tick), enable: Some(running) }
            }
            Ok((seq, Inbound::Hello)) => {
                let len = self.encoder.encode(seq, &FromRobot::<C::Command>::Identity(self.identity()), out);
                Reply { len: len.unwrap_or(0), event: Event::Identified, enable: None }
            }
            Err(e) => {
                self.frame_errors = self.frame_errors.saturating_add(1);
                self.error_since_reply = true;
                let seq = self.decoder.completed_seq();
                let last_seq = match e {
                    FrameError::OutOfOrder { last, .. } => Some(last),
                    _ => None,
                };
                let rej = Rejection { error: e.kind() as u8, seq, last_seq, frame_errors: self.frame_errors };
                let len = self.encoder.encode(seq.unwrap_or(0), &FromRobot::<C::Command>::Rejected(rej), out);
                Reply { len: len.unwrap_or(0), event: Event::Rejected(e), enable: None }
            }
        }
    }

    /// One control tick: steps on the newest sensor frame, or applies the missing-frame policy, and
    /// writes the reply into `out` (at least [`MAX_FRAME`](crate::protocol::wire::MAX_FRAME) bytes).
    pub fn tick(&mut self, out: &mut [u8]) -> TickReply {
        self.tick_flagged(out, 0)
    }

    /// [`Self::tick`], with `extra` flags ORed into the command's status word: what the board
    /// knows of the period and the endpoint cannot (a timer image's
    /// [`OVERRUN`](crate::protocol::status::flags::OVERRUN)).
    pub fn tick_flagged(&mut self, out: &mut [u8], extra: u16) -> TickReply {
        let (seq, mut cmd, tick) = self.policy.tick(&mut self.ctrl);
        cmd.status_mut().flags |= extra;
        self.last = cmd;
        TickReply { len: self.answer(seq, cmd, out), tick }
    }

    /// Encodes `cmd` with the frame-error report; returns its length (0 if `out` is too small,
    /// the safe failure: nothing is sent).
    fn answer(&mut self, seq: u32, mut cmd: C::Command, out: &mut [u8]) -> usize {
        if self.error_since_reply {
            cmd.status_mut().flags |= flags::FRAME_ERROR;
            self.error_since_reply = false;
        }
        cmd.status_mut().frame_errors = self.frame_errors;
        self.encoder.encode(seq, &FromRobot::Command(cmd), out).unwrap_or(0)
    }
}
