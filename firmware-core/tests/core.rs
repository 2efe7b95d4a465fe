//! The firmware core on the host: driven by the simulator's own framing over a byte stream, it
//! must answer exactly as the `bytes` link's endpoint does (so every board that runs it is bit-exact
//! with `bytes`), drive the enable line by the endpoint's policy, and keep its watchdog and notes.

use std::cell::RefCell;
use std::convert::Infallible;
use std::rc::Rc;
use tacit_controllers::protocol::controller::Configure;
use tacit_controllers::protocol::wire::{encode, Decoder, FromRobot, SeqPolicy, ToRobot, MAX_FRAME};
use tacit_controllers::{Command, Controller, Follower, Leader, Mode};
use tacit_firmware_core::{Core, Cycles, Log, Note, Watchdog};
use tacit_sim::link::{Framed, LinkKind};
use tacit_sim::{Scenario, Simulation};

/// What the board parts saw, shared with the test.
#[derive(Debug, Default)]
struct Seen {
    line: bool,
    line_raised: u32,
    started: u32,
    timeout_ms: u32,
    kicks: u32,
    fire_next: u32,
    notes: Vec<Note>,
}

type Shared = Rc<RefCell<Seen>>;

struct Pin(Shared);
impl embedded_hal::digital::ErrorType for Pin {
    type Error = Infallible;
}
impl embedded_hal::digital::OutputPin for Pin {
    fn set_low(&mut self) -> Result<(), Infallible> {
        self.0.borrow_mut().line = false;
        Ok(())
    }
    fn set_high(&mut self) -> Result<(), Infallible> {
        let mut s = self.0.borrow_mut();
        s.line_raised += u32::from(!s.line);
        s.line = true;
        Ok(())
    }
}
impl embedded_hal::digital::StatefulOutputPin for Pin {
    fn is_set_high(&mut self) -> Result<bool, Infallible> {
        Ok(self.0.borrow().line)
    }
    fn is_set_low(&mut self) -> Result<bool, Infallible> {
        Ok(!self.0.borrow().line)
    }
}

struct Dog(Shared);
impl Watchdog for Dog {
    fn start(&mut self, timeout_ms: u32) {
        let mut s = self.0.borrow_mut();
        s.started += 1;
        s.timeout_ms = timeout_ms;
    }
    fn kick(&mut self) {
        self.0.borrow_mut().kicks += 1;
    }
    fn take_fired(&mut self) -> u32 {
        std::mem::take(&mut self.0.borrow_mut().fire_next)
    }
    fn timeout_ms(&self) -> u32 {
        self.0.borrow().timeout_ms
    }
}

/// A counter that advances by one per read, so that every measured window is non-zero.
#[derive(Clone, Copy)]
struct Counter;
thread_local!(static COUNT: std::cell::Cell<u32> = const { std::cell::Cell::new(0) });
impl Cycles for Counter {
    fn now(&self) -> u32 {
        COUNT.with(|c| {
            c.set(c.get().wrapping_add(1));
            c.get()
        })
    }
    fn elapsed(&self, start: u32, end: u32) -> u32 {
        end.wrapping_sub(start)
    }
}

struct Notes(Shared);
impl Log for Notes {
    fn note(&mut self, note: Note) {
        self.0.borrow_mut().notes.push(note);
    }
}

type TestCore<C> = Core<C, Pin, Dog, Counter, Notes>;

fn core<C>(ctrl: C) -> (TestCore<C>, Shared)
where
    C: Controller,
    C::Params: serde::de::DeserializeOwned,
    C::Sensors: serde::de::DeserializeOwned,
    C::Command: serde::Serialize,
{
    let seen = Shared::default();
    (Core::new(ctrl, Pin(seen.clone()), Dog(seen.clone()), Counter, Notes(seen.clone())), seen)
}

/// The core as a byte stream: what is written goes byte by byte into [`Core::byte`] (as a UART
/// delivers it), its replies queue for reading.
struct CoreIo<C: Controller> {
    core: TestCore<C>,
    replies: Vec<u8>,
    pos: usize,
}

impl<C: Controller> embedded_io::ErrorType for CoreIo<C> {
    type Error = Infallible;
}

/// The replies' sink.
struct Sink<'a>(&'a mut Vec<u8>);
impl embedded_io::ErrorType for Sink<'_> {
    type Error = Infallible;
}
impl embedded_io::Write for Sink<'_> {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        self.0.extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

