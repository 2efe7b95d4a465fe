//! The Scenario B leader in R coordinates: its on-board path ([`PathState`]) and the optional
//! adaptation of the object mass (`docs/adaptive-mass.md` (A.2)–(A.4)).

use super::law::{finish, impedance_error, not_configured, Applied};
use super::{invalid, Arm, ArmCommand, ArmLeaderParams, ArmPath, ArmSensors, MassAdaptation, Work};
use crate::config::{self, ConfigError};
use crate::manip::trajectory::{Desired, Obstacle, PotentialField, Waypoints, MAX_OBSTACLES, MAX_WAYPOINTS};
use crate::protocol::controller::{tick_time, Configure, Controller, Reply};
use crate::protocol::status::{flags, Mode};
use nalgebra::{SVector, Vector2};

/// The leader's path at run time.
#[derive(Clone, Debug)]
struct PathState<const R: usize> {
    waypoints: Waypoints<R>,
    field: Option<PotentialField>,
}

impl<const R: usize> PathState<R> {
    fn new(p: &ArmPath<R>) -> Result<Self, ConfigError> {
        let mut pts: heapless::Vec<(SVector<f32, R>, f32), MAX_WAYPOINTS> = heapless::Vec::new();
        for w in &p.waypoints {
            // Cannot overflow: both hold MAX_WAYPOINTS.
            pts.push((w.pose, w.t_s)).map_err(|_| invalid("path.waypoints", 2.0, MAX_WAYPOINTS as f32))?;
        }
        let waypoints = Waypoints::new(&pts)?;
        let field = match &p.field {
            None => None,
            Some(f) => {
                let start = p.waypoints.first().map(|w| Vector2::new(w.pose[0], w.pose[1])).unwrap_or(Vector2::zeros());
                let mut obs: heapless::Vec<Obstacle, MAX_OBSTACLES> = heapless::Vec::new();
                for o in &f.obstacles {
                    obs.push(Obstacle { center: Vector2::new(o[0], o[1]), radius: o[2] })
                        .map_err(|_| invalid("path.field.obstacles", 0.0, MAX_OBSTACLES as f32))?;
                }
                for v in f.goal_m {
                    config::finite("path.field.goal_m", v)?;
                }
                Some(PotentialField::new(
                    start,
                    Vector2::from(f.goal_m),
                    &obs,
                    (f.k_attract, f.k_repulse),
                    f.influence_m,
                    (f.max_speed_mps, f.max_accel_mps2),
                )?)
            }
        };
        Ok(PathState { waypoints, field })
    }

    /// The desired pose at tick time `t` (the field advances one period per call).
    fn next(&mut self, t: f32, dt: f32) -> Desired<R> {
        let mut d = self.waypoints.at(t);
        if let Some(f) = self.field.as_mut() {
            // The field starts at the first waypoint; the first tick holds it.
            let xy = if t > 0.0 { f.step(dt) } else { f.current() };
            for k in 0..2 {
                d.p[k] = xy.p[k];
                d.v[k] = xy.v[k];
                d.a[k] = xy.a[k];
            }
        }
        d
    }
}

/// The Scenario B leader in R coordinates: tracks its own on-board path, and optionally adapts the
/// object mass (`docs/adaptive-mass.md` §5).
#[derive(Clone, Debug)]
pub struct TransportLeader<const R: usize, const N: usize> {
    active: Option<(Arm<R, N>, PathState<R>, Option<MassAdaptation>)>,
    work: Option<Work<N>>,
    tick: u32,
    /// M̂_o (kg).
    mass: f32,
    /// What the law applied over the last period, when adapting and the last tick ran the law.
    last: Option<Applied<R>>,
}

impl<const R: usize, const N: usize> TransportLeader<R, N> {
    /// A leader that waits for its configuration.
    pub const fn new() -> Self {
        TransportLeader { active: None, work: None, tick: 0, mass: 0.0, last: None }
    }

    /// M̂_o, the object mass the leader compensates with now (kg), or `None` before `configure`.
    pub fn object_mass(&self) -> Option<f32> {
        self.active.as_ref().map(|_| self.mass)
    }
}

impl<const R: usize, const N: usize> Default for TransportLeader<R, N> {
    fn default() -> Self {
        Self::new()
    }
}

impl<const R: usize, const N: usize> Controller for TransportLeader<R, N> {
    type Params = ArmLeaderParams<R, N>;
    const ROLE: crate::protocol::identity::Role = crate::protocol::identity::Role::Leader;
    const TASK: crate::protocol::identity::Task = crate::protocol::identity::schema::arm_task(R);
    const SCHEMA: u32 = crate::protocol::identity::schema::arm(crate::protocol::identity::Role::Leader, R, N);
    type Sensors = ArmSensors<R, N>;
    type Command = ArmCommand<R, N>;

    fn configure(&mut self, cfg: &Configure<Self::Params>) -> Result<(), ConfigError> {
        let arm = Arm::new(cfg.control_rate_hz, &cfg.params.arm)?;
        let path = PathState::new(&cfg.params.path)?;
        if let Some(a) = &cfg.params.mass_adaptation {
            a.validate(cfg.params.arm.object.mass_kg)?;
        }
        self.mass = cfg.params.arm.object.mass_kg;
        self.active = Some((arm, path, cfg.params.mass_adaptation));
        self.work.get_or_insert_with(Work::new);
        self.tick = 0;
        self.last = None;
        Ok(())
    }

    /// The commands during the outage were not this law's: the next impedance error is not (A.2)'s.
    fn resume(&mut self) {
        self.last = None;
    }

    fn step(&mut self, s: &ArmSensors<R, N>) -> ArmCommand<R, N> {
        let Some((arm, path, adaptation)) = self.active.as_mut() else { return not_configured() };
        let t = tick_time(self.tick, arm.dt);
        self.tick = self.tick.saturating_add(1);
        // The path advances every tick, faulty reading or not: it is a function of time only.
        let d = path.next(t, arm.dt);
        // Only an adaptive leader keeps the last tick's record; a fixed-mass one never touches it.
        let last = if adaptation.is_some() { self.last.take() } else { None };
        if !arm.sensors_ok(s) {
            return ArmCommand::idle(Mode::Fault, flags::SENSOR_FAULT);
        }
        let work = self.work.get_or_insert_with(Work::new);
        let (view, factored) = arm.kinematics(s, work);
        let mut fl = 0;
        // One call of the law whether the leader adapts or not.
        let load = adaptation.as_ref().map(|ad| {
            if let Some(a) = last {
                // M̂⁺ = Proj[M̂ − γ Δt φᵀz] (A.3), z from (A.2).
                let phi_z = a.phi.dot(&impedance_error(&a, &s.wrench));
                let (m, projected) = crate::manip::one_d::adapt_mass(ad, self.mass, arm.dt, 1.0, phi_z);
                self.mass = m;
                if projected {
                    fl |= flags::MASS_PROJECTED;
                }
            }
            // c_l M̂_l = M̂_o − (1 − c_l) M̂_F (A.4).
            self.mass - (1.0 - arm.p.impedance.load_share) * ad.followers_mass_kg
        });
        let out = arm.law(s, work, factored, &view, &d, load);
        let c = finish(out.as_ref(), &d.p, self.mass, fl, 1.0);
        if adaptation.is_some() && c.status.mode == Mode::Running {
            self.last = out.and_then(|o| o.applied);
        }
        c
    }
}
