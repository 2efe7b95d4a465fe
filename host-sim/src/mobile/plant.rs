//! The true plant of Scenario A: two unicycles (2.2)–(2.3) whose reference points hold a bar through a
//! compliant contact. Integrated in f64 from the unicycle equations, never from the analysis model (2.18).

use crate::mobile::scenario::{InitialSection, PlantSection};
use std::f64::consts::{PI, TAU};

/// Wraps an angle to (−π, π].
pub fn wrap(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = a - TAU * (a / TAU).round();
    if w <= -PI {
        w + TAU
    } else if w > PI {
        w - TAU
    } else {
        w
    }
}

/// The true contact: F = K_F·(L₀ − L) for L ≤ L₀, else 0; T = K_T·sin φ_f.
#[derive(Clone, Copy, Debug)]
pub struct Contact {
    pub force_stiffness_n_per_m: f64,
    pub torque_stiffness_nm: f64,
    pub natural_length_m: f64,
    pub max_compression_m: f64,
}

impl From<&PlantSection> for Contact {
    fn from(p: &PlantSection) -> Self {
        Contact {
            force_stiffness_n_per_m: p.force_stiffness_n_per_m,
            torque_stiffness_nm: p.torque_stiffness_nm,
            natural_length_m: p.natural_length_m,
            max_compression_m: p.max_compression_m,
        }
    }
}

/// Poses of both robots. Headings are kept unwrapped; [`State::derive`] wraps what it reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct State {
    pub x_l: f64,
    pub y_l: f64,
    pub theta_l: f64,
    pub x_f: f64,
    pub y_f: f64,
    pub theta_f: f64,
}

/// The bar's geometry and the contact's force and torque at a state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    /// Object heading θ = atan2(y_l − y_f, x_l − x_f).
    pub theta: f64,
    /// Inter-robot distance L.
    pub length: f64,
    /// φ_l = θ_l − θ, wrapped.
    pub phi_l: f64,
    /// φ_f = θ − θ_f, wrapped.
    pub phi_f: f64,
    /// Compression force F (N).
    pub force: f64,
    /// Torque T (N·m).
    pub torque: f64,
    /// The contact is compressed past its maximum.
    pub contact_failure: bool,
}

/// Commands held over one control period (zero-order hold).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Inputs {
    pub u_l: f64,
    pub r_l: f64,
    pub u_f: f64,
    pub r_f: f64,
}

impl State {
    /// The state with the thesis's initial configuration: from (x_l, y_l, φ_l, θ, F, T) with
    /// L = L₀ − F/K_F, φ_f = asin(T/K_T), θ_l = θ + φ_l, θ_f = θ − φ_f and p_f = p_l − L(cos θ, sin θ) (2.14).
    pub fn initial(i: &InitialSection, c: &Contact) -> State {
        let length = c.natural_length_m - i.force_n / c.force_stiffness_n_per_m;
        let phi_f = (i.torque_nm / c.torque_stiffness_nm).asin();
        State {
            x_l: i.x_l_m,
            y_l: i.y_l_m,
            theta_l: i.theta_rad + i.phi_l_rad,
            x_f: i.x_l_m - length * i.theta_rad.cos(),
            y_f: i.y_l_m - length * i.theta_rad.sin(),
            theta_f: i.theta_rad - phi_f,
        }
    }

    /// The bar geometry and contact forces.
    pub fn derive(&self, c: &Contact) -> Derived {
        let dx = self.x_l - self.x_f;
        let dy = self.y_l - self.y_f;
        let theta = dy.atan2(dx);
        let length = (dx * dx + dy * dy).sqrt();
        let phi_l = wrap(self.theta_l - theta);
        let phi_f = wrap(theta - self.theta_f);
        let compression = c.natural_length_m - length;
        Derived {
            theta,
            length,
            phi_l,
            phi_f,
            force: if compression > 0.0 { c.force_stiffness_n_per_m * compression } else { 0.0 },
            torque: c.torque_stiffness_nm * phi_f.sin(),
            contact_failure: compression > c.max_compression_m,
        }
    }
}

