//! What a Scenario A run leaves behind: metrics accumulated tick by tick and `summary.json`.

use crate::mobile::scenario::Scenario;
use crate::mobile::sim::Record;
use serde::Serialize;
use tacit_controllers::{flags, LeaderParams, Mode, TrackingParams};

/// The true state at the last sample of a run: tick steps − 1, at t_s = (steps − 1)/rate, as the
/// controllers were sampled there, before the last integration step. (The plant then ran one more
/// period under the last command; that end state, at t = duration_s, is in no output.) It is the
/// last row of trace.csv.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FinalState {
    pub t_s: f64,
    pub x_l_m: f64,
    pub y_l_m: f64,
    pub theta_l_rad: f64,
    pub x_f_m: f64,
    pub y_f_m: f64,
    pub theta_f_rad: f64,
    pub theta_rad: f64,
    pub length_m: f64,
    pub phi_l_rad: f64,
    pub phi_f_rad: f64,
    pub force_n: f64,
    pub torque_nm: f64,
    /// |p_l|: the leader's distance from the goal (the origin).
    pub leader_distance_m: f64,
    /// z₁ = x_l − L_d cos θ, the closed-loop leader's chained-form coordinate (2.59); NaN for other laws.
    pub z1_m: f64,
    /// L − L_d, with L_d = L₀ − F_d/K_F the distance at the desired force.
    pub length_error_m: f64,
}

/// Metrics accumulated over a run, one record at a time.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Metrics {
    pub steps: u64,
    /// Samples with 0 < F − F_d < ρ_f or |T| < ρ_τ broken.
    pub funnel_violations: u64,
    /// The same, not counting the first sample (t = 0, fixed by the initial state).
    pub funnel_violations_after_first: u64,
    pub first_violation_s: Option<f64>,
    pub max_abs_phi_l_rad: f64,
    pub max_abs_phi_f_rad: f64,
    /// Smallest of 1 − |ξ_f| and 1 − |ξ_τ| after the first sample (from the true force and torque).
    pub min_funnel_margin: f64,
    pub contact_failure_ticks: u64,
    /// First time the bar was compressed past its maximum (a contact failure).
    pub first_contact_failure_s: Option<f64>,
    /// First time the leader reported `Stopped`.
    pub leader_stopped_at_s: Option<f64>,
    /// Ticks on which each status flag was raised, by robot.
    pub leader_flag_ticks: FlagTicks,
    pub follower_flag_ticks: FlagTicks,
    pub max_abs_u_f_mps: f64,
    pub max_abs_r_f_radps: f64,
    /// How well a tracking leader followed its reference (`law = "tracking"` only).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tracking: Option<TrackingMetrics>,
    /// Reported at the top level of `summary.json` as `final`.
    #[serde(skip)]
    pub final_state: FinalState,
    #[serde(skip)]
    force_desired: f64,
    #[serde(skip)]
    length_desired: f64,
    #[serde(skip)]
    leader_bar_length: Option<f64>,
    #[serde(skip)]
    tracking_reference: Option<TrackingReference>,
}

/// The tracking error of a `law = "tracking"` run, against the reference the leader generates on board.
///
/// The reference is the car's rear point, so the position error is that of the follower's true
/// position p_f, the rear of the formation: |p_f − (x_d, y_d)|. The heading error is θ − θ_d, the
/// object's true heading against the reference car's, wrapped to (−π, π]. "Last half" is every sample
/// from the middle of the run on.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TrackingMetrics {
    /// At t = 0 (m).
    pub initial_position_error_m: f64,
    /// Over the run (m).
    pub max_position_error_m: f64,
    /// Over the last half (m).
    pub tail_max_position_error_m: f64,
    /// Root mean square over the last half (m).
    pub tail_rms_position_error_m: f64,
    /// Over the last half (rad).
    pub tail_max_abs_heading_error_rad: f64,
    /// At the last sample (m).
    pub final_position_error_m: f64,
    #[serde(skip)]
    tail_sum_sq: f64,
    /// Samples in the last half.
    #[serde(skip)]
    pub tail_samples: u64,
}

impl TrackingMetrics {
    /// The "converged" claim of a tracking run (`tacit robustness`): over the last half, the position
    /// error stays below 2 cm and the heading error below 0.03 rad (the shipped A8/A9 measure about
    /// half of that at 1 kHz).
    pub fn settled(&self) -> bool {
        self.tail_max_position_error_m < 0.02 && self.tail_max_abs_heading_error_rad < 0.03
    }
}

