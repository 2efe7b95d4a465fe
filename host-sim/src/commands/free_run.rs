//! `tacit free-run`: Scenario A against the timer-driven images in QEMU, free-running: each robot's
//! timer clocks its law, the host paces the plant in real time (one period of plant per period of
//! wall clock) and sends a sensor frame every period, and the plant always holds the newest command
//! that has arrived. Not deterministic: what it reports is the loop's timing (the commands' jitter,
//! the sensor frames' age) and what the claims make of it.

use crate::link::faults::{Faults, RobotFaults};
use crate::link::free::{FreeRunning, Timing};
use crate::link::qemu::QemuOptions;
use crate::mobile::metrics::Metrics;
use crate::output::claim::Claim;
use crate::{Scenario, Simulation};
use anyhow::Result;
use std::time::{Duration, Instant};
use tacit_controllers::{Follower, Leader};

/// What a free-running run gave.
#[derive(Clone, Debug, serde::Serialize)]
pub struct FreeRun {
    pub ticks: u64,
    pub wall_s: f64,
    /// Host periods that started late (the host's own step overran its period).
    pub late_periods: u64,
    pub leader: Timing,
    pub follower: Timing,
    /// Scenario A's claims on this run (informative: the timing is the host's and QEMU's).
    pub claims: Vec<Claim>,
    /// The file's sensor faults that were applied (its latency and drops never are).
    pub sensor_faults: Option<Faults>,
}

/// `f` with only its sensor-value faults: no simulated latency, drops, silences or byte damage.
pub fn sensor_faults_only(f: &Faults) -> Faults {
    let keep = |r: &RobotFaults| RobotFaults { sensor: r.sensor.clone(), ..RobotFaults::default() };
    Faults { seed: f.seed, leader: keep(&f.leader), follower: keep(&f.follower) }
}

/// Where `cargo xtask firmware` puts the timer-driven images.
pub fn default_images() -> std::path::PathBuf {
    crate::input::checkout_dir()
        .unwrap_or_else(|| std::path::PathBuf::from("."))
        .join("boards/mps2-an386/target/timer/thumbv7em-none-eabihf/release")
}

/// The ticks a free run of `sc` for `seconds` has: `seconds` (at most the file's duration) at its rate.
pub fn ticks(sc: &Scenario, seconds: f64) -> u64 {
    (sc.sim.duration_s.min(seconds) * sc.sim.control_rate_hz).round() as u64
}

/// Refuses a free run that cannot be judged or started, before anything starts: fewer than one
/// control tick (nothing would be measured or judged), or an images folder that is not there.
pub fn check(sc: &Scenario, seconds: f64, qemu: &QemuOptions) -> Result<()> {
    if ticks(sc, seconds) == 0 {
        return Err(crate::exit::BadInput(format!(
            "--seconds {} at {} Hz is shorter than one control period ({} s): the run would have no tick, and no \
             claim could be evaluated",
            crate::input::num(seconds),
            sc.sim.control_rate_hz,
            crate::input::num(1.0 / sc.sim.control_rate_hz)
        ))
        .into());
    }
    for p in qemu.serial.ports() {
        if !p.exists() {
            return Err(crate::exit::BadInput(format!(
                "serial port {} not found (is the board plugged in? `ls /dev/ttyACM*`)",
                p.display()
            ))
            .into());
        }
    }
    qemu.serial.check_followers(1)?;
    let on_qemu = qemu.serial.leader.is_none() || qemu.serial.followers.is_empty();
    if on_qemu && !qemu.images.is_dir() {
        return Err(crate::exit::BadInput(format!(
            "the timer-driven images' folder {} is not found; build them with `cargo xtask firmware` (or give --images)",
            qemu.images.display()
        ))
        .into());
    }
    Ok(())
}

/// Why a free run failed: it ran no tick (nothing judged), or a claim did not hold.
pub fn failures(r: &FreeRun) -> Vec<String> {
    if r.ticks == 0 {
        return vec!["the run ran 0 ticks: no claim is evaluated".into()];
    }
    crate::output::claim::failures(&r.claims)
}

/// What a free-running link observes, shared.
type Seen = std::rc::Rc<std::cell::RefCell<crate::link::free::Observed>>;

/// `robot`'s timer-driven image: on its board when `--port` gave it one (`qemu.serial`), else
/// `image` in QEMU.
fn free_link<C>(
    qemu: &QemuOptions,
    image: &'static str,
    robot: &'static str,
) -> Result<(Box<dyn crate::link::RobotLink<C>>, Seen), crate::link::LinkError>
where
    C: tacit_controllers::Controller + 'static,
    C::Params: serde::Serialize + Clone,
    C::Sensors: serde::Serialize + Copy,
    C::Command: serde::de::DeserializeOwned,
{
    Ok(match qemu.serial.port_of(robot) {
        Some(port) => {
            let f = FreeRunning::<C, _>::on_port(&qemu.serial, port, robot)?;
            let seen = f.observed();
            (Box::new(f), seen)
        }
        None => {
            let f = FreeRunning::<C>::spawn(qemu, image, robot)?;
            let seen = f.observed();
            (Box::new(f), seen)
        }
    })
}