/// sin and cos of a small angle: Taylor series to full f64 precision for |δ| ≤ 10⁻², else libm.
#[inline]
fn small_sin_cos(d: f64) -> (f64, f64) {
    if d.abs() > 1.0e-2 {
        return d.sin_cos();
    }
    let d2 = d * d;
    // Truncation below δ⁹/9! ≈ 3·10⁻²⁴ and δ¹⁰/10!: under an ulp.
    let s = d * (1.0 - d2 / 6.0 * (1.0 - d2 / 20.0 * (1.0 - d2 / 42.0)));
    let c = 1.0 - d2 / 2.0 * (1.0 - d2 / 12.0 * (1.0 - d2 / 30.0 * (1.0 - d2 / 56.0)));
    (s, c)
}

/// (cos, sin) of θ + δ from (cos θ, sin θ) and (sin δ, cos δ).
#[inline]
fn rotate((c, s): (f64, f64), (sd, cd): (f64, f64)) -> (f64, f64) {
    (c * cd - s * sd, s * cd + c * sd)
}

/// One unicycle's RK4 step over `h` with constant (u, r), from a heading whose (cos, sin) is `cs0`.
///
/// The field (u cos θ, u sin θ, r) depends on θ alone and θ̇ = r is constant, so RK4's two midpoint
/// stages are both at θ + r h/2 and its last at θ + r h: evaluating the midpoint once is RK4 exactly.
/// The stage headings' cos/sin come from rotating by δ = r h/2. Returns (Δx, Δy, (cos, sin) at the end).
#[inline]
fn unicycle_rk4(u: f64, r: f64, cs0: (f64, f64), h: f64) -> (f64, f64, (f64, f64)) {
    let half = small_sin_cos(0.5 * r * h);
    let mid = rotate(cs0, half);
    let end = rotate(mid, half);
    let k = h / 6.0 * u;
    (k * (cs0.0 + 4.0 * mid.0 + end.0), k * (cs0.1 + 4.0 * mid.1 + end.1), end)
}

/// Periods between fresh evaluations of each heading's cos/sin; in between they are carried forward
/// by exact-to-rounding rotations, so at most this many roundings (≈ 10⁻¹⁴) accumulate.
const REFRESH_PERIODS: u32 = 64;

/// A first-order lag between commanded and actual (u, r), both robots: τ·v̇ = v_cmd − v.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorLag {
    /// τ (s).
    pub tau_s: f64,
    /// The actual speeds now. The robots start at rest.
    pub actual: Inputs,
}

/// One unicycle's step over `h` with its actual speeds (u₀, r₀) lagging towards the held command
/// (u_c, r_c) with time constant τ. The lag is solved exactly, u(t) = u_c + (u₀ − u_c)·e^{−t/τ} and
/// θ(t) = θ₀ + r_c·t + (r₀ − r_c)·τ·(1 − e^{−t/τ}); the position, whose rate u(t)·(cos θ(t), sin θ(t))
/// then depends on t alone, is RK4's (Simpson's) quadrature of it. Updates the pose (x, y, θ) and the
/// actual speeds (u, r) in place.
fn lagged_unicycle(
    (uc, rc): (f64, f64),
    (u, r): (&mut f64, &mut f64),
    (x, y, theta): (&mut f64, &mut f64, &mut f64),
    tau: f64,
    h: f64,
) {
    let (u0, r0) = (*u, *r);
    let at = |t: f64| {
        let decay = (-t / tau).exp();
        (uc + (u0 - uc) * decay, rc + (r0 - rc) * decay, rc * t + (r0 - rc) * tau * (1.0 - decay))
    };
    let (um, _, thm) = at(0.5 * h);
    let (ue, re, the) = at(h);
    let (s0, c0) = theta.sin_cos();
    let (sm, cm) = (*theta + thm).sin_cos();
    let (se, ce) = (*theta + the).sin_cos();
    let k = h / 6.0;
    *x += k * (u0 * c0 + 4.0 * um * cm + ue * ce);
    *y += k * (u0 * s0 + 4.0 * um * sm + ue * se);
    *theta += the;
    (*u, *r) = (ue, re);
}