/// What the metrics (and plots) need to rebuild a tracking leader's reference at each sample.
#[derive(Clone, Copy, Debug)]
pub struct TrackingReference {
    params: TrackingParams,
    /// The leader's own tick period, in f32 as it computes it: the reference is a function of its tick count.
    dt_s: f32,
    tail_from_tick: u64,
}

impl TrackingReference {
    /// The reference of `sc`'s leader, if it tracks one.
    pub fn of(sc: &Scenario) -> Option<TrackingReference> {
        match sc.leader {
            LeaderParams::Tracking(params) => Some(TrackingReference {
                params,
                dt_s: 1.0 / sc.sim.control_rate_hz as f32,
                tail_from_tick: sc.steps() / 2,
            }),
            _ => None,
        }
    }

    /// The reference rear point and heading at `tick`, as the leader computes them.
    pub fn at(&self, tick: u64) -> (f64, f64, f64) {
        let t = tick as f32 * self.dt_s;
        let [x, y, theta, _] = self.params.reference(t).pose(self.params.bar_length_desired_m);
        (x as f64, y as f64, theta as f64)
    }
}

/// Ticks on which each status flag was set.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FlagTicks {
    pub sensor_fault: u64,
    pub funnel_exit_force: u64,
    pub funnel_exit_torque: u64,
    pub saturated: u64,
    pub singular: u64,
    pub frame_error: u64,
    /// Commands computed from a held sensor frame (none arrived that tick).
    pub stale: u64,
    /// Zero commands after more than `hold_ticks` ticks without a sensor frame.
    pub link_lost: u64,
}

impl FlagTicks {
    fn add(&mut self, f: u16) {
        let bump = |bit: u16, c: &mut u64| {
            if f & bit != 0 {
                *c += 1
            }
        };
        bump(flags::SENSOR_FAULT, &mut self.sensor_fault);
        bump(flags::FUNNEL_EXIT_FORCE, &mut self.funnel_exit_force);
        bump(flags::FUNNEL_EXIT_TORQUE, &mut self.funnel_exit_torque);
        bump(flags::SATURATED, &mut self.saturated);
        bump(flags::SINGULAR, &mut self.singular);
        bump(flags::FRAME_ERROR, &mut self.frame_error);
        bump(flags::STALE, &mut self.stale);
        bump(flags::LINK_LOST, &mut self.link_lost);
    }
}

impl Metrics {
    pub fn new(sc: &Scenario) -> Self {
        Metrics {
            min_funnel_margin: f64::INFINITY,
            force_desired: sc.follower.force_desired_n as f64,
            length_desired: sc.plant.natural_length_m
                - sc.follower.force_desired_n as f64 / sc.plant.force_stiffness_n_per_m,
            leader_bar_length: match sc.leader {
                LeaderParams::ClosedLoop(p) => Some(p.bar_length_desired_m as f64),
                _ => None,
            },
            tracking: matches!(sc.leader, LeaderParams::Tracking(_)).then(TrackingMetrics::default),
            tracking_reference: TrackingReference::of(sc),
            ..Default::default()
        }
    }

    /// Records the final state from the run's last tick, and the tail's RMS tracking error.
    pub fn finish(&mut self, r: &Record) {
        let d = &r.derived;
        let s = &r.state;
        self.final_state = FinalState {
            t_s: r.t,
            x_l_m: s.x_l,
            y_l_m: s.y_l,
            theta_l_rad: crate::mobile::plant::wrap(s.theta_l),
            x_f_m: s.x_f,
            y_f_m: s.y_f,
            theta_f_rad: crate::mobile::plant::wrap(s.theta_f),
            theta_rad: d.theta,
            length_m: d.length,
            phi_l_rad: d.phi_l,
            phi_f_rad: d.phi_f,
            force_n: d.force,
            torque_nm: d.torque,
            leader_distance_m: s.x_l.hypot(s.y_l),
            z1_m: self.leader_bar_length.map_or(f64::NAN, |l| s.x_l - l * d.theta.cos()),
            length_error_m: d.length - self.length_desired,
        };
        if let Some(tm) = self.tracking.as_mut().filter(|tm| tm.tail_samples > 0) {
            tm.tail_rms_position_error_m = (tm.tail_sum_sq / tm.tail_samples as f64).sqrt();
        }
    }