impl<C> embedded_io::Write for CoreIo<C>
where
    C: Controller,
    C::Params: serde::de::DeserializeOwned,
    C::Sensors: serde::de::DeserializeOwned,
    C::Command: serde::Serialize,
{
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        for &b in buf {
            self.core.byte(b, &mut Sink(&mut self.replies));
        }
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}

impl<C: Controller> embedded_io::Read for CoreIo<C> {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let pending = &self.replies[self.pos..];
        let n = buf.len().min(pending.len());
        buf[..n].copy_from_slice(&pending[..n]);
        self.pos += n;
        Ok(n)
    }
}

fn scenario(rel: &str) -> Scenario {
    Scenario::load(&tacit_sim::default_scenario_dir().join(rel)).unwrap()
}

/// A whole shipped run through the core, frame for frame, against the `bytes` link: the same
/// records at every tick, the enable line up exactly while the law runs, one watchdog kick per tick.
#[test]
fn a_run_through_the_core_is_bit_exact_with_bytes() {
    for rel in ["mobile/a5-closed-loop-backward-pos-1khz.toml", "mobile/a1-follower-manoeuvres-1khz.toml"] {
        let mut sc = scenario(rel);
        sc.sim.duration_s = sc.sim.duration_s.min(4.0);
        let (lc, lseen) = core(Leader::new());
        let (fc, fseen) = core(Follower::new());
        let leader = Framed::new(CoreIo { core: lc, replies: Vec::new(), pos: 0 }, "leader");
        let follower = Framed::new(CoreIo { core: fc, replies: Vec::new(), pos: 0 }, "follower");
        let mut through_core = Simulation::with_links(&sc, Box::new(leader), Box::new(follower)).unwrap();
        let mut bytes = Simulation::new(&sc, LinkKind::Bytes).unwrap();
        let mut ticks = 0u32;
        loop {
            let a = through_core.step().unwrap().copied();
            let b = bytes.step().unwrap().copied();
            assert_eq!(a, b, "{rel}: tick {ticks} differs");
            let Some(r) = a else { break };
            ticks += 1;
            for (seen, mode) in [(&lseen, r.leader.status.mode), (&fseen, r.follower.status.mode)] {
                assert_eq!(seen.borrow().line, mode == Mode::Running, "{rel}: tick {ticks}: line against {mode:?}");
            }
        }
        assert!(ticks > 1000, "{rel}: only {ticks} ticks");
        for seen in [&lseen, &fseen] {
            let s = seen.borrow();
            assert_eq!(s.kicks, ticks, "{rel}: one kick per tick");
            assert_eq!(s.started, 1, "{rel}: the watchdog starts at the Configure");
            assert!(s.notes.contains(&Note::Configured));
            assert!(s.notes.contains(&Note::Mode { from: Mode::Ready, to: Mode::Running }), "{:?}", &s.notes[..4]);
            let fresh = s
                .notes
                .iter()
                .filter(|n| matches!(n, Note::Ticked { step, work, frames: 2, .. } if *step > 0 && work > step))
                .count();
            assert_eq!(
                fresh as u32, ticks,
                "{rel}: every tick stepped on a fresh frame, timed, its sensor frame and its Tick decoded"
            );
        }
    }
}

fn frame<M: serde::Serialize>(msg: &M, seq: &mut u32) -> Vec<u8> {
    let mut out = vec![0u8; MAX_FRAME];
    let n = encode(*seq, msg, &mut out).unwrap();
    *seq += 1;
    out.truncate(n);
    out
}

fn feed<C>(c: &mut TestCore<C>, bytes: &[u8]) -> Vec<u8>
where
    C: Controller,
    C::Params: serde::de::DeserializeOwned,
    C::Sensors: serde::de::DeserializeOwned,
    C::Command: serde::Serialize,
{
    let mut out = Vec::new();
    for &b in bytes {
        c.byte(b, &mut Sink(&mut out));
    }
    out
}

fn commands(bytes: &[u8]) -> Vec<Command> {
    let mut d = Decoder::new(SeqPolicy::Any);
    let mut out = Vec::new();
    let mut rest = bytes;
    while !rest.is_empty() {
        let (used, msg) = d.feed::<FromRobot<Command>>(rest);
        rest = &rest[used..];
        if let Some(Ok(f)) = msg {
            if let FromRobot::Command(c) = f.msg {
                out.push(c);
            }
        }
    }
    out
}

