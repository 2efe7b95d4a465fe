//! Fault injection: what real sensors and links do to clean signals, configured under `[faults]` in
//! a scenario file and seeded, so that every faulty run is reproducible bit for bit.
//!
//! Per robot (`[faults.leader]`, `[faults.follower]`):
//! - per sensor channel (`[[faults.follower.sensor]]`, `channel = "force_n"`): white or band-limited
//!   noise, bias and drift, an ADC's quantisation and clipping, and a stuck interval;
//! - on its link: sensor frames delayed by N ticks, dropped with a probability and in bursts, in
//!   silent intervals, and their bytes damaged (bit flips, inserted garbage: byte links only);
//!   command frames delayed or dropped on the way back (the actuator then keeps the last command).
//!
//! The robot's answer to a missing frame is its own (see `tacit_controllers::protocol::endpoint`).

mod faulty;

pub use faulty::*;

use crate::input::{invalid, num, ScenarioError};
use crate::link::{LinkError, RobotLink, Wire};
use rand::{Rng, SeedableRng};
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64;
use serde::{Deserialize, Serialize};
use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;
use tacit_controllers::{Configure, Controller};

/// `[faults]`.
#[derive(Clone, Debug, Default, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Faults {
    /// Seeds every random draw (each robot and each fault gets its own stream).
    pub seed: u64,
    #[serde(default)]
    pub leader: RobotFaults,
    #[serde(default)]
    pub follower: RobotFaults,
}

/// The faults of one robot's sensors and link.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct RobotFaults {
    pub sensor: Vec<SensorFault>,
    /// Sensor frames reach the robot this many ticks late.
    pub latency_ticks: u32,
    /// Commands reach the actuators this many ticks late.
    pub command_latency_ticks: u32,
    /// Probability that a sensor frame starts a drop.
    pub drop_probability: f64,
    /// Consecutive sensor frames lost per drop (bursts).
    pub drop_burst_ticks: u32,
    /// Probability that a command frame is lost (the actuators keep the previous command).
    pub command_drop_probability: f64,
    /// Intervals [from, until) in seconds in which no sensor frame reaches the robot.
    pub silent_s: Vec<[f64; 2]>,
    /// Probability that a byte of a sensor frame gets one bit flipped (byte links only).
    pub bit_flip_per_byte: f64,
    /// Probability that garbage (1–8 random bytes, zeros included) is inserted into a sensor frame.
    pub garbage_per_frame: f64,
}

impl Default for RobotFaults {
    fn default() -> Self {
        RobotFaults {
            sensor: Vec::new(),
            latency_ticks: 0,
            command_latency_ticks: 0,
            drop_probability: 0.0,
            drop_burst_ticks: 1,
            command_drop_probability: 0.0,
            silent_s: Vec::new(),
            bit_flip_per_byte: 0.0,
            garbage_per_frame: 0.0,
        }
    }
}

/// The faults of one sensor channel, applied in this order: bias + drift·t + noise, then the ADC,
/// then a stuck interval (which freezes the reported value).
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct SensorFault {
    /// A field of the robot's sensor frame, e.g. `force_n`, `phi_l_rad`, `q3`, `wrench_x`.
    pub channel: String,
    /// Standard deviation of the noise (channel units).
    #[serde(default)]
    pub noise_sigma: f64,
    /// Band-limited noise: first-order low-pass of white noise with this cutoff (Hz), same σ.
    /// Absent: white noise, independent every tick.
    pub noise_bandwidth_hz: Option<f64>,
    #[serde(default)]
    pub bias: f64,
    /// Bias growth (channel units per second).
    #[serde(default)]
    pub drift_per_s: f64,
    /// An ADC of this many bits over `adc_range`: clipped to the range, rounded to its steps.
    pub adc_bits: Option<u32>,
    pub adc_range: Option<[f64; 2]>,
    /// The value freezes at this time (s)...
    pub stuck_from_s: Option<f64>,
    /// ...until this one (absent: to the end).
    pub stuck_until_s: Option<f64>,
}

impl SensorFault {
    /// No fault yet on `channel`: set the fields wanted.
    pub fn on(channel: &str) -> Self {
        SensorFault {
            channel: channel.into(),
            noise_sigma: 0.0,
            noise_bandwidth_hz: None,
            bias: 0.0,
            drift_per_s: 0.0,
            adc_bits: None,
            adc_range: None,
            stuck_from_s: None,
            stuck_until_s: None,
        }
    }
}

