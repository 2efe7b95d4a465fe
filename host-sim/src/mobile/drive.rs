//! A traction- and torque-limited wheel drive between a robot's commanded and actual (u, r).
//!
//! Each of the two speeds v (u, then r) follows its held command v_c through an optional first-order
//! lag τ (the motors' bandwidth) and an optional limit a on its rate (traction: a wheel cannot push a
//! robot harder than μ·g; torque: a motor of stall torque τ_m on a wheel of radius R accelerates a
//! robot of mass m at most at 2τ_m/(m·R); the smaller of the two is the limit):
//!
//! v̇ = clamp((v_c − v)/τ, −a, a), or, with no lag, v̇ = ±a until v = v_c.
//!
//! Under a held command its solution is piecewise in closed form: a ramp at ±a while the lag asks
//! for more than a (from v₀ until |v_c − v| = a·τ), then the lag's exponential (or, with no lag, the
//! command itself). [`Axis::at`] gives the speed and its integral at any time; the pose of a
//! unicycle, whose rate u(t)·(cos θ(t), sin θ(t)) with θ(t) = θ₀ + ∫r then depends on t alone, is
//! Simpson's quadrature of it on each piece between the kinks ([`step`]).

/// One speed's drive: its lag and its rate limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// τ of the first-order lag (s); 0: none.
    pub tau_s: f64,
    /// The largest |v̇| (units of v per second); `f64::INFINITY`: none.
    pub max_rate: f64,
}

impl Axis {
    /// When the ramp from `v0` towards `vc` ends (the time from which the lag, or the command, takes
    /// over); 0 when there is none.
    pub fn ramp_end(&self, v0: f64, vc: f64) -> f64 {
        let gap = (vc - v0).abs();
        if !self.max_rate.is_finite() {
            return 0.0;
        }
        ((gap - self.max_rate * self.tau_s) / self.max_rate).max(0.0)
    }

    /// The speed at `t` from `v0` under the held command `vc`, and its integral over (0, t).
    pub fn at(&self, v0: f64, vc: f64, t: f64) -> (f64, f64) {
        let t1 = self.ramp_end(v0, vc);
        let ramp = self.max_rate.min(f64::MAX) * (vc - v0).signum();
        // With no ramp the speed at t = 0 is the limit from the right (with neither lag nor limit,
        // the command itself), so that a quadrature over (0, h) sees no jump at its first node.
        if t1 > 0.0 && t <= t1 {
            return (v0 + ramp * t, v0 * t + 0.5 * ramp * t * t);
        }
        let v1 = v0 + ramp * t1;
        let i1 = v0 * t1 + 0.5 * ramp * t1 * t1;
        let dt = t - t1;
        if self.tau_s <= 0.0 {
            return (vc, i1 + vc * dt);
        }
        let gap = vc - v1;
        let decay = (-dt / self.tau_s).exp();
        (vc - gap * decay, i1 + vc * dt - gap * self.tau_s * (1.0 - decay))
    }
}

/// Both robots' drive: the limits on u and on r, the same for the two robots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    pub u: Axis,
    pub r: Axis,
}

/// One unicycle over `h`: its actual speeds (u, r) driven towards the held command (u_c, r_c), its
/// pose (x, y, θ) moved with them; both updated in place.
pub fn step(
    drive: &Drive,
    (uc, rc): (f64, f64),
    (u, r): (&mut f64, &mut f64),
    (x, y, theta): (&mut f64, &mut f64, &mut f64),
    h: f64,
) {
    let (u0, r0) = (*u, *r);
    let mut cuts = [0.0, drive.u.ramp_end(u0, uc).min(h), drive.r.ramp_end(r0, rc).min(h), h];
    cuts.sort_by(f64::total_cmp);
    let rate = |t: f64| {
        let (ut, _) = drive.u.at(u0, uc, t);
        let (_, turned) = drive.r.at(r0, rc, t);
        let (s, c) = (*theta + turned).sin_cos();
        (ut * c, ut * s)
    };
    let (mut dx, mut dy) = (0.0, 0.0);
    for w in cuts.windows(2) {
        let (a, b) = (w[0], w[1]);
        if b <= a {
            continue;
        }
        let (fa, fm, fb) = (rate(a), rate(0.5 * (a + b)), rate(b));
        let k = (b - a) / 6.0;
        dx += k * (fa.0 + 4.0 * fm.0 + fb.0);
        dy += k * (fa.1 + 4.0 * fm.1 + fb.1);
    }
    let (ue, _) = drive.u.at(u0, uc, h);
    let (re, turned) = drive.r.at(r0, rc, h);
    *x += dx;
    *y += dy;
    *theta += turned;
    (*u, *r) = (ue, re);
}

