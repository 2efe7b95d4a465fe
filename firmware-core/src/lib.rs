//! tacit-firmware-core: the robot side of tacit on any board, with no address, no interrupt and no
//! log back end of its own.
//!
//! A board hands it what it has, through traits:
//! - the link: bytes in and out, `embedded-io` [`Read`]/[`Write`] (a UART);
//! - the actuator-enable line: an `embedded-hal` [`StatefulOutputPin`];
//! - its watchdog ([`Watchdog`]), a cycle counter for the timing logs ([`Cycles`]), and a log
//!   back end ([`Log`]: semihosting, defmt, nothing).
//!
//! The core decides everything else: it gathers frames at their `0x00` delimiters, hands them to the
//! controller's [`Endpoint`], sends its replies, drives the enable line by the endpoint's policy
//! ([`tacit_controllers::protocol::endpoint::Reply::enable`]: only a tick that ran the law raises
//! it), kicks the watchdog on every tick, and reports what happened as [`Note`]s.
//!
//! Two sources of the control period:
//! - **lockstep** ([`Core::run_lockstep`], or [`Core::byte`] byte by byte): the host's `Tick` frames,
//!   bit-exact with the simulator's `bytes` link (SIL/PIL);
//! - **timer-driven** ([`Core::period`], called by the board's timer at the configured rate, with
//!   [`Core::byte`] fed from the receiver as bytes arrive): the newest sensor frame is used, and the
//!   endpoint's missing-frame policy (hold, then `LinkLost`) covers the periods without one.
#![no_std]
#![forbid(unsafe_code)]

use embedded_hal::digital::StatefulOutputPin;
use embedded_io::{Read, Write};
use serde::de::DeserializeOwned;
use serde::Serialize;
use tacit_controllers::config::Reason;
use tacit_controllers::protocol::endpoint::{Endpoint, Event, Tick};
use tacit_controllers::protocol::wire::FrameError;
use tacit_controllers::protocol::wire::MAX_FRAME;
use tacit_controllers::{ConfigError, Configure, Controller, Mode, Reply};

/// The board's watchdog: it must drop the enable line on its own (from its interrupt) when no tick
/// comes in time, so that a stalled loop never leaves the motors driven.
pub trait Watchdog {
    /// Starts (or restarts) the countdown with `timeout_ms`; called once a `Configure` is accepted,
    /// with [`watchdog_timeout_ms`] of its control rate.
    fn start(&mut self, timeout_ms: u32);
    /// One control tick ran: reload the countdown.
    fn kick(&mut self);
    /// How often it fired (and dropped the line) since the last call.
    fn take_fired(&mut self) -> u32;
    /// Its timeout in force, for the log.
    fn timeout_ms(&self) -> u32;
}

/// The shortest watchdog timeout, whatever the rate: a tick may come this late before the line drops.
pub const WATCHDOG_FLOOR_MS: u32 = 100;
/// The watchdog's timeout in control periods, above the floor: at any accepted rate a loop that
/// misses fewer than this many periods in a row keeps the line up.
pub const WATCHDOG_PERIODS: u32 = 3;

/// The watchdog timeout for `rate_hz`: [`WATCHDOG_PERIODS`] periods, at least [`WATCHDOG_FLOOR_MS`]
/// (100 ms at 30 Hz and above; 600 ms at 5 Hz; 3 s at 1 Hz, the slowest rate a controller accepts).
/// A rate that is not positive and finite gets the floor (no such rate is ever accepted).
pub fn watchdog_timeout_ms(rate_hz: f32) -> u32 {
    if !(rate_hz.is_finite() && rate_hz > 0.0) {
        return WATCHDOG_FLOOR_MS;
    }
    // 3000 ms at 1 Hz, the slowest accepted rate; the cast saturates beyond. Rounded up.
    let exact = WATCHDOG_PERIODS as f32 * 1000.0 / rate_hz;
    let mut ms = exact as u32;
    if (ms as f32) < exact {
        ms = ms.saturating_add(1);
    }
    ms.max(WATCHDOG_FLOOR_MS)
}

/// A free-running counter for the timing logs (SysTick under QEMU's `-icount`, DWT CYCCNT on
/// silicon). Only differences are used.
pub trait Cycles: Copy {
    fn now(&self) -> u32;
    /// Counts from `start` to `end`, across one wrap at most.
    fn elapsed(&self, start: u32, end: u32) -> u32;
}

