//! Free-running SIL: a robot's timer-driven image in QEMU (or on a board, over its serial port: see
//! [`FreePort`]), clocked by its own timer, not by the host.
//!
//! The host sends a sensor frame every period and never a `Tick`; the image answers every period of
//! its own with the command it computed on the newest frame it had. [`FreeRunning::receive`] returns
//! the newest command that has arrived (the one an actuator would be holding), so the plant sees the
//! loop's real latency. Every command's arrival and the age of the sensor frame it was computed on
//! (the frame's sequence number comes back in the reply) are recorded for [`FreeRunning::timing`].
//!
//! A robot reads its own sensors, which are never queued; here they come over an emulated UART that
//! can fall behind (QEMU delivers one byte per receive interrupt), and a queue that grows faster than
//! it drains would make every later frame older without bound. So the host keeps at most
//! [`IN_FLIGHT`] frames ahead of the newest one a reply says the image used, and withholds (and
//! counts) a period's frame past that, as a sensor bus that always offers the newest sample would.

use crate::link::qemu::{QemuOptions, QemuTransport};
use crate::link::{Framed, LinkError, RobotLink};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::cell::RefCell;
use std::collections::VecDeque;
use std::io::{Read, Write};
use std::rc::Rc;
use std::time::{Duration, Instant};
use tacit_controllers::protocol::wire::{Decoder, Encoder, FromRobot, SeqPolicy, ToRobot, MAX_FRAME};
use tacit_controllers::{Configure, Controller, Mode, Reply};

/// Sensor frames kept for the age lookup (a reply older than this many frames counts as lost).
const SENT_KEPT: usize = 4096;

/// Frames the host lets be in flight beyond the newest one the image has used.
pub const IN_FLIGHT: u32 = 3;

/// Periods in a row a frame may be withheld: past them one is sent anyway (the image's replies may
/// have stopped, and then only a frame can tell).
const WITHHELD_MAX: u32 = 50;

/// What the timing of one robot's commands was.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct Timing {
    /// Commands that arrived.
    pub commands: u64,
    /// Commands in `Running` mode on a fresh frame (no `STALE`), in `Running` on a held one, and in
    /// `LinkLost`.
    pub fresh: u64,
    pub held: u64,
    pub link_lost: u64,
    /// Commands the image flagged `OVERRUN`: it was not keeping its rate, so their frames may be
    /// older than a period (counted whatever their mode).
    pub overrun: u64,
    /// Smallest and largest time between two arrivals, in ms (the jitter is their difference, and
    /// includes the host's own scheduling and the emulated UART).
    pub min_interval_ms: f64,
    pub max_interval_ms: f64,
    /// Sensor age at the command's arrival: from sending the frame it was computed on, in ms.
    pub min_age_ms: f64,
    pub median_age_ms: f64,
    pub max_age_ms: f64,
    /// Periods in which no new command arrived (the plant held the last one).
    pub periods_without_command: u64,
    /// Reply bytes that did not decode (the first, partial frame after the configuration, or damage).
    pub undecoded_frames: u64,
    /// Sensor frames sent, and periods whose frame the host withheld because [`IN_FLIGHT`] frames
    /// were already unread: together, one per period.
    pub frames_sent: u64,
    pub withheld_frames: u64,
}

/// The raw observations behind a [`Timing`], shared with whoever runs the link.
#[derive(Debug, Default)]
pub struct Observed {
    intervals: Vec<f64>,
    ages: Vec<f64>,
    timing: Timing,
}

impl Observed {
    /// The timing so far.
    pub fn timing(&self) -> Timing {
        let mut t = self.timing.clone();
        (t.min_interval_ms, t.max_interval_ms) = min_max(&self.intervals);
        let mut ages = self.ages.clone();
        ages.sort_by(f64::total_cmp);
        (t.min_age_ms, t.max_age_ms) = min_max(&ages);
        t.median_age_ms = ages.get(ages.len() / 2).copied().unwrap_or(f64::NAN);
        t
    }
}

/// A byte stream a free-running link reads and writes without waiting, once the session is set up.
pub trait FreePort: embedded_io::Read + embedded_io::Write {
    /// From now on, [`FreePort::read_now`] and [`FreePort::write_now`] never wait.
    fn stop_waiting(&mut self) -> std::io::Result<()>;
    /// What has arrived; `WouldBlock` when nothing has, `Ok(0)` when the stream has closed.
    fn read_now(&mut self, buf: &mut [u8]) -> std::io::Result<usize>;
    /// All of `buf`; `WouldBlock` when the stream's buffer is full.
    fn write_now(&mut self, buf: &[u8]) -> std::io::Result<()>;
}