/// Named f32 channels of a sensor frame, for per-channel faults.
pub trait Channels: Copy {
    fn names() -> Vec<String>;
    fn get(&self, i: usize) -> f32;
    fn set(&mut self, i: usize, v: f32);
}

macro_rules! channels {
    ($t:ty: $($f:ident),+) => {
        impl Channels for $t {
            fn names() -> Vec<String> {
                vec![$(stringify!($f).to_string()),+]
            }
            fn get(&self, i: usize) -> f32 {
                [$(self.$f),+].get(i).copied().unwrap_or(f32::NAN)
            }
            fn set(&mut self, i: usize, v: f32) {
                let mut k = 0;
                $(
                    if k == i {
                        self.$f = v;
                    }
                    k += 1;
                )+
                let _ = k;
            }
        }
    };
}

channels!(tacit_controllers::FollowerSensors: force_n, torque_nm, odom_x_m, odom_y_m, odom_theta_rad);
channels!(tacit_controllers::LeaderSensors: x_m, y_m, theta_rad, phi_l_rad);
channels!(tacit_controllers::manip::one_d::ManipSensors: position_m, velocity_mps, force_n);

impl<const R: usize, const N: usize> Channels for tacit_controllers::manip::arms::ArmSensors<R, N> {
    fn names() -> Vec<String> {
        let suffix = if R == 3 { &["x", "y", "rz"][..] } else { &["x", "y", "z", "rx", "ry", "rz"][..] };
        (1..=N)
            .map(|j| format!("q{j}"))
            .chain((1..=N).map(|j| format!("qd{j}")))
            .chain(suffix.iter().map(|s| format!("wrench_{s}")))
            .collect()
    }
    fn get(&self, i: usize) -> f32 {
        if i < N {
            self.q[i]
        } else if i < 2 * N {
            self.qd[i - N]
        } else {
            self.wrench.get(i - 2 * N).copied().unwrap_or(f32::NAN)
        }
    }
    fn set(&mut self, i: usize, v: f32) {
        if i < N {
            self.q[i] = v;
        } else if i < 2 * N {
            self.qd[i - N] = v;
        } else if let Some(w) = self.wrench.get_mut(i - 2 * N) {
            *w = v;
        }
    }
}

fn probability(origin: &str, key: &str, p: f64) -> Result<(), ScenarioError> {
    if (0.0..=1.0).contains(&p) {
        Ok(())
    } else {
        Err(invalid(origin, key, format!("is {}; a probability lies in [0, 1]", num(p))))
    }
}

/// Refuses a fault's start time outside the run, [0, duration_s): before 0 it names no instant of
/// the run, and from duration_s on the fault would never act.
fn start_time(origin: &str, key: &str, t: f64, duration_s: f64) -> Result<(), ScenarioError> {
    if t.is_finite() && (0.0..duration_s).contains(&t) {
        return Ok(());
    }
    Err(invalid(
        origin,
        key,
        format!(
            "starts at {} s; a fault starts within the run, in [0, {}) s (sim.duration_s)",
            num(t),
            num(duration_s)
        ),
    ))
}

impl Faults {
    /// Refuses impossible fault parameters, naming the key; `rate_hz` is the control rate.
    pub fn validate<L: Channels, F: Channels>(&self, origin: &str, rate_hz: f64) -> Result<(), ScenarioError> {
        self.leader.validate::<L>(origin, "faults.leader", rate_hz)?;
        self.follower.validate::<F>(origin, "faults.follower", rate_hz)
    }

    /// Refuses a stuck interval or a silent interval that starts outside the run, [0, duration_s)
    /// (one that ends after the run is silent or stuck to the end).
    pub fn validate_times(&self, origin: &str, duration_s: f64) -> Result<(), ScenarioError> {
        for (at, f) in [("faults.leader", &self.leader), ("faults.follower", &self.follower)] {
            for (k, s) in f.sensor.iter().enumerate() {
                if let Some(t) = s.stuck_from_s {
                    start_time(origin, &format!("{at}.sensor[{k}].stuck_from_s"), t, duration_s)?;
                }
            }
            for (k, [a, _]) in f.silent_s.iter().enumerate() {
                start_time(origin, &format!("{at}.silent_s[{k}]"), *a, duration_s)?;
            }
        }
        Ok(())
    }

