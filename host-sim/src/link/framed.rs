//! `Framed`: the host side of the wire over any byte stream (`Hello`, `Configure`, and per tick a
//! sensor frame and its `Tick` in one write; each reply decoded and its sequence number checked),
//! with its fault hooks (a damaging [`Wire`], a [`Tap`] of the replies).

use embedded_io::{Read, Write};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::marker::PhantomData;
use tacit_controllers::protocol::wire::{Decoder, Encoder, FromRobot, Identity, SeqPolicy, ToRobot, MAX_FRAME};
use tacit_controllers::{Configure, Controller, Mode, Reply};

use super::{expected_identity, LinkError, RobotLink};

/// Frames over any byte stream: encodes each message, decodes each reply, checks its sequence number.
pub struct Framed<C, T> {
    io: T,
    robot: &'static str,
    seq: u32,
    decoder: Decoder,
    encoder: Box<Encoder>,
    out: Box<[u8; MAX_FRAME]>,
    wire: Option<Wire>,
    damaged: Vec<u8>,
    rx: [u8; 256],
    rx_len: usize,
    rx_pos: usize,
    tap: Option<Tap>,
    rejections: u32,
    identity: Option<Identity>,
    /// The `Tick` for the next [`RobotLink::receive`] went out with the last sensor frame.
    tick_sent: bool,
    _c: PhantomData<fn() -> C>,
}

/// A faulty wire: alters a sensor frame's encoded bytes (flips bits, inserts garbage) in place.
pub type Wire = Box<dyn FnMut(&mut Vec<u8>)>;

impl<C, T: std::fmt::Debug> std::fmt::Debug for Framed<C, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Framed").field("robot", &self.robot).field("seq", &self.seq).field("io", &self.io).finish()
    }
}

/// How often [`Framed::hello`] sends a `Hello` the robot could not read before it gives up.
pub const HELLO_ATTEMPTS: u32 = 3;

/// A shared record of every reply frame's bytes, as received (tests compare links with it).
pub type Tap = std::rc::Rc<std::cell::RefCell<Vec<u8>>>;

impl<C, T> Framed<C, T> {
    pub fn new(io: T, robot: &'static str) -> Self {
        Framed {
            io,
            robot,
            seq: 0,
            decoder: Decoder::new(SeqPolicy::Any),
            encoder: Box::new(Encoder::new()),
            out: Box::new([0; MAX_FRAME]),
            wire: None,
            damaged: Vec::new(),
            rx: [0; 256],
            rx_len: 0,
            rx_pos: 0,
            tap: None,
            rejections: 0,
            identity: None,
            tick_sent: false,
            _c: PhantomData,
        }
    }

    /// Records every received byte into `tap`.
    pub fn with_tap(mut self, tap: Tap) -> Self {
        self.tap = Some(tap);
        self
    }

    /// The transport inside, mutably.
    pub fn transport_mut(&mut self) -> &mut T {
        &mut self.io
    }

    /// The transport inside.
    pub fn transport(&self) -> &T {
        &self.io
    }

    /// `Rejected` replies to sensor frames (or to frames whose number could not be read): the robot's
    /// count of damaged traffic, as the host saw it.
    pub fn rejections(&self) -> u32 {
        self.rejections
    }

    /// The identity the image gave at `configure`, once it has.
    pub fn identity(&self) -> Option<Identity> {
        self.identity
    }

    /// The sequence number the next frame will carry.
    pub fn seq(&self) -> u32 {
        self.seq
    }

    /// Starts the sequence at `seq` (a host that restarts mid-count; tests use it).
    pub fn set_seq(&mut self, seq: u32) {
        self.seq = seq;
    }
}