/// Timer-driven: the board's timer calls `period`; the newest sensor frame is stepped on, a period
/// without one holds it (`Holding`), and past `hold_ticks` the robot brakes (`LinkLost`, line down).
/// A watchdog that fired is reported at the next period.
#[test]
fn timer_driven_periods_use_the_newest_frame_then_hold_then_brake() {
    let sc = scenario("mobile/a1-follower-manoeuvres-1khz.toml");
    let (mut c, seen) = core(Follower::new());
    let mut seq = 0;
    let cfg = Configure { control_rate_hz: sc.sim.control_rate_hz as f32, hold_ticks: 3, params: sc.follower };
    let replies = feed(&mut c, &frame(&ToRobot::<_, tacit_controllers::FollowerSensors>::Configure(cfg), &mut seq));
    assert_eq!(commands(&replies)[0].status.mode, Mode::Ready);
    assert_eq!(c.control_rate_hz(), Some(1000.0), "the period timer's rate");
    let mut s = tacit_controllers::FollowerSensors { force_n: sc.follower.force_desired_n + 0.5, ..Default::default() };
    let mut out = Vec::new();
    // Two sensor frames arrive before the first period: the newer one is used.
    for f in [0.1f32, 0.2] {
        s.force_n = sc.follower.force_desired_n + f;
        assert!(feed(&mut c, &frame(&ToRobot::<tacit_controllers::FollowerParams, _>::Sensors(s), &mut seq)).is_empty());
    }
    c.period(&mut Sink(&mut out), false);
    let first = commands(&out);
    assert_eq!(first.len(), 1);
    // Its work counts both decodes, and says so.
    assert!(
        seen.borrow().notes.iter().any(|n| matches!(n, Note::Ticked { frames: 2, work, .. } if *work > 0)),
        "{:?}",
        seen.borrow().notes
    );
    assert_eq!(first[0].status.mode, Mode::Running);
    assert!(seen.borrow().line, "a period that ran the law raises the line");
    // The same step in lockstep, on the newer frame only, gives the same command.
    let mut lock = Follower::new();
    lock.configure(&cfg).unwrap();
    assert_eq!(lock.step(&s).u_mps, first[0].u_mps);
    // No more frames: 3 held periods (one `Holding` note), then LinkLost.
    seen.borrow_mut().fire_next = 1;
    for _ in 0..4 {
        c.period(&mut Sink(&mut out), false);
    }
    let cmds = commands(&out);
    assert_eq!(cmds.len(), 5);
    assert!(cmds[1..4].iter().all(|c| c.status.mode == Mode::Running));
    assert_eq!(cmds[4].status.mode, Mode::LinkLost);
    assert_eq!((cmds[4].u_mps, cmds[4].r_radps), (0.0, 0.0));
    let s = seen.borrow();
    assert!(!s.line, "LinkLost drops the line");
    assert_eq!(s.notes.iter().filter(|n| **n == Note::Holding).count(), 1);
    assert!(s.notes.contains(&Note::LinkLost));
    assert!(s.notes.contains(&Note::WatchdogFired { timeout_ms: 100, line_was_high: true }));
    assert_eq!(s.kicks, 5);
}

/// Garbage, an oversized frame and a refused Configure: each answered (a `Rejected` reply, or the
/// refused status), counted, noted, and none raises the line.
#[test]
fn bad_frames_are_answered_and_never_raise_the_line() {
    let sc = scenario("mobile/a1-follower-manoeuvres-1khz.toml");
    let (mut c, seen) = core(Follower::new());
    let mut seq = 0;
    let junk = feed(&mut c, &[0x55, 0x13, 0x77, 0x00]);
    assert!(!junk.is_empty(), "garbage is answered with a Rejected reply");
    let mut long = vec![0x42u8; MAX_FRAME + 10];
    assert!(feed(&mut c, &long).is_empty(), "no answer before the frame ends");
    long.truncate(1);
    long[0] = 0;
    assert!(!feed(&mut c, &long).is_empty(), "an oversized frame is answered at its delimiter");
    let mut bad = sc.follower;
    bad.k_f_mps = f32::NAN;
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: bad };
    let r = feed(&mut c, &frame(&ToRobot::<_, tacit_controllers::FollowerSensors>::Configure(cfg), &mut seq));
    let refused = Decoder::new(SeqPolicy::Any).feed::<FromRobot<Command>>(&r).1.expect("an answer").expect("a frame");
    assert!(
        matches!(refused.msg, FromRobot::Refused(x) if x.param() == "k_f_mps" && x.mode == Mode::Unconfigured),
        "{:?}",
        refused.msg
    );
    assert_eq!(c.control_rate_hz(), None, "a refused Configure sets no rate");
    let s = seen.borrow();
    assert!(!s.line && s.line_raised == 0 && s.started == 0);
    assert!(s.notes.iter().any(|n| matches!(n, Note::Refused(_))));
    let rejected = s.notes.iter().filter(|n| matches!(n, Note::Rejected { .. })).count();
    assert!(rejected >= 2, "{:?}", s.notes);
    assert_eq!(c.endpoint().frame_errors() as usize, rejected);
}