/// No cycle counter: every duration reads 0.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoCycles;

impl Cycles for NoCycles {
    fn now(&self) -> u32 {
        0
    }
    fn elapsed(&self, _: u32, _: u32) -> u32 {
        0
    }
}

/// What the core reports, for the board's log.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Note {
    /// A `Configure` was accepted: the robot is ready.
    Configured,
    /// A `Configure` was refused (the robot keeps its mode and previous configuration).
    Refused(ConfigError),
    /// A `Hello` was answered.
    Identified { protocol: u16, schema: u32 },
    /// A frame was rejected; `count` so far.
    Rejected { count: u16, error: FrameError },
    /// The watchdog fired since the last tick; `line_was_high`: a later tick had already raised the
    /// line again before this one.
    WatchdogFired { timeout_ms: u32, line_was_high: bool },
    /// The first tick with no new sensor frame: the last one is held.
    Holding,
    /// The first of a run of timer periods flagged `OVERRUN`: the image is not keeping its rate.
    Overrun,
    /// No sensor frame for longer than the hold: zero command, braking.
    LinkLost,
    /// The mode changed.
    Mode { from: Mode, to: Mode },
    /// A tick ran on a fresh frame: the controller's step and the endpoint's work since the last
    /// tick (decode, step, encode; the byte I/O is outside), in [`Cycles`] counts, the tick's
    /// number, and how many frames that work decoded: 2 for a lockstep tick (its sensor frame and
    /// its `Tick`), 1 for a timer period that got one sensor frame, more when several arrived in
    /// one period (each is decoded as it completes; the period uses the newest).
    Ticked { step: u32, work: u32, count: u32, frames: u32 },
}

/// The board's log back end.
pub trait Log {
    fn note(&mut self, note: Note);
}

/// A controller whose every `step` is timed: the "controller step alone" budget.
#[derive(Debug)]
pub struct Timed<C, K> {
    inner: C,
    cycles: K,
    last_step: u32,
    /// The rate of the configuration in force (for a board's period timer).
    rate_hz: Option<f32>,
    /// The highest rate this image sustains ([`Core::with_max_rate_hz`]); a `Configure` above it
    /// is refused before the controller sees it.
    max_rate_hz: f32,
}

impl<C: Controller, K: Cycles> Controller for Timed<C, K> {
    const ROLE: tacit_controllers::protocol::identity::Role = C::ROLE;
    const TASK: tacit_controllers::protocol::identity::Task = C::TASK;
    const SCHEMA: u32 = C::SCHEMA;
    type Params = C::Params;
    type Sensors = C::Sensors;
    type Command = C::Command;

    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), ConfigError> {
        // NaN fails `<=` and goes on to the controller, which names it as not finite.
        if cfg.control_rate_hz > self.max_rate_hz {
            return Err(ConfigError {
                param: "control_rate_hz",
                reason: Reason::AboveImageRate { max_hz: self.max_rate_hz },
            });
        }
        let r = self.inner.configure(cfg);
        if r.is_ok() {
            self.rate_hz = Some(cfg.control_rate_hz);
        }
        r
    }

    fn resume(&mut self) {
        self.inner.resume();
    }

    fn step(&mut self, s: &C::Sensors) -> C::Command {
        let t0 = self.cycles.now();
        let c = self.inner.step(s);
        self.last_step = self.cycles.elapsed(t0, self.cycles.now());
        c
    }
}

/// The robot side of one robot: its endpoint, its frame buffer, and the board's parts.
pub struct Core<C: Controller, P, W, K: Cycles, G> {
    ep: Endpoint<Timed<C, K>>,
    rx: [u8; MAX_FRAME],
    n: usize,
    out: [u8; MAX_FRAME],
    mode: Mode,
    ticks: u32,
    /// Endpoint work since the last tick, in cycles.
    work: u32,
    /// Frames the endpoint decoded since the last tick.
    frames: u32,
    /// The last period was flagged `OVERRUN` (so a run of them is noted once).
    overrunning: bool,
    enable: P,
    watchdog: W,
    cycles: K,
    log: G,
}