impl<C, T> Framed<C, T>
where
    C: Controller,
    C::Params: Serialize,
    C::Sensors: Serialize,
    C::Command: DeserializeOwned,
    T: Read + Write,
{
    fn exchange(&mut self, msg: &ToRobot<C::Params, C::Sensors>, what: &'static str) -> Result<C::Command, LinkError> {
        self.send_msg(msg, false)?;
        self.recv_command(what)
    }

    /// Asks the image what it is (`Hello`) and checks that it is `C`'s: same protocol version, role,
    /// task shape and schema hash. Fails at once, naming both sides, when it is not.
    ///
    /// A `Hello` the robot could not read (rejected without a sequence number: damaged on the wire)
    /// is sent again, up to [`HELLO_ATTEMPTS`] in all, each such rejection counted in
    /// [`Framed::rejections`]: a UART that comes up while the host's first bytes arrive may lose one
    /// of them (the 16550's FIFO switch-on empties it).
    pub fn hello(&mut self) -> Result<Identity, LinkError> {
        let robot = self.robot;
        let mut attempt = 1;
        let found = loop {
            self.send_msg(&ToRobot::Hello, false)?;
            let sent = self.seq.wrapping_sub(1);
            match self.recv()? {
                FromRobot::Identity(id) => break id,
                FromRobot::Rejected(r) if r.seq.is_none() && attempt < HELLO_ATTEMPTS => {
                    self.rejections = self.rejections.saturating_add(1);
                    attempt += 1;
                }
                FromRobot::Rejected(r) => {
                    return Err(LinkError::Rejected { robot, seq: sent, what: "Hello", rejection: r })
                }
                FromRobot::Command(c) => {
                    return Err(LinkError::Unexpected {
                        robot,
                        seq: sent,
                        got: format!(
                            "a command ({:?}) where an identity was due: an image older than protocol 2?",
                            c.status()
                        ),
                    })
                }
                FromRobot::Refused(r) => {
                    return Err(LinkError::Unexpected {
                        robot,
                        seq: sent,
                        got: format!("a configuration refusal ({r}) where an identity was due"),
                    })
                }
            }
        };
        self.identity = Some(found);
        let expected = expected_identity::<C>();
        if found != expected {
            return Err(LinkError::WrongImage { robot, expected: expected.to_string(), found });
        }
        Ok(found)
    }

    /// Encodes and writes one frame; `damage` may alter its bytes on the way (a faulty wire). With
    /// `tick`, a lone delimiter and the `Tick` frame follow it in the same write.
    fn send_msg(&mut self, msg: &ToRobot<C::Params, C::Sensors>, damage: bool) -> Result<(), LinkError> {
        self.send_frames(msg, damage, false)
    }

    fn send_frames(&mut self, msg: &ToRobot<C::Params, C::Sensors>, damage: bool, tick: bool) -> Result<(), LinkError> {
        let robot = self.robot;
        let mut n = self.encoder.encode(self.seq, msg, &mut self.out[..]).map_err(|_| LinkError::Encode { robot })?;
        let io_err = |e: T::Error| LinkError::Io { robot, detail: format!("{e:?}") };
        let wire = self.wire.as_mut().filter(|_| damage);
        if wire.is_some() || tick {
            // One buffer, so that the frame (as the wire altered it) and the tick leave in one write.
            self.damaged.clear();
            self.damaged.extend_from_slice(&self.out[..n]);
            if let Some(w) = wire {
                w(&mut self.damaged);
            }
            if tick {
                self.damaged.push(0);
                n = self.encode_tick(self.seq.wrapping_add(1))?;
                self.damaged.extend_from_slice(&self.out[..n]);
            }
            self.io.write_all(&self.damaged).map_err(io_err)?;
        } else {
            self.io.write_all(&self.out[..n]).map_err(io_err)?;
        }
        self.io.flush().map_err(io_err)?;
        self.seq = self.seq.wrapping_add(if tick { 2 } else { 1 });
        self.tick_sent = tick;
        Ok(())
    }

    /// The `Tick` frame numbered `seq`, encoded into `out`; its length.
    fn encode_tick(&mut self, seq: u32) -> Result<usize, LinkError> {
        let robot = self.robot;
        let tick = ToRobot::<C::Params, C::Sensors>::Tick;
        self.encoder.encode(seq, &tick, &mut self.out[..]).map_err(|_| LinkError::Encode { robot })
    }

    /// Damages every sensor frame's bytes with `wire` before they are written (fault injection).
    pub fn with_wire(mut self, wire: Wire) -> Self {
        self.wire = Some(wire);
        self
    }

    /// Reads replies until the command that the last `Configure` or `Tick` produced. Its `seq` echoes
    /// the frame the robot used (an earlier one when it held a frame), never one not yet sent.
    /// `Rejected` replies to earlier frames (damaged sensor frames) are counted and skipped; one that
    /// rejects the frame just sent fails the link at once, so a lockstep host never waits for an
    /// answer that cannot come.
    fn recv_command(&mut self, what: &'static str) -> Result<C::Command, LinkError> {
        let robot = self.robot;
        let sent = self.seq.wrapping_sub(1);
        loop {
            match self.recv()? {
                FromRobot::Command(c) => return Ok(c),
                FromRobot::Rejected(r) if r.seq == Some(sent) => {
                    return Err(LinkError::Rejected { robot, seq: sent, what, rejection: r })
                }
                FromRobot::Rejected(_) => self.rejections = self.rejections.saturating_add(1),
                // The image's own words for why: the key and the rule (protocol 3).
                FromRobot::Refused(r) => return Err(LinkError::ConfigRejected { robot, detail: r.to_string() }),
                FromRobot::Identity(id) => {
                    return Err(LinkError::Unexpected { robot, seq: sent, got: format!("an identity ({id})") })
                }
            }
        }
    }

    /// Reads one reply frame; a `Command` must not answer a frame not yet sent.
    fn recv(&mut self) -> Result<FromRobot<C::Command>, LinkError> {
        let robot = self.robot;
        let sent = self.seq.wrapping_sub(1);
        loop {
            if self.rx_pos == self.rx_len {
                self.rx_len =
                    self.io.read(&mut self.rx).map_err(|e| LinkError::Io { robot, detail: format!("{e:?}") })?;
                self.rx_pos = 0;
                if self.rx_len == 0 {
                    return Err(LinkError::Closed { robot });
                }
            }
            let chunk = &self.rx[self.rx_pos..self.rx_len];
            let (used, frame) = self.decoder.feed::<FromRobot<C::Command>>(chunk);
            if let Some(t) = &self.tap {
                t.borrow_mut().extend_from_slice(&chunk[..used]);
            }
            self.rx_pos += used;
            match frame {
                None => continue,
                Some(Err(err)) => return Err(LinkError::Frame { robot, err }),
                Some(Ok(f)) if matches!(f.msg, FromRobot::Command(_)) && !replies_to(f.seq, sent) => {
                    return Err(LinkError::WrongSeq { robot, sent, got: f.seq })
                }
                Some(Ok(f)) => return Ok(f.msg),
            }
        }
    }
}