/// A link that serves a script a few bytes a read (as a semihosting read hands over what has
/// arrived), keeps what is written, and ends the endless loop with a panic once the script is out.
struct Scripted {
    script: Vec<u8>,
    pos: usize,
    chunk: usize,
    written: Rc<RefCell<Vec<u8>>>,
}
impl embedded_io::ErrorType for Scripted {
    type Error = Infallible;
}
impl embedded_io::Read for Scripted {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, Infallible> {
        let rest = &self.script[self.pos..];
        if rest.is_empty() {
            std::panic::panic_any(ScriptDone);
        }
        let n = rest.len().min(self.chunk).min(buf.len());
        buf[..n].copy_from_slice(&rest[..n]);
        self.pos += n;
        Ok(n)
    }
}
impl embedded_io::Write for Scripted {
    fn write(&mut self, buf: &[u8]) -> Result<usize, Infallible> {
        self.written.borrow_mut().extend_from_slice(buf);
        Ok(buf.len())
    }
    fn flush(&mut self) -> Result<(), Infallible> {
        Ok(())
    }
}
struct ScriptDone;

/// The chunked lockstep loop (the semihosting images') answers a session with bad frames in it
/// exactly as the same bytes fed one at a time do, whatever the chunks: reads shorter than, equal
/// to and longer than the loop's buffer, and frames split across reads.
#[test]
fn the_chunked_lockstep_loop_answers_as_byte_by_byte() {
    use tacit_controllers::{FollowerParams, FollowerSensors};
    type Msg = ToRobot<FollowerParams, FollowerSensors>;
    let sc = scenario("mobile/a1-follower-manoeuvres-1khz.toml");
    let mut seq = 0;
    let mut script =
        frame(&Msg::Configure(Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower }), &mut seq);
    for i in 0..40 {
        let s = FollowerSensors { force_n: 10.0 + i as f32, torque_nm: 0.1 * i as f32, ..Default::default() };
        script.extend(frame(&Msg::Sensors(s), &mut seq));
        if i == 17 {
            script.extend([0x13, 0x37, 0x00]);
        }
        script.push(0);
        script.extend(frame(&Msg::Tick, &mut seq));
    }
    let (mut reference, _) = core(Follower::new());
    let want = feed(&mut reference, &script);
    assert!(commands(&want).len() >= 40, "the session is answered");
    for chunk in [1, 5, 16, 17, 64, 4096] {
        let written = Rc::new(RefCell::new(Vec::new()));
        let link = Scripted { script: script.clone(), pos: 0, chunk, written: written.clone() };
        let (c, _) = core(Follower::new());
        let run = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| c.run_lockstep_chunked::<_, 16>(link)));
        assert!(run.is_err_and(|e| e.is::<ScriptDone>()), "the loop ends only when the script does");
        assert!(*written.borrow() == want, "reads of {chunk} bytes: the replies differ from byte-by-byte feeding");
    }
}

