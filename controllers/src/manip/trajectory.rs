//! The leader's on-board trajectory generators for Scenario B: smooth waypoints, and a
//! potential-field path around circular obstacles. Only the leader runs them; the follower never
//! learns their output except through the object's motion.

use crate::config::{self, ConfigError, Reason};
use nalgebra::SVector;

/// The most waypoints a path holds.
pub const MAX_WAYPOINTS: usize = 8;
/// The most obstacles a potential field holds.
pub const MAX_OBSTACLES: usize = 4;

/// Position, velocity and acceleration of a desired trajectory at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Desired<const D: usize> {
    /// Position (m, or rad for an angle coordinate).
    pub p: SVector<f32, D>,
    /// Velocity (m/s, or rad/s).
    pub v: SVector<f32, D>,
    /// Acceleration (m/s², or rad/s²).
    pub a: SVector<f32, D>,
}

/// Rest-to-rest waypoints joined by minimum-jerk (quintic) segments: position, velocity and
/// acceleration are continuous, and velocity and acceleration are zero at every waypoint.
#[derive(Clone, Debug)]
pub struct Waypoints<const D: usize> {
    points: heapless::Vec<(SVector<f32, D>, f32), MAX_WAYPOINTS>,
}

impl<const D: usize> Waypoints<D> {
    /// `points` are (position, arrival time); the first time is the start. Times must increase.
    pub fn new(points: &[(SVector<f32, D>, f32)]) -> Result<Self, ConfigError> {
        let mut v = heapless::Vec::new();
        if points.len() < 2 {
            return Err(ConfigError {
                param: "waypoints",
                reason: Reason::OutOfRange { lo: 2.0, hi: MAX_WAYPOINTS as f32 },
            });
        }
        for (i, &(p, t)) in points.iter().enumerate() {
            config::finite("waypoints.t_s", t)?;
            for x in p.iter() {
                config::finite("waypoints.position_m", *x)?;
            }
            if let Some(&(_, prev)) = i.checked_sub(1).and_then(|j| points.get(j)) {
                if t <= prev {
                    return Err(ConfigError {
                        param: "waypoints.t_s",
                        reason: Reason::Above("the previous waypoint's t_s"),
                    });
                }
            }
            v.push((p, t)).map_err(|_| ConfigError {
                param: "waypoints",
                reason: Reason::OutOfRange { lo: 2.0, hi: MAX_WAYPOINTS as f32 },
            })?;
        }
        Ok(Waypoints { points: v })
    }

    /// The desired state at `t_s`: held at the first waypoint before the start and at the last after the end.
    pub fn at(&self, t_s: f32) -> Desired<D> {
        let zero = SVector::zeros();
        let first = self.points.first().map(|&(p, _)| p).unwrap_or(zero);
        let mut out = Desired { p: first, v: zero, a: zero };
        for w in self.points.windows(2) {
            let ((p0, t0), (p1, t1)) = (w[0], w[1]);
            if t_s >= t1 {
                out.p = p1;
                continue;
            }
            if t_s > t0 {
                let dur = t1 - t0;
                let s = (t_s - t0) / dur;
                let (s2, s3) = (s * s, s * s * s);
                // Minimum jerk: σ = 10s³ − 15s⁴ + 6s⁵, and its first two derivatives in t.
                let sigma = s3 * (10.0 - 15.0 * s + 6.0 * s2);
                let d_sigma = 30.0 * s2 * (1.0 - 2.0 * s + s2) / dur;
                let dd_sigma = 60.0 * s * (1.0 - 3.0 * s + 2.0 * s2) / (dur * dur);
                let d = p1 - p0;
                out = Desired { p: p0 + d * sigma, v: d * d_sigma, a: d * dd_sigma };
            }
            break;
        }
        out
    }
}

/// A circular (planar) obstacle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Obstacle {
    /// Centre (x, y) (m).
    pub center: SVector<f32, 2>,
    /// Radius (m).
    pub radius: f32,
}

