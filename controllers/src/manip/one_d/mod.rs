//! Scenario B in one task coordinate (thesis §3.3): impedance control with load sharing
//! (3.10)–(3.14) and the follower's trajectory estimator (3.18)–(3.19), for one leader and any number
//! of followers (`docs/n-followers.md`), with an optional adaptive object mass at the leader
//! (`docs/adaptive-mass.md`).
//!
//! Each robot is a holonomic base moving along one axis, rigidly holding the object at a known
//! offset; it senses its own position and velocity and the force at its wrist, nothing else.
//!
//! **Sampled-data mitigation.** At a sample, the wrist force is the constraint force under the
//! *previous* command, so (3.10)–(3.11) feed it back with gain (M_i/M_t − 1), where M_t is the
//! inertia in the impedance relation; the thesis uses M_t = M_o, which diverges once M_i > 2·M_o.
//! Here M_t (`target_inertia_kg`) is a design parameter, the same on both robots. With
//! r = M_o/M_t the closed loop settles at p_o = ((1 + r c_l) p_dl + (1 + r c_f) p_df)/(2 + r)
//! (this is (3.17) for r = 1), so the follower's estimation error is e = (2 + r)(p_o − p_df)/(1 + r c_l).
//!
//! **N robots** (`docs/n-followers.md`). With one leader and N − 1 followers, c_l + Σ c_f,j = 1, the
//! object settles at p_o = Σ w_i p_di with w_i = (1 + r c_i)/(N + r) (N.3), and every follower's error is
//! e = κ(p_o − p_df) with κ = (N + r)/(1 + r c_l) = 1/w_l (N.5), the same factor for every follower: it
//! depends on the team size and the leader's share only ([`TeamParams`]). For N = 2 it is the factor above.

mod params;

pub use params::*;

use crate::config::{self, ConfigError, Reason};
use crate::ppc::{transform, Performance};
use crate::protocol::controller::{tick_time, Configure, Controller};
use crate::protocol::status::{flags, Mode};

/// One step of the projected gradient law (A.3): M̂⁺ = Proj[M̂ − γ Δt φ z] onto [min_kg, max_kg].
///
/// φ = g + p̈_cmd is the regressor and z = p̈_o − p̈_cmd the impedance error of the last period (A.2).
/// Returns the new estimate and whether the projection changed the step (raise `MASS_PROJECTED`).
/// A non-finite step keeps the estimate.
pub fn adapt_mass(a: &MassAdaptation, m_hat: f32, dt: f32, phi: f32, z: f32) -> (f32, bool) {
    let m = m_hat - a.gain * dt * phi * z;
    if !m.is_finite() {
        return (m_hat, false);
    }
    if m < a.min_kg {
        (a.min_kg, true)
    } else if m > a.max_kg {
        (a.max_kg, true)
    } else {
        (m, false)
    }
}

/// κ = (N + r)/(1 + r c_l), `docs/n-followers.md` (N.5); N = 2, r = 1 gives the thesis's 3/(c_l + 1) of (3.18).
pub fn error_factor(robots: f32, r: f32, leader_share: f32) -> f32 {
    (robots + r) / (1.0 + r * leader_share)
}

/// The commanded acceleration (3.14) and the impedance law (3.10)–(3.12) in one coordinate.
///
/// Returns U_i for the object state (p_o, v_o), the desired (p_d, ṗ_d, p̈_d) and the wrist force F_i.
pub fn impedance_law(p: &ImpedanceParams, po: f32, vo: f32, d: (f32, f32, f32), force: f32) -> f32 {
    impedance_terms(p, po, vo, d, force, None).0
}