#[cfg(test)]
mod tests {
    use super::*;

    const FREE: Axis = Axis { tau_s: 0.0, max_rate: f64::INFINITY };

    #[test]
    fn a_limited_start_ramps_then_holds_the_command() {
        // From rest to 1.3 m/s at 2 m/s²: 0.4 m/s after 0.2 s, the command from 0.65 s on; the
        // distance is ½·a·t² on the ramp, then the command's.
        let a = Axis { tau_s: 0.0, max_rate: 2.0 };
        assert_eq!(a.ramp_end(0.0, 1.3), 0.65);
        let (v, d) = a.at(0.0, 1.3, 0.2);
        assert!((v - 0.4).abs() < 1e-15 && (d - 0.04).abs() < 1e-15, "{v} {d}");
        let (v, d) = a.at(0.0, 1.3, 1.0);
        assert!((v - 1.3).abs() < 1e-15 && (d - (0.5 * 2.0 * 0.65 * 0.65 + 1.3 * 0.35)).abs() < 1e-12, "{v} {d}");
        // Braking is limited alike.
        assert_eq!(a.at(1.0, -1.0, 0.5).0, 0.0);
    }

    #[test]
    fn the_limited_lag_matches_a_fine_euler_integration_of_its_equation() {
        // v̇ = clamp((v_c − v)/τ, −a, a) by explicit Euler at 1 µs, against the closed form.
        for (tau, a, v0, vc) in [(0.02, 5.0, 0.0, 1.3), (0.05, 1.0, 0.8, -0.4), (0.02, 100.0, 0.0, 0.5)] {
            let axis = Axis { tau_s: tau, max_rate: a };
            let (mut v, mut i) = (v0, 0.0);
            let h = 1e-6;
            for k in 1..=400_000 {
                i += h * v;
                v += h * ((vc - v) / tau).clamp(-a, a);
                if k % 50_000 == 0 {
                    let (vt, it) = axis.at(v0, vc, k as f64 * h);
                    assert!((vt - v).abs() < 1e-4 && (it - i).abs() < 1e-5, "τ {tau} a {a}: {vt} vs {v}, {it} vs {i}");
                }
            }
        }
    }

    #[test]
    fn with_no_limit_and_a_lag_it_is_the_lag() {
        let lag = Axis { tau_s: 0.02, max_rate: f64::INFINITY };
        let (v, i) = lag.at(0.2, 1.0, 0.03);
        let decay = (-0.03f64 / 0.02).exp();
        assert!((v - (1.0 - 0.8 * decay)).abs() < 1e-15);
        assert!((i - (0.03 - 0.8 * 0.02 * (1.0 - decay))).abs() < 1e-15);
    }

    #[test]
    fn a_limited_unicycle_matches_a_fine_euler_integration() {
        let drive = Drive { u: Axis { tau_s: 0.02, max_rate: 3.0 }, r: Axis { tau_s: 0.02, max_rate: 8.0 } };
        let (uc, rc) = (1.2, -1.5);
        let (mut u, mut r, mut x, mut y, mut th) = (0.0, 0.0, 1.0, -0.5, 0.3);
        for _ in 0..500 {
            step(&drive, (uc, rc), (&mut u, &mut r), (&mut x, &mut y, &mut th), 1e-3);
        }
        let (mut eu, mut er, mut ex, mut ey, mut eth) = (0.0f64, 0.0f64, 1.0f64, -0.5f64, 0.3f64);
        let h = 1e-6;
        for _ in 0..500_000 {
            ex += h * eu * eth.cos();
            ey += h * eu * eth.sin();
            eth += h * er;
            eu += h * ((uc - eu) / 0.02).clamp(-3.0, 3.0);
            er += h * ((rc - er) / 0.02).clamp(-8.0, 8.0);
        }
        for (a, b) in [(x, ex), (y, ey), (th, eth), (u, eu), (r, er)] {
            assert!((a - b).abs() < 5e-6, "{a} vs {b}");
        }
    }

    #[test]
    fn with_no_limit_and_no_lag_the_robot_moves_as_commanded() {
        let drive = Drive { u: FREE, r: FREE };
        let (mut u, mut r, mut x, mut y, mut th) = (0.0, 0.0, 0.0, 0.0, 0.0);
        step(&drive, (0.5, 0.0), (&mut u, &mut r), (&mut x, &mut y, &mut th), 0.1);
        assert_eq!((u, r, th), (0.5, 0.0, 0.0));
        assert!((x - 0.05).abs() < 1e-15 && y == 0.0);
    }
}
