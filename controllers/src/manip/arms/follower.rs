//! The Scenario B follower in R coordinates: the estimator (3.18) with the exact derivative of
//! (3.19) per coordinate, or the labelled linear baseline, feeding the shared law.

use super::law::{finish, not_configured};
use super::{Arm, ArmCommand, ArmEstimator, ArmFollowerParams, ArmSensors, Work};
use crate::config::{self, ConfigError};
use crate::manip::one_d::{ppc_estimate, ESTIMATOR_GAIN_MAX};
use crate::manip::trajectory::Desired;
use crate::ppc::Performance;
use crate::protocol::controller::{tick_time, Configure, Controller, Reply};
use crate::protocol::status::{flags, Mode};
use nalgebra::SVector;

/// The Scenario B follower in R coordinates: estimates the leader's desired pose from its own motion.
#[derive(Clone, Debug)]
pub struct TransportFollower<const R: usize, const N: usize> {
    active: Option<(Arm<R, N>, ArmEstimator<R>)>,
    work: Option<Work<N>>,
    p_df: SVector<f32, R>,
    v_df: SVector<f32, R>,
    started: bool,
    tick: u32,
}

impl<const R: usize, const N: usize> TransportFollower<R, N> {
    /// A follower that waits for its configuration.
    pub const fn new() -> Self {
        TransportFollower {
            active: None,
            work: None,
            p_df: SVector::from_array_storage(nalgebra::ArrayStorage([[0.0; R]; 1])),
            v_df: SVector::from_array_storage(nalgebra::ArrayStorage([[0.0; R]; 1])),
            started: false,
            tick: 0,
        }
    }

    /// κ of the configured follower (e = κ(p_o − p_df)), or `None` before `configure`.
    pub fn kappa(&self) -> Option<f32> {
        self.active.as_ref().map(|(a, _)| a.kappa)
    }
}

impl<const R: usize, const N: usize> Default for TransportFollower<R, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const R: usize, const N: usize> Controller for TransportFollower<R, N> {
    type Params = ArmFollowerParams<R, N>;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Follower;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::schema::arm_task(R);
    const SCHEMA: u32 = crate::protocol::identity::schema::arm(crate::protocol::identity::Role::Follower, R, N);
    type Sensors = ArmSensors<R, N>;
    type Command = ArmCommand<R, N>;

    fn configure(&mut self, cfg: &Configure<Self::Params>) -> Result<(), ConfigError> {
        let arm = Arm::new(cfg.control_rate_hz, &cfg.params.arm)?;
        match cfg.params.estimator {
            ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, gain } => {
                for k in 0..R {
                    Performance { initial: rho0[k], steady: rho_inf[k], decay_per_s }.validate([
                        "estimator.rho0",
                        "estimator.rho_inf",
                        "estimator.decay_per_s",
                    ])?;
                    config::positive("estimator.gain", gain[k])?;
                    config::in_range("estimator.gain", gain[k], 0.0, ESTIMATOR_GAIN_MAX)?;
                }
            }
            ArmEstimator::Baseline { kp_per_s2, kv_per_s } => {
                config::positive("estimator.kp_per_s2", kp_per_s2)?;
                config::in_range("estimator.kp_per_s2", kp_per_s2, 0.0, ESTIMATOR_GAIN_MAX)?;
                config::positive("estimator.kv_per_s", kv_per_s)?;
                config::in_range("estimator.kv_per_s", kv_per_s, 0.0, ESTIMATOR_GAIN_MAX)?;
            }
        }
        self.active = Some((arm, cfg.params.estimator));
        self.work.get_or_insert_with(Work::new);
        self.p_df = SVector::zeros();
        self.v_df = SVector::zeros();
        self.started = false;
        self.tick = 0;
        Ok(())
    }

    /// After an outage the estimate is stale and the funnel has moved on: start both again from
    /// the object's pose, as at t = 0 (Assumption 3.1 holds again with e = 0).
    fn resume(&mut self) {
        self.started = false;
        self.tick = 0;
        self.v_df = SVector::zeros();
    }

    fn step(&mut self, s: &ArmSensors<R, N>) -> ArmCommand<R, N> {
        let Some((arm, est)) = self.active.as_ref() else { return not_configured() };
        let t = tick_time(self.tick, arm.dt);
        self.tick = self.tick.saturating_add(1);
        if !arm.sensors_ok(s) {
            return ArmCommand::idle(Mode::Fault, flags::SENSOR_FAULT);
        }
        let work = self.work.get_or_insert_with(Work::new);
        let (view, factored) = arm.kinematics(s, work);
        if !self.started {
            // p_df(0) = p_o(0): the follower knows where the object starts (§3.3).
            self.p_df = view.pose;
            self.started = true;
        }
        let e = (view.pose - self.p_df) * arm.kappa;
        let mut fl = 0;
        let mut margin = 1.0f32;
        let (v_df, a_df) = match *est {
            ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, gain } => {
                let decay = libm::expf(-decay_per_s * t);
                let mut v = SVector::<f32, R>::zeros();
                let mut a = SVector::<f32, R>::zeros();
                for k in 0..R {
                    let rho = (rho0[k] - rho_inf[k]) * decay + rho_inf[k];
                    let rho_dot = -decay_per_s * (rho0[k] - rho_inf[k]) * decay;
                    let (vk, ak, xi, f) = ppc_estimate(gain[k], arm.kappa, e[k], view.twist[k], rho, rho_dot);
                    v[k] = vk;
                    a[k] = ak;
                    fl |= f;
                    margin = margin.min(1.0 - xi.abs());
                }
                (v, a)
            }
            ArmEstimator::Baseline { kp_per_s2, kv_per_s } => {
                let e_dot = (view.twist - self.v_df) * arm.kappa;
                (self.v_df, e_dot * kv_per_s + e * kp_per_s2)
            }
        };
        let d = Desired { p: self.p_df, v: v_df, a: a_df };
        let out = arm.law(s, work, factored, &view, &d, None);
        // Integrate the estimate over the period (semi-implicit Euler for the baseline's velocity).
        match est {
            ArmEstimator::Ppc { .. } => self.p_df += v_df * arm.dt,
            ArmEstimator::Baseline { .. } => {
                self.v_df += a_df * arm.dt;
                self.p_df += self.v_df * arm.dt;
            }
        }
        finish(out.as_ref(), &d.p, arm.p.object.mass_kg, fl, margin)
    }
}