/// Where each robot's timer-driven image runs, as summary.json's `link` says it.
pub fn describe_link(qemu: &QemuOptions) -> String {
    let on = |robot: &str| match qemu.serial.port_of(robot) {
        Some(p) => format!("{robot} on serial {}", p.display()),
        None => format!("{robot} in qemu"),
    };
    format!("timer-driven (free-running): {}, {}", on("leader"), on("follower"))
}

/// Runs `sc` free-running for `seconds` (at most its duration); a run of no tick is refused
/// ([`check`]).
pub fn run(sc: &Scenario, qemu: &QemuOptions, seconds: f64) -> Result<FreeRun> {
    if ticks(sc, seconds) == 0 {
        return Err(crate::exit::BadInput(format!(
            "{} s at {} Hz is shorter than one control period: the run would have no tick",
            crate::input::num(seconds),
            sc.sim.control_rate_hz
        ))
        .into());
    }
    let mut sc = sc.clone();
    sc.sim.duration_s = sc.sim.duration_s.min(seconds);
    let (leader, lo) = free_link::<Leader>(qemu, "leader-timer", "leader")?;
    let (follower, fo) = free_link::<Follower>(qemu, "follower-timer", "follower")?;
    // The file's sensor faults (noise, bias, …) apply; its latency and drops do not: here the link's
    // own timing is the latency, and it is what this run measures.
    let faults = sc.faults.as_ref().map(sensor_faults_only);
    let counts = crate::link::faults::Counts::default();
    let rate = sc.sim.control_rate_hz;
    let leader = crate::link::faults::wrap(leader, faults.as_ref(), 0, rate, &counts);
    let follower = crate::link::faults::wrap(follower, faults.as_ref(), 1, rate, &counts);
    let mut sim = Simulation::with_links(&sc, leader, follower)?;
    let mut metrics = Metrics::new(&sc);
    let period = Duration::from_secs_f64(1.0 / sc.sim.control_rate_hz);
    let start = Instant::now();
    let mut late = 0;
    let mut ticks = 0u64;
    loop {
        let deadline = start + period.mul_f64(ticks as f64);
        let now = Instant::now();
        if deadline > now {
            std::thread::sleep(deadline - now);
        } else if now - deadline > period {
            late += 1;
        }
        let Some(r) = sim.step()? else { break };
        metrics.add(r);
        ticks += 1;
    }
    if let Some(last) = sim.last_record() {
        metrics.finish(last);
    }
    let claims = crate::mobile::claims::all(&sc, &metrics);
    let (leader, follower) = (lo.borrow().timing(), fo.borrow().timing());
    Ok(FreeRun {
        ticks,
        wall_s: start.elapsed().as_secs_f64(),
        late_periods: late,
        leader,
        follower,
        claims,
        sensor_faults: faults,
    })
}

/// The report, one line per robot.
pub fn describe(r: &FreeRun, rate_hz: f64) -> String {
    let period_ms = 1e3 / rate_hz;
    let line = |name: &str, t: &Timing| {
        format!(
            "  {name}: {} commands ({} fresh, {} on a held frame, {} link lost, {} flagged OVERRUN), {} periods without one; \
             interval {:.3}–{:.3} ms (jitter {:.3} ms, period {period_ms:.3} ms); sensor age {:.3} / {:.3} / {:.3} ms \
             (min / median / max); {} frames withheld ({} already unread); {} undecoded reply frames",
            t.commands,
            t.fresh,
            t.held,
            t.link_lost,
            t.overrun,
            t.periods_without_command,
            t.min_interval_ms,
            t.max_interval_ms,
            t.max_interval_ms - t.min_interval_ms,
            t.min_age_ms,
            t.median_age_ms,
            t.max_age_ms,
            t.withheld_frames,
            crate::link::free::IN_FLIGHT,
            t.undecoded_frames
        )
    };
    let mut s = format!(
        "{} ticks in {:.2} s of wall clock, {} late host periods\n{}\n{}",
        r.ticks,
        r.wall_s,
        r.late_periods,
        line("leader", &r.leader),
        line("follower", &r.follower)
    );
    match &r.sensor_faults {
        Some(f) if !(f.leader.is_clean() && f.follower.is_clean()) => s.push_str(
            "\n  the file's sensor faults were applied (noise, bias, …); its simulated latency and drops were not: \
             the link's own timing stands in for them",
        ),
        Some(_) => s.push_str(
            "\n  the file's [faults] hold no sensor faults; its simulated latency and drops were not applied",
        ),
        None => {}
    }
    for c in &r.claims {
        s.push_str(&format!("\n  [{}] {}: {}", if c.holds { "holds" } else { "FAILS" }, c.text, c.measured));
    }
    s
}
