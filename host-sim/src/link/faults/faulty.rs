//! The faulty link: a robot's link wrapped so that its sensor frames, bytes and commands suffer the robot's `[faults]`, each one counted and every draw seeded.

use super::*;

/// What the faults did to one robot's link, counted.
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct FaultCounts {
    pub sensor_frames_dropped: u64,
    pub sensor_frames_silenced: u64,
    pub sensor_frames_damaged: u64,
    pub commands_dropped: u64,
}

/// Shared counters (the link and its wire both count).
pub type Counts = Rc<RefCell<FaultCounts>>;

/// A stream seeded from the scenario's seed, the robot and a purpose.
fn stream(seed: u64, robot: u64, purpose: u64) -> Pcg64 {
    Pcg64::seed_from_u64(seed ^ robot.wrapping_mul(0x9E37_79B9_7F4A_7C15) ^ purpose.wrapping_mul(0xBF58_476D_1CE4_E5B9))
}

/// A faulty wire for a byte link: bit flips and inserted garbage, counting damaged frames.
pub fn wire(f: &RobotFaults, seed: u64, robot: u64, counts: Counts) -> Option<Wire> {
    if f.bit_flip_per_byte <= 0.0 && f.garbage_per_frame <= 0.0 {
        return None;
    }
    let (flip, garbage) = (f.bit_flip_per_byte, f.garbage_per_frame);
    let mut rng = stream(seed, robot, 3);
    Some(Box::new(move |bytes: &mut Vec<u8>| {
        let mut damaged = false;
        for b in bytes.iter_mut() {
            if rng.random::<f64>() < flip {
                *b ^= 1 << rng.random_range(0..8);
                damaged = true;
            }
        }
        if rng.random::<f64>() < garbage {
            let at = rng.random_range(0..=bytes.len());
            let n = rng.random_range(1..=8);
            let junk: Vec<u8> = (0..n).map(|_| rng.random()).collect();
            bytes.splice(at..at, junk);
            damaged = true;
        }
        if damaged {
            counts.borrow_mut().sensor_frames_damaged += 1;
        }
    }))
}

/// Per-channel state of a sensor fault.
#[derive(Clone, Debug)]
struct ChannelState {
    index: usize,
    fault: SensorFault,
    /// e^(−2π·bandwidth·dt) of band-limited noise, computed once.
    pole: Option<f64>,
    colored: f64,
    frozen: Option<f32>,
}

/// A robot link with faults between the simulator and the robot.
pub struct FaultyLink<C: Controller> {
    inner: Box<dyn RobotLink<C>>,
    f: RobotFaults,
    channels: Vec<ChannelState>,
    noise: Pcg64,
    drops: Pcg64,
    dt: f64,
    tick: u64,
    sensors: VecDeque<C::Sensors>,
    commands: VecDeque<C::Command>,
    last_command: Option<C::Command>,
    burst_left: u32,
    counts: Counts,
}