/// A planar potential-field path: the desired point descends U = ½k_a|p − goal|² + Σ ½k_r(1/ρ − 1/ρ₀)²
/// (ρ the distance to an obstacle's surface, inside its influence ρ₀), at a speed capped at `max_speed`
/// and an acceleration capped at `max_accel` (so the start and the turns are smooth enough to track).
/// Integrated on board, one step per tick; the acceleration is the change of velocity over the tick.
#[derive(Clone, Debug)]
pub struct PotentialField {
    goal: SVector<f32, 2>,
    obstacles: heapless::Vec<Obstacle, MAX_OBSTACLES>,
    k_attract: f32,
    k_repulse: f32,
    influence_m: f32,
    max_speed: f32,
    max_accel: f32,
    p: SVector<f32, 2>,
    v: SVector<f32, 2>,
}

impl PotentialField {
    /// A path from `start` to `goal` past `obstacles`.
    pub fn new(
        start: SVector<f32, 2>,
        goal: SVector<f32, 2>,
        obstacles: &[Obstacle],
        gains: (f32, f32),
        influence_m: f32,
        limits: (f32, f32),
    ) -> Result<Self, ConfigError> {
        let (max_speed, max_accel) = limits;
        config::positive("k_attract", gains.0)?;
        config::positive("k_repulse", gains.1)?;
        config::positive("influence_m", influence_m)?;
        config::positive("max_speed_mps", max_speed)?;
        config::positive("max_accel_mps2", max_accel)?;
        let mut obs = heapless::Vec::new();
        for o in obstacles {
            config::positive("obstacles.radius_m", o.radius)?;
            if (start - o.center).norm() <= o.radius {
                return Err(ConfigError { param: "obstacles", reason: Reason::Above("the start's distance") });
            }
            obs.push(*o).map_err(|_| ConfigError {
                param: "obstacles",
                reason: Reason::OutOfRange { lo: 0.0, hi: MAX_OBSTACLES as f32 },
            })?;
        }
        Ok(PotentialField {
            goal,
            obstacles: obs,
            k_attract: gains.0,
            k_repulse: gains.1,
            influence_m,
            max_speed,
            max_accel,
            p: start,
            v: SVector::zeros(),
        })
    }

    /// −∇U at `p`.
    pub fn descent(&self, p: &SVector<f32, 2>) -> SVector<f32, 2> {
        let mut f = (self.goal - p) * self.k_attract;
        for o in &self.obstacles {
            let r = p - o.center;
            let dist = r.norm();
            let rho = dist - o.radius;
            if rho > 0.0 && rho < self.influence_m && dist > 0.0 {
                // −∇ ½k_r(1/ρ − 1/ρ₀)² = k_r (1/ρ − 1/ρ₀)/ρ² · r̂
                let mag = self.k_repulse * (1.0 / rho - 1.0 / self.influence_m) / (rho * rho);
                f += r * (mag / dist);
            }
        }
        f
    }

    /// The desired state where the path is now, before the next step (at rest at the start).
    pub fn current(&self) -> Desired<2> {
        Desired { p: self.p, v: self.v, a: SVector::zeros() }
    }

    /// Advances the path by `dt_s` and returns the desired state at the new point.
    pub fn step(&mut self, dt_s: f32) -> Desired<2> {
        let mut v = self.descent(&self.p);
        let speed = v.norm();
        if speed > self.max_speed {
            v *= self.max_speed / speed;
        }
        let mut dv = v - self.v;
        let dv_max = self.max_accel * dt_s;
        let dv_norm = dv.norm();
        if dv_norm > dv_max {
            dv *= dv_max / dv_norm;
        }
        let v = self.v + dv;
        let a = if dt_s > 0.0 { dv / dt_s } else { SVector::zeros() };
        self.p += v * dt_s;
        self.v = v;
        Desired { p: self.p, v, a }
    }
}