/// Integrates the plant with RK4, `substeps` steps per control period.
#[derive(Clone, Debug)]
pub struct Integrator {
    substeps: u32,
    periods: u32,
    /// (θ, (cos θ, sin θ)) of each robot at the end of the last period.
    heading_l: (f64, (f64, f64)),
    heading_f: (f64, (f64, f64)),
    /// The wheel motors' lag, if the plant has one.
    lag: Option<MotorLag>,
    /// The traction- and torque-limited drive with the robots' actual speeds, if the plant has
    /// acceleration limits or the bar pushes the robots (it then carries the lag too).
    limited: Option<(super::drive::Drive, Inputs)>,
    /// How the bar's force and torque move the robots through their drives, if they do.
    push: Option<BarPush>,
}

/// The bar acting on the robots' bodies, not only on their sensors: its compression F pushes the
/// leader forward along the bar and the follower back, each through the component along its heading
/// (F·cos φ_l, −F·cos φ_f, over the robot's mass), and its torque T turns the follower (T over its
/// yaw inertia); the leader's hinge passes no torque. The lateral parts act at the wheel axle and
/// are held by the wheels. F and T are held over each substep.
#[derive(Clone, Copy, Debug)]
pub struct BarPush {
    /// The mass the bar's force accelerates (kg); infinite: none.
    pub mass_kg: f64,
    /// The follower's yaw inertia the torque accelerates (kg·m²); infinite: none.
    pub yaw_inertia_kgm2: f64,
    pub contact: Contact,
}

impl BarPush {
    /// The pushes (leader's u̇, follower's u̇, follower's ṙ) at state `s`.
    fn at(&self, s: &State) -> (f64, f64, f64) {
        let d = s.derive(&self.contact);
        (
            d.force * d.phi_l.cos() / self.mass_kg,
            -d.force * d.phi_f.cos() / self.mass_kg,
            d.torque / self.yaw_inertia_kgm2,
        )
    }
}

fn cos_sin(th: f64) -> (f64, f64) {
    let (s, c) = th.sin_cos();
    (c, s)
}

impl Integrator {
    /// An integrator taking `substeps` RK4 steps per control period.
    pub fn new(substeps: u32) -> Self {
        Integrator {
            substeps: substeps.max(1),
            periods: 0,
            heading_l: (f64::NAN, (1.0, 0.0)),
            heading_f: (f64::NAN, (1.0, 0.0)),
            lag: None,
            limited: None,
            push: None,
        }
    }

    /// The same, with the bar pushing the robots (see [`BarPush`]): `mass_kg` and `yaw_inertia_kgm2`
    /// (0: that one does not), through the motor lag and limits set before. The robots start at rest.
    pub fn with_bar_push(mut self, mass_kg: f64, yaw_inertia_kgm2: f64, contact: Contact) -> Self {
        use super::drive::{Axis, Drive};
        if mass_kg <= 0.0 && yaw_inertia_kgm2 <= 0.0 {
            return self;
        }
        let or_none = |v: f64| if v > 0.0 { v } else { f64::INFINITY };
        self.push = Some(BarPush { mass_kg: or_none(mass_kg), yaw_inertia_kgm2: or_none(yaw_inertia_kgm2), contact });
        if self.limited.is_none() {
            let axis = Axis { tau_s: self.lag.map_or(0.0, |l| l.tau_s), max_rate: f64::INFINITY };
            self.limited = Some((Drive { u: axis, r: axis }, Inputs::default()));
        }
        self
    }

    /// The same, with the wheels' acceleration limited to `max_accel_mps2` on u and
    /// `max_yaw_accel_radps2` on r (0: no limit on that one; both 0: none), through the motor lag set
    /// before (see [`super::drive`]). The robots start at rest.
    pub fn with_accel_limits(mut self, max_accel_mps2: f64, max_yaw_accel_radps2: f64) -> Self {
        use super::drive::{Axis, Drive};
        if max_accel_mps2 <= 0.0 && max_yaw_accel_radps2 <= 0.0 {
            return self;
        }
        let tau_s = self.lag.map_or(0.0, |l| l.tau_s);
        let limit = |a: f64| if a > 0.0 { a } else { f64::INFINITY };
        let drive = Drive {
            u: Axis { tau_s, max_rate: limit(max_accel_mps2) },
            r: Axis { tau_s, max_rate: limit(max_yaw_accel_radps2) },
        };
        self.limited = Some((drive, Inputs::default()));
        self
    }