/// [`impedance_law`], returning (U_i, p̈_cmd,i); `load_kg` replaces c_i M_o in (3.12) by (A.4).
fn impedance_terms(
    p: &ImpedanceParams,
    po: f32,
    vo: f32,
    d: (f32, f32, f32),
    force: f32,
    load_kg: Option<f32>,
) -> (f32, f32) {
    let (pd, vd, ad) = d;
    // p̈_cmd = p̈_d − D(ṗ_o − ṗ_d) − K(p_o − p_d), thesis (3.14).
    let a_cmd = ad - p.damping_per_s * (vo - vd) - p.stiffness_per_s2 * (po - pd);
    let f_d = match load_kg {
        // F_d = F_int − c_i(G_o + M_o p̈_cmd), thesis (3.12) (C_o = 0 in one coordinate, J_oi = 1).
        None => {
            let g_o = p.object_mass_kg * p.gravity_mps2;
            p.internal_force_n - p.load_share * (g_o + p.object_mass_kg * a_cmd)
        }
        // F_d = F_int − (M̂_o − (1 − c_l) M̂_F)(g + p̈_cmd), docs/adaptive-mass.md (A.4).
        Some(m) => p.internal_force_n - m * (p.gravity_mps2 + a_cmd),
    };
    // V = p̈_cmd + M_t⁻¹(F − F_d), thesis (3.11) with M_t in place of M_o.
    let v = a_cmd + (force - f_d) / p.target_inertia_kg;
    // U = −F + M_i V + G_i, thesis (3.10).
    (-force + p.robot_mass_kg * v + p.robot_mass_kg * p.gravity_mps2, a_cmd)
}

fn sensors_ok(p: &ImpedanceParams, s: &ManipSensors) -> bool {
    // |v| ≤ range is false for NaN and ±∞.
    s.position_m.abs() <= p.position_range_m
        && s.velocity_mps.abs() <= p.velocity_range_mps
        && s.force_n.abs() <= p.force_range_n
}

/// The reply to a tick that ran the law: `Running` if every field is finite, else a `Fault` with
/// `NON_FINITE`, a zero command and the margin 1 that every reply carries when the law did not run
/// (`bad`: the law's state went non-finite this tick, with the same answer).
fn command(u: f32, desired: f32, mass: f32, flags: u16, margin: f32, bad: bool) -> ManipCommand {
    let ok = !bad && u.is_finite() && desired.is_finite() && mass.is_finite() && margin.is_finite();
    ManipCommand {
        force_n: if ok { u } else { 0.0 },
        desired_m: if ok { desired } else { 0.0 },
        object_mass_kg: if mass.is_finite() { mass } else { 0.0 },
        status: crate::protocol::status::Status {
            mode: if ok { Mode::Running } else { Mode::Fault },
            flags: if ok { flags } else { flags | flags::NON_FINITE },
            funnel_margin: if ok { margin } else { 1.0 },
            frame_errors: 0,
        },
    }
}

fn fault(f: u16) -> ManipCommand {
    use crate::protocol::controller::Reply;
    ManipCommand::idle(if f == flags::NOT_CONFIGURED { Mode::Unconfigured } else { Mode::Fault }, f)
}

/// The Scenario B leader: tracks its own on-board trajectory.
#[derive(Clone, Debug, Default)]
pub struct ManipLeader {
    active: Option<(ManipLeaderParams, f32)>,
    tick: u32,
    /// M̂_o (kg).
    mass: f32,
    /// (U, p̈_cmd) applied over the last period, for the adaptive law's impedance error (A.2).
    last: Option<(f32, f32)>,
}

impl ManipLeader {
    /// A leader that waits for its configuration.
    pub const fn new() -> Self {
        ManipLeader { active: None, tick: 0, mass: 0.0, last: None }
    }
}

impl Controller for ManipLeader {
    type Params = ManipLeaderParams;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Leader;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::Task::Coordinate;
    const SCHEMA: u32 = crate::protocol::identity::schema::COORDINATE_LEADER;
    type Sensors = ManipSensors;
    type Command = ManipCommand;

    fn configure(&mut self, cfg: &Configure<ManipLeaderParams>) -> Result<(), ConfigError> {
        config::control_rate(cfg.control_rate_hz)?;
        cfg.params.impedance.validate()?;
        let t = &cfg.params.trajectory;
        for (k, v) in [("offset_m", t.offset_m), ("velocity_mps", t.velocity_mps), ("amplitude_m", t.amplitude_m)] {
            config::finite(k, v)?;
        }
        config::in_range("frequency_hz", t.frequency_hz, 0.0, 100.0)?;
        if let Some(a) = &cfg.params.mass_adaptation {
            a.validate(cfg.params.impedance.object_mass_kg)?;
        }
        self.active = Some((cfg.params, 1.0 / cfg.control_rate_hz));
        self.tick = 0;
        self.mass = cfg.params.impedance.object_mass_kg;
        self.last = None;
        Ok(())
    }