impl FreePort for QemuTransport {
    fn stop_waiting(&mut self) -> std::io::Result<()> {
        self.stream().set_nonblocking(true)
    }
    fn read_now(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        self.stream().read(buf)
    }
    fn write_now(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.stream().write_all(buf)
    }
}

impl FreePort for crate::link::serial::SerialTransport {
    fn stop_waiting(&mut self) -> std::io::Result<()> {
        crate::link::serial::SerialTransport::stop_waiting(self)
    }
    fn read_now(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        crate::link::serial::SerialTransport::read_now(self, buf)
    }
    fn write_now(&mut self, buf: &[u8]) -> std::io::Result<()> {
        crate::link::serial::SerialTransport::write_now(self, buf)
    }
}

/// A timer-driven image over its UART (QEMU's, or a board's serial port).
pub struct FreeRunning<C: Controller, T = QemuTransport> {
    link: Framed<C, T>,
    robot: &'static str,
    seq: u32,
    encoder: Box<Encoder>,
    decoder: Decoder,
    out: Box<[u8; MAX_FRAME]>,
    sent: VecDeque<(u32, Instant)>,
    last: Option<C::Command>,
    last_arrival: Option<Instant>,
    /// The newest sensor frame a reply said the image used.
    used: Option<u32>,
    /// Frames withheld in a row.
    withheld_run: u32,
    seen: Rc<RefCell<Observed>>,
}

impl<C> FreeRunning<C>
where
    C: Controller,
    C::Params: Serialize + Clone,
    C::Sensors: Serialize + Copy,
    C::Command: DeserializeOwned,
{
    /// Boots `image` (a `*-timer` image) as `robot`.
    pub fn spawn(opts: &QemuOptions, image: &'static str, robot: &'static str) -> Result<Self, LinkError> {
        Ok(FreeRunning::over(Framed::new(crate::link::qemu::spawn(opts, image)?, robot), robot))
    }
}

impl<C> FreeRunning<C, crate::link::serial::SerialTransport>
where
    C: Controller,
    C::Params: Serialize + Clone,
    C::Sensors: Serialize + Copy,
    C::Command: DeserializeOwned,
{
    /// `robot`'s timer-driven image on a board, on `port`.
    pub fn on_port(
        opts: &crate::link::serial::SerialOptions,
        port: &std::path::Path,
        robot: &'static str,
    ) -> Result<Self, LinkError> {
        let t = crate::link::serial::SerialTransport::open(opts, port, robot)?;
        Ok(FreeRunning::over(Framed::new(t, robot), robot))
    }
}