impl<C: Controller> FaultyLink<C>
where
    C::Sensors: Channels,
{
    /// Wraps `inner` with `f`, seeded from `seed` and `robot` (0 leader, 1 follower).
    pub fn new(
        inner: Box<dyn RobotLink<C>>,
        f: &RobotFaults,
        seed: u64,
        robot: u64,
        rate_hz: f64,
        counts: Counts,
    ) -> Self {
        let names = C::Sensors::names();
        let channels = f
            .sensor
            .iter()
            .filter_map(|s| {
                let index = names.iter().position(|n| *n == s.channel)?;
                let pole = s.noise_bandwidth_hz.map(|bw| (-std::f64::consts::TAU * bw * (1.0 / rate_hz)).exp());
                Some(ChannelState { index, fault: s.clone(), pole, colored: 0.0, frozen: None })
            })
            .collect();
        FaultyLink {
            inner,
            f: f.clone(),
            channels,
            noise: stream(seed, robot, 1),
            drops: stream(seed, robot, 2),
            dt: 1.0 / rate_hz,
            tick: 0,
            sensors: VecDeque::new(),
            commands: VecDeque::new(),
            last_command: None,
            burst_left: 0,
            counts,
        }
    }

    fn corrupt(&mut self, clean: &C::Sensors, t: f64) -> C::Sensors {
        let mut s = *clean;
        for ch in &mut self.channels {
            let f = &ch.fault;
            // A channel without noise draws nothing from the noise stream.
            let noise = if f.noise_sigma == 0.0 {
                0.0
            } else {
                let white: f64 = StandardNormal.sample(&mut self.noise);
                match ch.pole {
                    None => f.noise_sigma * white,
                    Some(a) => {
                        // y_k = a y_{k−1} + √(1 − a²) σ w_k: stationary σ, cutoff at the bandwidth.
                        ch.colored = a * ch.colored + (1.0 - a * a).sqrt() * f.noise_sigma * white;
                        ch.colored
                    }
                }
            };
            let mut v = s.get(ch.index) as f64 + f.bias + f.drift_per_s * t + noise;
            if let (Some(bits), Some([lo, hi])) = (f.adc_bits, f.adc_range) {
                let step = (hi - lo) / ((1u64 << bits) - 1) as f64;
                v = lo + ((v.clamp(lo, hi) - lo) / step).round() * step;
            }
            let stuck = f.stuck_from_s.is_some_and(|a| t >= a) && f.stuck_until_s.is_none_or(|b| t < b);
            let out = if stuck { *ch.frozen.get_or_insert(v as f32) } else { v as f32 };
            if !stuck {
                ch.frozen = None;
            }
            s.set(ch.index, out);
        }
        s
    }
}

impl<C: Controller> RobotLink<C> for FaultyLink<C>
where
    C::Sensors: Channels,
{
    fn configure(&mut self, cfg: &Configure<C::Params>) -> Result<(), LinkError> {
        self.inner.configure(cfg)
    }

    fn send(&mut self, sensors: &C::Sensors) -> Result<(), LinkError> {
        let t = self.tick as f64 * self.dt;
        self.tick += 1;
        let s = self.corrupt(sensors, t);
        self.sensors.push_back(s);
        if self.sensors.len() <= self.f.latency_ticks as usize {
            // Nothing has come through the delay line yet.
            return Ok(());
        }
        let Some(s) = self.sensors.pop_front() else { return Ok(()) };
        if self.f.silent_s.iter().any(|[a, b]| t >= *a && t < *b) {
            self.counts.borrow_mut().sensor_frames_silenced += 1;
            return Ok(());
        }
        if self.burst_left == 0 && self.f.drop_probability > 0.0 && self.drops.random::<f64>() < self.f.drop_probability
        {
            self.burst_left = self.f.drop_burst_ticks;
        }
        if self.burst_left > 0 {
            self.burst_left -= 1;
            self.counts.borrow_mut().sensor_frames_dropped += 1;
            return Ok(());
        }
        self.inner.send(&s)
    }

    fn receive(&mut self) -> Result<C::Command, LinkError> {
        let c = self.inner.receive()?;
        self.commands.push_back(c);
        let arrived =
            if self.commands.len() > self.f.command_latency_ticks as usize { self.commands.pop_front() } else { None };
        let lost =
            self.f.command_drop_probability > 0.0 && self.drops.random::<f64>() < self.f.command_drop_probability;
        match arrived {
            Some(c) if !lost => {
                self.last_command = Some(c);
                Ok(c)
            }
            _ => {
                if arrived.is_some() {
                    self.counts.borrow_mut().commands_dropped += 1;
                }
                // The actuators keep the last command they received (zero before the first).
                Ok(self.last_command.unwrap_or_else(|| {
                    <C::Command as tacit_controllers::Reply>::idle(tacit_controllers::Mode::Ready, 0)
                }))
            }
        }
    }
}

/// `inner` with robot `robot`'s faults (0 leader, 1 follower), if it has any.
pub fn wrap<C: Controller + 'static>(
    inner: Box<dyn RobotLink<C>>,
    faults: Option<&Faults>,
    robot: u64,
    rate_hz: f64,
    counts: &Counts,
) -> Box<dyn RobotLink<C>>
where
    C::Sensors: Channels,
{
    match faults {
        Some(f) => {
            let rf = if robot == 0 { &f.leader } else { &f.follower };
            if rf.is_clean() {
                inner
            } else {
                Box::new(FaultyLink::new(inner, rf, f.seed, robot, rate_hz, counts.clone()))
            }
        }
        None => inner,
    }
}