    /// The commands during the outage were not this law's: the next impedance error is not (A.2)'s.
    fn resume(&mut self) {
        self.last = None;
    }

    fn step(&mut self, s: &ManipSensors) -> ManipCommand {
        let Some((p, dt)) = self.active else { return fault(flags::NOT_CONFIGURED) };
        let t = tick_time(self.tick, dt);
        self.tick = self.tick.saturating_add(1);
        if !sensors_ok(&p.impedance, s) {
            self.last = None;
            return fault(flags::SENSOR_FAULT);
        }
        let d = p.trajectory.at(t);
        let imp = &p.impedance;
        let po = s.position_m - imp.grasp_offset_m;
        let Some(ad) = p.mass_adaptation else {
            return command(
                impedance_law(imp, po, s.velocity_mps, d, s.force_n),
                d.0,
                imp.object_mass_kg,
                0,
                1.0,
                false,
            );
        };
        let mut fl = 0;
        if let Some((u_last, a_last)) = self.last {
            // Over the last period the object moved with p̈_o = (U + F)/M_i − g (its own (3.5), F measured
            // now, under that command): z = p̈_o − p̈_cmd (A.2), φ = g + p̈_cmd.
            let z = (u_last + s.force_n) / imp.robot_mass_kg - imp.gravity_mps2 - a_last;
            let (m, projected) = adapt_mass(&ad, self.mass, dt, imp.gravity_mps2 + a_last, z);
            self.mass = m;
            if projected {
                fl |= flags::MASS_PROJECTED;
            }
        }
        // c_l M̂_l = M̂_o − (1 − c_l) M̂_F (A.4).
        let load = self.mass - (1.0 - imp.load_share) * ad.followers_mass_kg;
        let (u, a_cmd) = impedance_terms(imp, po, s.velocity_mps, d, s.force_n, Some(load));
        let c = command(u, d.0, self.mass, fl, 1.0, false);
        self.last = if c.status.mode == Mode::Running { Some((c.force_n, a_cmd)) } else { None };
        c
    }
}

#[derive(Clone, Copy, Debug)]
struct FollowerState {
    p: ManipFollowerParams,
    dt: f32,
    /// κ = (N + r)/(1 + r c_l) (N.5): e = κ(p_o − p_df).
    kappa: f32,
    p_df: f32,
    /// Compensated forms only: what the f32 sum p_df has not absorbed of its increments
    /// (compensated summation), so the estimate is p_df + p_df_lo.
    p_df_lo: f32,
    /// The baseline's ṗ_df state; for `EulerPrevious`, the last sample's ṗ_df.
    v_df: f32,
    /// `v_df` holds a sample of this run (false at the start and after an outage).
    v_valid: bool,
    started: bool,
}

/// The Scenario B follower: estimates the leader's desired trajectory from its own motion.
#[derive(Clone, Debug, Default)]
pub struct ManipFollower {
    active: Option<FollowerState>,
    tick: u32,
}

impl ManipFollower {
    /// A follower that waits for its configuration.
    pub const fn new() -> Self {
        ManipFollower { active: None, tick: 0 }
    }
}

/// The PPC estimator (3.18) and the exact derivative of (3.19), ρ̇ term included.
///
/// ṗ_df = k ln((1+ξ)/(1−ξ)) with ξ = e/ρ; p̈_df = k·2/(1−ξ²)·(ė/ρ − ξ ρ̇/ρ), where
/// ė = κ(ṗ_o − ṗ_df) uses this sample's ṗ_df. Returns (ṗ_df, p̈_df, ξ, flags; an estimator funnel
/// exit raises `FUNNEL_EXIT_FORCE`). The thesis's (3.19) omits −ξρ̇/ρ.
pub fn ppc_estimate(gain: f32, kappa: f32, e: f32, v_o: f32, rho: f32, rho_dot: f32) -> (f32, f32, f32, u16) {
    let p = ppc_parts(gain, kappa, e, v_o, rho, rho_dot, None);
    (p.v, p.a, p.xi, p.flags)
}