    /// Adds one tick.
    pub fn add(&mut self, r: &Record) {
        self.steps += 1;
        let d = &r.derived;
        if !r.in_funnels(self.force_desired) {
            self.funnel_violations += 1;
            if r.tick > 0 {
                self.funnel_violations_after_first += 1;
            }
            self.first_violation_s.get_or_insert(r.t);
        }
        if r.tick > 0 {
            self.min_funnel_margin = self.min_funnel_margin.min(1.0 - r.xi_f.abs().max(r.xi_tau.abs()));
        }
        self.max_abs_phi_l_rad = self.max_abs_phi_l_rad.max(d.phi_l.abs());
        self.max_abs_phi_f_rad = self.max_abs_phi_f_rad.max(d.phi_f.abs());
        if d.contact_failure {
            self.contact_failure_ticks += 1;
            self.first_contact_failure_s.get_or_insert(r.t);
        }
        if r.leader.status.mode == Mode::Stopped {
            self.leader_stopped_at_s.get_or_insert(r.t);
        }
        self.leader_flag_ticks.add(r.leader.status.flags);
        self.follower_flag_ticks.add(r.follower.status.flags);
        self.max_abs_u_f_mps = self.max_abs_u_f_mps.max((r.follower.u_mps as f64).abs());
        self.max_abs_r_f_radps = self.max_abs_r_f_radps.max((r.follower.r_radps as f64).abs());
        if let (Some(tm), Some(rf)) = (self.tracking.as_mut(), self.tracking_reference.as_ref()) {
            let (x_d, y_d, theta_d) = rf.at(r.tick);
            let e = (r.state.x_f - x_d).hypot(r.state.y_f - y_d);
            if r.tick == 0 {
                tm.initial_position_error_m = e;
            }
            tm.max_position_error_m = tm.max_position_error_m.max(e);
            tm.final_position_error_m = e;
            if r.tick >= rf.tail_from_tick {
                tm.tail_max_position_error_m = tm.tail_max_position_error_m.max(e);
                let h = crate::mobile::plant::wrap(d.theta - theta_d).abs();
                tm.tail_max_abs_heading_error_rad = tm.tail_max_abs_heading_error_rad.max(h);
                tm.tail_sum_sq += e * e;
                tm.tail_samples += 1;
            }
        }
    }
}

/// `summary.json`.
#[derive(Clone, Debug, Serialize)]
pub struct Summary {
    pub scenario: String,
    pub description: String,
    pub link: String,
    pub leader_law: String,
    pub control_rate_hz: f64,
    pub substeps: u32,
    pub steps: u64,
    pub wall_s: f64,
    pub steps_per_s: f64,
    pub funnel_violations: u64,
    pub funnel_violations_after_first: u64,
    pub max_abs_phi_l: f64,
    /// `"ok"`, or `"failed"` when a claim of Scenario A (`claims::all`) does not hold, with `failures`.
    pub status: &'static str,
    pub failures: Vec<String>,
    /// Every claim of the run's kind and leader law, judged on it.
    pub claims: Vec<crate::output::claim::Claim>,
    /// Why the figures could not be drawn (values beyond what a figure can show), if they could not.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub figures_not_drawn: Option<String>,
    /// The true state at the last sample (t = (steps − 1)/rate), before the last integration step;
    /// see [`FinalState`].
    #[serde(rename = "final")]
    pub final_state: FinalState,
    pub metrics: Metrics,
    /// The scenario's `[faults]`, and what they did to the leader's and the follower's links.
    pub faults: Option<crate::link::faults::Faults>,
    pub fault_counts: [crate::link::faults::FaultCounts; 2],
}

impl Summary {
    pub fn new(sc: &Scenario, link: &str, wall_s: f64, m: Metrics) -> Self {
        Summary {
            scenario: sc.name.clone(),
            description: sc.description.clone(),
            link: link.to_string(),
            leader_law: sc.leader_law().to_string(),
            control_rate_hz: sc.sim.control_rate_hz,
            substeps: sc.sim.substeps,
            steps: m.steps,
            wall_s,
            steps_per_s: if wall_s > 0.0 { m.steps as f64 / wall_s } else { f64::NAN },
            funnel_violations: m.funnel_violations,
            funnel_violations_after_first: m.funnel_violations_after_first,
            max_abs_phi_l: m.max_abs_phi_l_rad,
            status: "ok",
            failures: Vec::new(),
            claims: Vec::new(),
            figures_not_drawn: None,
            final_state: m.final_state.clone(),
            metrics: m,
            faults: sc.faults.clone(),
            fault_counts: Default::default(),
        }
    }
}