impl<C, T> RobotLink<C> for Framed<C, T>
where
    C: Controller,
    C::Params: Serialize + Clone,
    C::Sensors: Serialize + Copy,
    C::Command: DeserializeOwned,
    T: Read + Write,
{
    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), LinkError> {
        self.hello()?;
        let reply = self.exchange(&ToRobot::Configure(cfg.clone()), "Configure")?;
        let st = reply.status();
        if st.mode == Mode::Ready {
            Ok(())
        } else {
            Err(LinkError::ConfigRejected {
                robot: self.robot,
                detail: format!("answered a Configure with a command in mode {:?} instead of Ready", st.mode),
            })
        }
    }

    /// Sends the sensor frame and, in the same write, the `Tick` that [`RobotLink::receive`] then
    /// waits on: the robot sees the bytes it would see if the tick were written by `receive` (the
    /// frame, a lone delimiter, the tick), but every robot of a tick can run its period while the
    /// host waits for the first reply, and each tick costs one write instead of two. So a lockstep
    /// host must `receive` after each `send`, as the simulators do.
    fn send(&mut self, sensors: &C::Sensors) -> Result<(), LinkError> {
        debug_assert!(!self.tick_sent, "{}: send twice without a receive", self.robot);
        self.send_frames(&ToRobot::Sensors(*sensors), true, true)
    }

    fn receive(&mut self) -> Result<C::Command, LinkError> {
        if !std::mem::take(&mut self.tick_sent) {
            // No sensor frame this tick (a fault dropped it): the tick alone, after a lone
            // delimiter: whatever a damaged frame left unterminated ends there, and the tick itself
            // always arrives whole.
            let robot = self.robot;
            let n = self.encode_tick(self.seq)?;
            self.damaged.clear();
            self.damaged.push(0);
            self.damaged.extend_from_slice(&self.out[..n]);
            let io_err = |e: T::Error| LinkError::Io { robot, detail: format!("{e:?}") };
            // One write: on a socket the delimiter and the tick travel together.
            self.io.write_all(&self.damaged).map_err(io_err)?;
            self.io.flush().map_err(io_err)?;
            self.seq = self.seq.wrapping_add(1);
        }
        self.recv_command("Tick")
    }
}

/// Whether a command with frame number `got` may answer the frames up to `sent`: it is `sent` or
/// before it (serial-number arithmetic, so a count that wrapped past 0xFFFF_FFFF still compares).
fn replies_to(got: u32, sent: u32) -> bool {
    sent.wrapping_sub(got) < 0x8000_0000
}