impl<C, P, W, K, G> Core<C, P, W, K, G>
where
    C: Controller,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
    P: StatefulOutputPin,
    W: Watchdog,
    K: Cycles,
    G: Log,
{
    /// The core around a fresh controller; the enable line starts low.
    pub fn new(ctrl: C, mut enable: P, watchdog: W, cycles: K, log: G) -> Self {
        let _ = enable.set_low();
        Core {
            ep: Endpoint::new(Timed { inner: ctrl, cycles, last_step: 0, rate_hz: None, max_rate_hz: f32::INFINITY }),
            rx: [0; MAX_FRAME],
            n: 0,
            out: [0; MAX_FRAME],
            mode: Mode::Unconfigured,
            ticks: 0,
            work: 0,
            frames: 0,
            overrunning: false,
            enable,
            watchdog,
            cycles,
            log,
        }
    }

    /// The highest control rate this image sustains: a `Configure` above it is refused
    /// (`control_rate_hz`, [`Reason::AboveImageRate`]) and the configuration in force stays. A
    /// timer-driven board states its measured maximum here; a lockstep image, whose period is the
    /// host's `Tick`, need not.
    pub fn with_max_rate_hz(mut self, max_rate_hz: f32) -> Self {
        self.ep.controller_mut().max_rate_hz = max_rate_hz;
        self
    }

    /// The endpoint (its counters, the last command, the controller).
    pub fn endpoint(&self) -> &Endpoint<Timed<C, K>> {
        &self.ep
    }

    /// The control rate of the configuration in force (`None` before the first accepted
    /// `Configure`): a timer-driven board sets its period timer from it.
    pub fn control_rate_hz(&self) -> Option<f32> {
        self.ep.controller().rate_hz
    }

    /// The enable line.
    pub fn enable_line(&mut self) -> &mut P {
        &mut self.enable
    }

    /// The lockstep loop: every byte `link` delivers through [`Core::byte`], forever. A read error
    /// is skipped (the decoder resynchronises at the next delimiter).
    pub fn run_lockstep<L: Read + Write>(mut self, mut link: L) -> ! {
        let mut b = [0u8; 1];
        loop {
            if let Ok(1) = link.read(&mut b) {
                self.byte(b[0], &mut link);
            }
        }
    }

    /// The lockstep loop over a link that hands over many bytes a read (an emulator's channel,
    /// where each read is a host system call): up to `N` bytes a read, each through
    /// [`Core::byte`], forever. A read error is skipped, as in [`Core::run_lockstep`].
    pub fn run_lockstep_chunked<L: Read + Write, const N: usize>(mut self, mut link: L) -> ! {
        let mut buf = [0u8; N];
        loop {
            if let Ok(n) = link.read(&mut buf) {
                for &b in buf.get(..n).unwrap_or(&[]) {
                    self.byte(b, &mut link);
                }
            }
        }
    }

    /// One received byte. Bytes are gathered up to each `0x00` delimiter (or a full buffer, which
    /// the decoder reports as an oversized frame) and handed to the endpoint, which answers every
    /// completed frame except a sensor frame with exactly one reply, written to `tx`. Nothing here
    /// can panic on bad input.
    pub fn byte<T: Write>(&mut self, b: u8, tx: &mut T) {
        if let Some(slot) = self.rx.get_mut(self.n) {
            *slot = b;
            self.n += 1;
        }
        if b != 0 && self.n < self.rx.len() {
            return;
        }
        let mut used_total = 0;
        let mut event = None;
        let mut new_mode = self.mode;
        // Only a tick that ran the law raises the line; a refused Configure, a sensor frame, a
        // Hello, a rejected frame or a lone delimiter leaves it as it is, so once the watchdog has
        // dropped it, the next tick that runs the law is what raises it again.
        let mut enable_to = None;
        // A reply waits in `out` until the frame's notes are logged, so that a host which stops the
        // emulator once it has the last reply (a PIL run's end) has every tick's log line too.
        let mut unsent = 0;
        while used_total < self.n {
            if unsent > 0 {
                // Never with one frame per chunk; kept so that no reply is overwritten unsent.
                let _ = tx.write_all(self.out.get(..unsent).unwrap_or(&[]));
                unsent = 0;
            }
            let rest = self.rx.get(used_total..self.n).unwrap_or(&[]);
            let t0 = self.cycles.now();
            let (used, reply) = self.ep.feed(rest, &mut self.out);
            self.work = self.work.wrapping_add(self.cycles.elapsed(t0, self.cycles.now()));
            used_total += used.max(1).min(rest.len());
            if let Some(r) = reply {
                self.frames = self.frames.wrapping_add(1);
                unsent = r.len;
                if matches!(r.event, Event::Configured(_) | Event::Ticked(_)) {
                    new_mode = self.ep.last_command().status().mode;
                }
                if r.enable.is_some() {
                    enable_to = r.enable;
                }
                event = Some(r.event);
            }
        }
        self.n = 0;
        self.after(event, enable_to, new_mode);
        if unsent > 0 {
            let _ = tx.write_all(self.out.get(..unsent).unwrap_or(&[]));
        }
    }

    /// One timer-driven control period: steps on the newest sensor frame (or applies the
    /// missing-frame policy) and sends the command to `tx`.
    ///
    /// `overrun`: the board saw that it is not keeping its rate (the previous period ran into this
    /// one, or no idle moment came between the two): the command carries
    /// [`flags::OVERRUN`](tacit_controllers::flags::OVERRUN), since the frame it rests on may be older
    /// than a period. A run of such periods is noted once, when it starts.
    pub fn period<T: Write>(&mut self, tx: &mut T, overrun: bool) {
        if overrun && !self.overrunning {
            self.log.note(Note::Overrun);
        }
        self.overrunning = overrun;
        let t0 = self.cycles.now();
        let extra = if overrun { tacit_controllers::flags::OVERRUN } else { 0 };
        let t = self.ep.tick_flagged(&mut self.out, extra);
        self.work = self.work.wrapping_add(self.cycles.elapsed(t0, self.cycles.now()));
        if t.len > 0 {
            let _ = tx.write_all(self.out.get(..t.len).unwrap_or(&[]));
        }
        let new_mode = self.ep.last_command().status().mode;
        self.after(Some(Event::Ticked(t.tick)), Some(new_mode == Mode::Running), new_mode);
    }

    /// Everything after the endpoint's work, outside the measured window: the enable line, the
    /// watchdog, the notes.
    fn after(&mut self, event: Option<Event>, enable_to: Option<bool>, new_mode: Mode) {
        let line_was_high = self.enable.is_set_high().unwrap_or(false);
        match enable_to {
            Some(true) => {
                let _ = self.enable.set_high();
            }
            Some(false) => {
                let _ = self.enable.set_low();
            }
            None => {}
        }
        match event {
            Some(Event::Configured(Ok(()))) => {
                self.log.note(Note::Configured);
                // The configuration's own work is not a control tick's.
                self.work = 0;
                self.frames = 0;
                let rate = self.ep.controller().rate_hz.unwrap_or(0.0);
                self.watchdog.start(watchdog_timeout_ms(rate));
            }
            Some(Event::Configured(Err(e))) => {
                self.log.note(Note::Refused(e));
                self.work = 0;
                self.frames = 0;
            }
            Some(Event::Identified) => {
                let id = self.ep.identity();
                self.log.note(Note::Identified { protocol: id.protocol, schema: id.schema });
            }
            Some(Event::Rejected(error)) => self.log.note(Note::Rejected { count: self.ep.frame_errors(), error }),
            Some(Event::Ticked(t)) => {
                self.watchdog.kick();
                if self.watchdog.take_fired() > 0 {
                    self.log.note(Note::WatchdogFired { timeout_ms: self.watchdog.timeout_ms(), line_was_high });
                }
                self.ticks = self.ticks.wrapping_add(1);
                match t {
                    Tick::Held(1) => self.log.note(Note::Holding),
                    Tick::LinkLost if new_mode != self.mode => self.log.note(Note::LinkLost),
                    Tick::Fresh => self.log.note(Note::Ticked {
                        step: self.ep.controller().last_step,
                        work: self.work,
                        count: self.ticks,
                        frames: self.frames,
                    }),
                    _ => {}
                }
                self.work = 0;
                self.frames = 0;
            }
            Some(Event::Received) | None => {}
        }
        if new_mode != self.mode {
            self.log.note(Note::Mode { from: self.mode, to: new_mode });
            self.mode = new_mode;
        }
    }
}

/// The name of a mode, for logs: the controllers' [`Mode::log_name`] (`"link lost"`).
pub fn mode_name(m: Mode) -> &'static str {
    m.log_name()
}