impl<C, T> FreeRunning<C, T>
where
    C: Controller,
    C::Params: Serialize + Clone,
    C::Sensors: Serialize + Copy,
    C::Command: DeserializeOwned,
    T: FreePort,
{
    fn over(link: Framed<C, T>, robot: &'static str) -> Self {
        FreeRunning {
            link,
            robot,
            seq: 0,
            encoder: Box::new(Encoder::new()),
            decoder: Decoder::new(SeqPolicy::Any),
            out: Box::new([0; MAX_FRAME]),
            sent: VecDeque::with_capacity(SENT_KEPT),
            last: None,
            last_arrival: None,
            used: None,
            withheld_run: 0,
            seen: Rc::default(),
        }
    }

    /// What this link observes, shared (it stays readable after the link is boxed into a run).
    pub fn observed(&self) -> Rc<RefCell<Observed>> {
        self.seen.clone()
    }

    fn io_err(&self, e: std::io::Error) -> LinkError {
        LinkError::Io { robot: self.robot, detail: e.to_string() }
    }

    /// Reads whatever has arrived, without waiting; keeps the newest command.
    fn drain(&mut self) -> Result<bool, LinkError> {
        let mut buf = [0u8; 512];
        let mut got = false;
        loop {
            let n = match self.link.transport_mut().read_now(&mut buf) {
                Ok(0) => return Err(LinkError::Closed { robot: self.robot }),
                Ok(n) => n,
                Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => return Ok(got),
                Err(e) => return Err(self.io_err(e)),
            };
            let now = Instant::now();
            for &b in &buf[..n] {
                match self.decoder.push::<FromRobot<C::Command>>(b) {
                    Some(Ok(f)) => {
                        if let FromRobot::Command(c) = f.msg {
                            got = true;
                            self.arrived(f.seq, c, now);
                        }
                    }
                    Some(Err(_)) => self.seen.borrow_mut().timing.undecoded_frames += 1,
                    None => {}
                }
            }
        }
    }

    fn arrived(&mut self, seq: u32, c: C::Command, now: Instant) {
        let st = *c.status();
        let mut seen = self.seen.borrow_mut();
        let t = &mut seen.timing;
        t.commands += 1;
        if st.flags & tacit_controllers::flags::OVERRUN != 0 {
            t.overrun += 1;
        }
        match st.mode {
            Mode::Running if st.flags & tacit_controllers::flags::STALE == 0 => t.fresh += 1,
            Mode::Running => t.held += 1,
            Mode::LinkLost => t.link_lost += 1,
            _ => {}
        }
        if let Some(prev) = self.last_arrival.replace(now) {
            seen.intervals.push(ms(now - prev));
        }
        if let Some(&(_, at)) = self.sent.iter().rev().find(|(s, _)| *s == seq) {
            seen.ages.push(ms(now - at));
            // Only a frame this link sent moves it (serial-number order: the newest wins).
            if self.used.is_none_or(|u| seq.wrapping_sub(u) < u32::MAX / 2) {
                self.used = Some(seq);
            }
        }
        self.last = Some(c);
    }
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn min_max(v: &[f64]) -> (f64, f64) {
    v.iter().fold((f64::NAN, f64::NAN), |(lo, hi), &x| (lo.min(x), hi.max(x)))
}

impl<C, T> RobotLink<C> for FreeRunning<C, T>
where
    C: Controller,
    C::Params: Serialize + Clone,
    C::Sensors: Serialize + Copy,
    C::Command: DeserializeOwned,
    T: FreePort,
{
    /// `Hello` and `Configure` as on every link (the image's timer starts at the acknowledgement);
    /// from then on the UART is read without waiting.
    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), LinkError> {
        self.link.configure(cfg)?;
        // The sensor frames go on from the link's Hello and Configure.
        self.seq = self.link.seq();
        let robot = self.robot;
        self.link.transport_mut().stop_waiting().map_err(|e| LinkError::Io { robot, detail: e.to_string() })?;
        Ok(())
    }

    fn send(&mut self, sensors: &C::Sensors) -> Result<(), LinkError> {
        // Frames sent after the newest one used: unread, or in the emulated UART.
        let first_sent = self.sent.front().map(|&(s, _)| s);
        let unread = match (self.used, first_sent) {
            (Some(u), _) => self.seq.wrapping_sub(u).saturating_sub(1),
            (None, Some(f)) => self.seq.wrapping_sub(f),
            (None, None) => 0,
        };
        if unread >= IN_FLIGHT && self.withheld_run < WITHHELD_MAX {
            self.withheld_run += 1;
            self.seen.borrow_mut().timing.withheld_frames += 1;
            return Ok(());
        }
        self.withheld_run = 0;
        let robot = self.robot;
        let msg = ToRobot::<C::Params, C::Sensors>::Sensors(*sensors);
        let n = self.encoder.encode(self.seq, &msg, &mut self.out[..]).map_err(|_| LinkError::Encode { robot })?;
        let r = self.link.transport_mut().write_now(&self.out[..n]);
        r.map_err(|e| match e.kind() {
            // The socket is non-blocking: a full send buffer means the image reads its UART slower
            // than the host sends.
            std::io::ErrorKind::WouldBlock => LinkError::Io {
                robot,
                detail: "the image does not read its UART as fast as the host sends sensor frames (the socket's \
                         send buffer is full): this control rate is more than the emulated link carries; give a \
                         lower --rate-hz"
                    .into(),
            },
            _ => self.io_err(e),
        })?;
        if self.sent.len() == SENT_KEPT {
            self.sent.pop_front();
        }
        self.sent.push_back((self.seq, Instant::now()));
        self.seen.borrow_mut().timing.frames_sent += 1;
        self.seq = self.seq.wrapping_add(1);
        Ok(())
    }

    /// The newest command that has arrived (the idle command before the first).
    fn receive(&mut self) -> Result<C::Command, LinkError> {
        if !self.drain()? {
            self.seen.borrow_mut().timing.periods_without_command += 1;
        }
        Ok(self.last.unwrap_or_else(|| C::Command::idle(Mode::Ready, 0)))
    }
}