/// What one sample of the estimator (3.18)–(3.19) computed.
#[derive(Clone, Copy, Debug)]
struct PpcParts {
    /// ṗ_df (3.18).
    v: f32,
    /// p̈_df, the exact derivative of (3.18) ((3.19) with its ρ̇ term).
    a: f32,
    xi: f32,
    /// ξ as the derivative used it (clipped at the transform's limit).
    xi_c: f32,
    /// h = 2κk/(ρ(1 − ξ²)): the rate at which the linearised estimate relaxes.
    rate: f32,
    flags: u16,
}

/// (3.18)–(3.19); `v_prev`: take ė from the previous sample's ṗ_df instead of this one's.
fn ppc_parts(gain: f32, kappa: f32, e: f32, v_o: f32, rho: f32, rho_dot: f32, v_prev: Option<f32>) -> PpcParts {
    let xi = e / rho;
    let t = transform(xi);
    let v = gain * t.value;
    let e_dot = kappa * (v_o - v_prev.unwrap_or(v));
    let mut fl = 0;
    if t.exited {
        fl |= flags::FUNNEL_EXIT_FORCE;
    }
    if t.saturated {
        fl |= flags::SATURATED;
    }
    let xi_c = if t.saturated { crate::ppc::XI_LIMIT.copysign(xi) } else { xi };
    let slope = gain * 2.0 / (1.0 - xi_c * xi_c);
    let a = slope * (e_dot / rho - xi_c * rho_dot / rho);
    PpcParts { v, a, xi, xi_c, rate: kappa * slope / rho, flags: fl }
}

/// The increment of p_df over one period Δt for `form` (see [`Integration`]).
fn increment(form: Integration, dt: f32, p: &PpcParts, v_o: f32, kappa: f32, rho_dot: f32) -> f32 {
    match form {
        Integration::Euler | Integration::EulerPrevious | Integration::EulerCompensated => dt * p.v,
        Integration::Taylor2 => dt * p.v + 0.5 * dt * dt * p.a,
        Integration::Exponential => {
            // Exact ZOH of ṗ_df' = h(w − ṗ_df), w = ṗ_o − ξρ̇/κ (the linearised (3.18)–(3.19)):
            // Δ = Δt w − (w − ṗ_df)(1 − e^{−hΔt})/h; (1 − e^{−x})/h by expm1 keeps small hΔt exact.
            let w = v_o - p.xi_c * rho_dot / kappa;
            let relax = -libm::expm1f(-p.rate * dt) / p.rate;
            dt * w - (w - p.v) * relax
        }
    }
}

impl Controller for ManipFollower {
    type Params = ManipFollowerParams;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Follower;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::Task::Coordinate;
    const SCHEMA: u32 = crate::protocol::identity::schema::COORDINATE_FOLLOWER;
    type Sensors = ManipSensors;
    type Command = ManipCommand;