/// The watchdog's timeout follows the configured period: three periods, never under 100 ms, so at
/// every rate a controller accepts (1 Hz to the image's maximum) a loop that keeps its rate keeps the
/// line up. (At 5 Hz the old fixed 100 ms dropped the line between every two periods.)
#[test]
fn the_watchdog_timeout_follows_the_configured_rate() {
    use tacit_firmware_core::{watchdog_timeout_ms, WATCHDOG_FLOOR_MS, WATCHDOG_PERIODS};
    for (hz, ms) in [(20_000.0, 100), (1000.0, 100), (30.0, 100), (20.0, 150), (5.0, 600), (1.0, 3000), (0.7, 4286)] {
        assert_eq!(watchdog_timeout_ms(hz), ms, "{hz} Hz");
    }
    for hz in [f32::NAN, 0.0, -5.0, f32::INFINITY] {
        assert_eq!(watchdog_timeout_ms(hz), WATCHDOG_FLOOR_MS, "{hz}");
    }
    // Every accepted rate: the timeout covers WATCHDOG_PERIODS periods.
    for k in 0..200 {
        let hz = 1.0 * 1.05f32.powi(k);
        let ms = watchdog_timeout_ms(hz);
        assert!(
            ms as f32 >= WATCHDOG_PERIODS as f32 * 1000.0 / hz - 1e-3 && ms >= WATCHDOG_FLOOR_MS,
            "{hz} Hz: {ms} ms"
        );
    }
    let sc = scenario("mobile/a1-follower-manoeuvres-1khz.toml");
    for (hz, want) in [(5.0f32, 600), (1000.0, 100)] {
        let (mut c, seen) = core(Follower::new());
        let cfg = Configure { control_rate_hz: hz, hold_ticks: 3, params: sc.follower };
        let mut seq = 0;
        feed(&mut c, &frame(&ToRobot::<_, tacit_controllers::FollowerSensors>::Configure(cfg), &mut seq));
        assert_eq!((seen.borrow().started, seen.borrow().timeout_ms), (1, want), "{hz} Hz");
    }
}

/// A board's stated maximum rate: a `Configure` above it is refused by name with the limit, and the
/// configuration in force stays (its rate, its watchdog); at the limit it is accepted.
#[test]
fn a_rate_above_the_images_maximum_is_refused_and_the_old_configuration_stays() {
    use tacit_controllers::config::Reason;
    let sc = scenario("mobile/a1-follower-manoeuvres-1khz.toml");
    let seen = Shared::default();
    let mut c = Core::new(Follower::new(), Pin(seen.clone()), Dog(seen.clone()), Counter, Notes(seen.clone()))
        .with_max_rate_hz(2000.0);
    let mut seq = 0;
    let mut cfg = Configure { control_rate_hz: 2000.0, hold_ticks: 3, params: sc.follower };
    feed(&mut c, &frame(&ToRobot::<_, tacit_controllers::FollowerSensors>::Configure(cfg), &mut seq));
    assert_eq!(c.control_rate_hz(), Some(2000.0), "at the limit: accepted");
    cfg.control_rate_hz = 5000.0;
    feed(&mut c, &frame(&ToRobot::<_, tacit_controllers::FollowerSensors>::Configure(cfg), &mut seq));
    assert_eq!(c.control_rate_hz(), Some(2000.0), "above it: refused, the rate in force stays");
    let s = seen.borrow();
    let refused: Vec<_> =
        s.notes.iter().filter_map(|n| if let Note::Refused(e) = n { Some(*e) } else { None }).collect();
    assert_eq!(refused.len(), 1, "{:?}", s.notes);
    assert_eq!(refused[0].param, "control_rate_hz");
    assert_eq!(refused[0].reason, Reason::AboveImageRate { max_hz: 2000.0 });
    assert_eq!(refused[0].to_string(), "`control_rate_hz` must be ≤ 2000 Hz, the most this image sustains");
    assert_eq!(s.started, 1, "the refused Configure did not restart the watchdog");
}

/// A period the board reports as overrun carries `OVERRUN` (and only that one); a run of them is
/// noted once; the law still runs (the command is the same as without the flag).
#[test]
fn an_overrun_period_is_flagged_in_the_status_word() {
    use tacit_controllers::flags;
    let sc = scenario("mobile/a1-follower-manoeuvres-1khz.toml");
    let (mut c, seen) = core(Follower::new());
    let mut seq = 0;
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 10, params: sc.follower };
    feed(&mut c, &frame(&ToRobot::<_, tacit_controllers::FollowerSensors>::Configure(cfg), &mut seq));
    let s = tacit_controllers::FollowerSensors { force_n: sc.follower.force_desired_n + 0.5, ..Default::default() };
    let mut out = Vec::new();
    for overrun in [false, true, true, false, true] {
        feed(&mut c, &frame(&ToRobot::<tacit_controllers::FollowerParams, _>::Sensors(s), &mut seq));
        c.period(&mut Sink(&mut out), overrun);
    }
    let cmds = commands(&out);
    let marked: Vec<bool> = cmds.iter().map(|c| c.status.flags & flags::OVERRUN != 0).collect();
    assert_eq!(marked, [false, true, true, false, true]);
    assert!(cmds.iter().all(|c| c.status.mode == Mode::Running && c.status.flags & flags::STALE == 0));
    assert_eq!(seen.borrow().notes.iter().filter(|n| **n == Note::Overrun).count(), 2, "one note per run of overruns");
}