    /// Refuses byte damage on a link without bytes (`inproc`, the default), naming the first key
    /// that asks for it: the one refusal that depends on the link, shared by `tacit check` and
    /// `tacit run`.
    pub fn check_link(&self, origin: &str, link: crate::link::LinkKind) -> Result<(), ScenarioError> {
        if link != crate::link::LinkKind::InProc {
            return Ok(());
        }
        for (at, f) in [("faults.leader", &self.leader), ("faults.follower", &self.follower)] {
            for (key, v) in [("bit_flip_per_byte", f.bit_flip_per_byte), ("garbage_per_frame", f.garbage_per_frame)] {
                if v > 0.0 {
                    return Err(invalid(
                        origin,
                        &format!("{at}.{key}"),
                        format!(
                            "is {}, but byte damage needs a byte link and the link is inproc (the default); \
                             run with --link bytes or --link qemu",
                            num(v)
                        ),
                    ));
                }
            }
        }
        Ok(())
    }

    /// Whether any robot's link damages bytes (which needs a byte link).
    pub fn damages_bytes(&self) -> bool {
        [&self.leader, &self.follower].iter().any(|f| f.bit_flip_per_byte > 0.0 || f.garbage_per_frame > 0.0)
    }
}

impl RobotFaults {
    fn validate<S: Channels>(&self, origin: &str, at: &str, rate_hz: f64) -> Result<(), ScenarioError> {
        let names = S::names();
        for (k, s) in self.sensor.iter().enumerate() {
            let key = |f: &str| format!("{at}.sensor[{k}].{f}");
            if !names.contains(&s.channel) {
                return Err(invalid(
                    origin,
                    &key("channel"),
                    format!("`{}` is not one of {}", s.channel, names.join(", ")),
                ));
            }
            for (f, v) in [("noise_sigma", s.noise_sigma), ("bias", s.bias), ("drift_per_s", s.drift_per_s)] {
                if !v.is_finite() || (f == "noise_sigma" && v < 0.0) {
                    return Err(invalid(origin, &key(f), format!("is {}; it must be finite (and σ ≥ 0)", num(v))));
                }
            }
            if let Some(b) = s.noise_bandwidth_hz {
                if !(b > 0.0 && b < rate_hz / 2.0) {
                    return Err(invalid(
                        origin,
                        &key("noise_bandwidth_hz"),
                        format!("is {}; it must lie in (0, {}) Hz, below Nyquist", num(b), rate_hz / 2.0),
                    ));
                }
            }
            match (s.adc_bits, s.adc_range) {
                (None, None) => {}
                (Some(b), Some([lo, hi])) => {
                    if !(1..=24).contains(&b) {
                        return Err(invalid(origin, &key("adc_bits"), format!("is {b}; it must lie in [1, 24]")));
                    }
                    if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                        return Err(invalid(
                            origin,
                            &key("adc_range"),
                            format!("is [{}, {}]; it needs lo < hi", num(lo), num(hi)),
                        ));
                    }
                }
                _ => return Err(invalid(origin, &key("adc_bits"), "and adc_range come together".into())),
            }
            for (f, v) in [("stuck_from_s", s.stuck_from_s), ("stuck_until_s", s.stuck_until_s)] {
                if let Some(v) = v.filter(|v| !v.is_finite()) {
                    return Err(invalid(origin, &key(f), format!("is {v}; a time must be finite")));
                }
            }
            if s.stuck_until_s.is_some() && s.stuck_from_s.is_none() {
                return Err(invalid(
                    origin,
                    &key("stuck_until_s"),
                    "needs stuck_from_s, where the value freezes".into(),
                ));
            }
            if let (Some(a), Some(b)) = (s.stuck_from_s, s.stuck_until_s) {
                if b <= a {
                    return Err(invalid(origin, &key("stuck_until_s"), "must be after stuck_from_s".into()));
                }
            }
        }
        probability(origin, &format!("{at}.drop_probability"), self.drop_probability)?;
        probability(origin, &format!("{at}.command_drop_probability"), self.command_drop_probability)?;
        probability(origin, &format!("{at}.bit_flip_per_byte"), self.bit_flip_per_byte)?;
        probability(origin, &format!("{at}.garbage_per_frame"), self.garbage_per_frame)?;
        if self.drop_burst_ticks == 0 {
            return Err(invalid(origin, &format!("{at}.drop_burst_ticks"), "must be ≥ 1".into()));
        }
        for (k, [a, b]) in self.silent_s.iter().enumerate() {
            if !(a.is_finite() && b.is_finite() && a < b) {
                return Err(invalid(
                    origin,
                    &format!("{at}.silent_s[{k}]"),
                    format!("is [{}, {}]; it needs finite from < until", num(*a), num(*b)),
                ));
            }
        }
        Ok(())
    }

    /// Whether this robot has any fault at all.
    pub fn is_clean(&self) -> bool {
        *self == RobotFaults::default()
    }
}