    fn configure(&mut self, cfg: &Configure<ManipFollowerParams>) -> Result<(), ConfigError> {
        config::control_rate(cfg.control_rate_hz)?;
        let imp = &cfg.params.impedance;
        imp.validate()?;
        match cfg.params.estimator {
            Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, gain_mps, .. } => {
                Performance { initial: rho0_m, steady: rho_inf_m, decay_per_s }.validate([
                    "rho0_m",
                    "rho_inf_m",
                    "decay_per_s",
                ])?;
                config::positive("gain_mps", gain_mps)?;
                config::in_range("gain_mps", gain_mps, 0.0, ESTIMATOR_GAIN_MAX)?;
            }
            Estimator::Baseline { kp_per_s2, kv_per_s } => {
                config::positive("kp_per_s2", kp_per_s2)?;
                config::in_range("kp_per_s2", kp_per_s2, 0.0, ESTIMATOR_GAIN_MAX)?;
                config::positive("kv_per_s", kv_per_s)?;
                config::in_range("kv_per_s", kv_per_s, 0.0, ESTIMATOR_GAIN_MAX)?;
            }
        }
        let team = &cfg.params.team;
        config::in_range("robots", team.robots as f32, 2.0, MAX_TEAM as f32)?;
        config::positive("leader_load_share", team.leader_load_share)?;
        // c_l + c_f ≤ 1 (N.1), = 1 for two robots.
        let rest = team.leader_load_share + imp.load_share;
        if rest > 1.0 + 1e-6 || (team.robots == 2 && rest < 1.0 - 1e-6) {
            let hi = 1.0 - imp.load_share;
            let lo = if team.robots == 2 { hi } else { 0.0 };
            return Err(ConfigError { param: "leader_load_share", reason: Reason::OutOfRange { lo, hi } });
        }
        let r = imp.ratio();
        self.active = Some(FollowerState {
            p: cfg.params,
            dt: 1.0 / cfg.control_rate_hz,
            kappa: error_factor(team.robots as f32, r, team.leader_load_share),
            p_df: 0.0,
            p_df_lo: 0.0,
            v_df: 0.0,
            v_valid: false,
            started: false,
        });
        self.tick = 0;
        Ok(())
    }

    /// After an outage the estimate is stale and the funnel has moved on: start both again from
    /// the object's position, as at t = 0 (Assumption 3.1 holds again with e = 0).
    fn resume(&mut self) {
        if let Some(st) = self.active.as_mut() {
            st.started = false;
            st.v_df = 0.0;
            st.v_valid = false;
        }
        self.tick = 0;
    }

    fn step(&mut self, s: &ManipSensors) -> ManipCommand {
        let Some(st) = self.active.as_mut() else { return fault(flags::NOT_CONFIGURED) };
        let t = tick_time(self.tick, st.dt);
        self.tick = self.tick.saturating_add(1);
        let imp = st.p.impedance;
        if !sensors_ok(&imp, s) {
            return fault(flags::SENSOR_FAULT);
        }
        let po = s.position_m - imp.grasp_offset_m;
        if !st.started {
            // p_df(0) = p_o(0): the follower knows where the object starts (§3.3).
            st.p_df = po;
            st.p_df_lo = 0.0;
            st.started = true;
        }
        let e = match st.p.estimator {
            Estimator::Ppc { integration, .. } if integration.compensated() => st.kappa * ((po - st.p_df) - st.p_df_lo),
            _ => st.kappa * (po - st.p_df),
        };
        let (v_df, a_df, margin, fl, step) = match st.p.estimator {
            Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, gain_mps, integration } => {
                let decay = libm::expf(-decay_per_s * t);
                let rho = (rho0_m - rho_inf_m) * decay + rho_inf_m;
                let rho_dot = -decay_per_s * (rho0_m - rho_inf_m) * decay;
                // ė from the previous ṗ_df; at the first sample (and after an outage) there is none.
                let prev = (integration == Integration::EulerPrevious && st.v_valid).then_some(st.v_df);
                let p = ppc_parts(gain_mps, st.kappa, e, s.velocity_mps, rho, rho_dot, prev);
                let step = increment(integration, st.dt, &p, s.velocity_mps, st.kappa, rho_dot);
                (p.v, p.a, 1.0 - p.xi.abs(), p.flags, step)
            }
            Estimator::Baseline { kp_per_s2, kv_per_s } => {
                let e_dot = st.kappa * (s.velocity_mps - st.v_df);
                (st.v_df, kv_per_s * e_dot + kp_per_s2 * e, 1.0, 0, 0.0)
            }
        };
        let d = (st.p_df, v_df, a_df);
        let u = impedance_law(&imp, po, s.velocity_mps, d, s.force_n);
        // Integrate the estimate over the period (semi-implicit Euler for the baseline's velocity).
        let mut next = *st;
        match st.p.estimator {
            Estimator::Ppc { integration, .. } if integration.compensated() => {
                // Kahan: the increment (≈ 3·10⁻⁴ m) loses its low bits against p_df (≈ 0.5 m) every
                // period, a drift that κ² turns into centimetres at N ≈ 14 (docs/n-followers.md §5).
                let y = step + st.p_df_lo;
                let s = st.p_df + y;
                next.p_df_lo = y - (s - st.p_df);
                next.p_df = s;
            }
            Estimator::Ppc { .. } => {
                next.p_df += step;
                next.v_df = v_df;
                next.v_valid = true;
            }
            Estimator::Baseline { .. } => {
                next.v_df += st.dt * a_df;
                next.p_df += st.dt * next.v_df;
            }
        }
        // A non-finite estimate would never come back: keep the last one and fault this tick.
        let bad = !(next.p_df.is_finite() && next.p_df_lo.is_finite() && next.v_df.is_finite());
        if !bad {
            *st = next;
        }
        command(u, d.0, imp.object_mass_kg, fl, margin, bad)
    }
}