    /// The same, with a first-order motor lag of `tau_s` (none when it is 0). The robots start at rest.
    pub fn with_motor_lag(mut self, tau_s: f64) -> Self {
        self.lag = (tau_s > 0.0).then_some(MotorLag { tau_s, actual: Inputs::default() });
        self
    }

    /// The robots' actual speeds: the lagged ones, or the command when there is no lag.
    pub fn actual(&self, commanded: &Inputs) -> Inputs {
        match (self.limited, self.lag) {
            (Some((_, actual)), _) => actual,
            (None, Some(l)) => l.actual,
            (None, None) => *commanded,
        }
    }

    fn start(cache: (f64, (f64, f64)), th: f64, refresh: bool) -> (f64, f64) {
        if refresh || cache.0.to_bits() != th.to_bits() {
            cos_sin(th)
        } else {
            cache.1
        }
    }

    /// Advances `s` by `dt` under inputs held constant.
    pub fn advance(&mut self, s: &mut State, inp: &Inputs, dt: f64) {
        let h = dt / self.substeps as f64;
        if let Some((drive, a)) = self.limited.as_mut() {
            for _ in 0..self.substeps {
                let (pl, pf, pr) = self.push.map_or((0.0, 0.0, 0.0), |p| p.at(s));
                let pose_l = (&mut s.x_l, &mut s.y_l, &mut s.theta_l);
                super::drive::step(drive, (inp.u_l, inp.r_l), (pl, 0.0), (&mut a.u_l, &mut a.r_l), pose_l, h);
                let pose_f = (&mut s.x_f, &mut s.y_f, &mut s.theta_f);
                super::drive::step(drive, (inp.u_f, inp.r_f), (pf, pr), (&mut a.u_f, &mut a.r_f), pose_f, h);
            }
            return;
        }
        if let Some(lag) = self.lag.as_mut() {
            let tau = lag.tau_s;
            let a = &mut lag.actual;
            for _ in 0..self.substeps {
                lagged_unicycle(
                    (inp.u_l, inp.r_l),
                    (&mut a.u_l, &mut a.r_l),
                    (&mut s.x_l, &mut s.y_l, &mut s.theta_l),
                    tau,
                    h,
                );
                lagged_unicycle(
                    (inp.u_f, inp.r_f),
                    (&mut a.u_f, &mut a.r_f),
                    (&mut s.x_f, &mut s.y_f, &mut s.theta_f),
                    tau,
                    h,
                );
            }
            return;
        }
        let refresh = self.periods % REFRESH_PERIODS == 0;
        self.periods = self.periods.wrapping_add(1);
        let mut csl = Self::start(self.heading_l, s.theta_l, refresh);
        let mut csf = Self::start(self.heading_f, s.theta_f, refresh);
        for _ in 0..self.substeps {
            let (dx, dy, end) = unicycle_rk4(inp.u_l, inp.r_l, csl, h);
            s.x_l += dx;
            s.y_l += dy;
            s.theta_l += inp.r_l * h;
            csl = end;
            let (dx, dy, end) = unicycle_rk4(inp.u_f, inp.r_f, csf, h);
            s.x_f += dx;
            s.y_f += dy;
            s.theta_f += inp.r_f * h;
            csf = end;
        }
        self.heading_l = (s.theta_l, csl);
        self.heading_f = (s.theta_f, csf);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rk4_matches_the_exact_arc() {
        // Constant (u, r): the exact solution is a circular arc of radius u/r.
        let (u, r, th0) = (0.7, 0.9, 0.3);
        let mut s = State { x_l: 0.0, y_l: 0.0, theta_l: th0, x_f: 0.0, y_f: 0.0, theta_f: 0.0 };
        let mut integ = Integrator::new(4);
        let inp = Inputs { u_l: u, r_l: r, u_f: 0.0, r_f: 0.0 };
        for _ in 0..100 {
            integ.advance(&mut s, &inp, 0.01);
        }
        let th1 = th0 + r * 1.0;
        let x = u / r * (th1.sin() - th0.sin());
        let y = -u / r * (th1.cos() - th0.cos());
        assert!((s.x_l - x).abs() < 1e-12 && (s.y_l - y).abs() < 1e-12, "{} {}", s.x_l - x, s.y_l - y);
        assert!((s.theta_l - th1).abs() < 1e-12);
    }

    #[test]
    fn motor_lag_matches_a_fine_euler_integration_and_settles_on_the_command() {
        // Reference: the lag and the unicycle together, by explicit Euler at a 1000× finer step.
        let tau = 0.02;
        let inp = Inputs { u_l: 0.8, r_l: -0.6, u_f: -0.3, r_f: 0.9 };
        let start = State { x_l: 1.0, y_l: 0.5, theta_l: 0.3, x_f: 0.0, y_f: 0.0, theta_f: -0.2 };
        let mut s = start;
        let mut integ = Integrator::new(1).with_motor_lag(tau);
        for _ in 0..200 {
            integ.advance(&mut s, &inp, 1e-3);
        }
        let (mut r, mut v) = (start, Inputs::default());
        let h = 1e-6;
        for _ in 0..200_000 {
            r.x_l += h * v.u_l * r.theta_l.cos();
            r.y_l += h * v.u_l * r.theta_l.sin();
            r.theta_l += h * v.r_l;
            r.x_f += h * v.u_f * r.theta_f.cos();
            r.y_f += h * v.u_f * r.theta_f.sin();
            r.theta_f += h * v.r_f;
            v.u_l += h / tau * (inp.u_l - v.u_l);
            v.r_l += h / tau * (inp.r_l - v.r_l);
            v.u_f += h / tau * (inp.u_f - v.u_f);
            v.r_f += h / tau * (inp.r_f - v.r_f);
        }
        for (a, b) in [(s.x_l, r.x_l), (s.y_l, r.y_l), (s.theta_l, r.theta_l), (s.x_f, r.x_f), (s.theta_f, r.theta_f)] {
            assert!((a - b).abs() < 2e-6, "{a} vs {b}");
        }
        // After 10 τ the actual speeds are the command to e⁻¹⁰.
        let act = integ.actual(&inp);
        assert!((act.u_l - 0.8).abs() < 0.8 * 5e-5 && (act.r_f - 0.9).abs() < 0.9 * 5e-5, "{act:?}");
        // No lag: the robots move as commanded, on the unchanged path.
        let plain = Integrator::new(1).with_motor_lag(0.0);
        assert_eq!(plain.actual(&inp), inp);
    }

    #[test]
    fn small_angle_sin_cos_is_exact_to_rounding() {
        for i in -1000..=1000 {
            let d = i as f64 * 1.0e-5;
            let (s, c) = small_sin_cos(d);
            assert!((s - d.sin()).abs() <= 2.0 * f64::EPSILON * d.abs().max(1e-300));
            assert!((c - d.cos()).abs() <= 2.0 * f64::EPSILON);
        }
    }

    #[test]
    fn contact_is_compression_only() {
        let c = Contact {
            force_stiffness_n_per_m: 500.0,
            torque_stiffness_nm: 40.0,
            natural_length_m: 1.0,
            max_compression_m: 0.1,
        };
        let s = State { x_l: 1.2, y_l: 0.0, theta_l: 0.0, x_f: 0.0, y_f: 0.0, theta_f: 0.0 };
        assert_eq!(s.derive(&c).force, 0.0);
        let s = State { x_l: 0.95, ..s };
        assert!((s.derive(&c).force - 25.0).abs() < 1e-9);
        let s = State { x_l: 0.85, ..s };
        assert!(s.derive(&c).contact_failure);
    }
}
