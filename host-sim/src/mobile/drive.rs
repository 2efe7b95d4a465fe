//! A traction- and torque-limited wheel drive between a robot's commanded and actual (u, r), and
//! the push of the bar on the robot it drives.
//!
//! Each of the two speeds v (u, then r) follows its held command v_c through an optional first-order
//! lag τ (the motors' bandwidth) and an optional limit a on the rate the wheels give (traction: a
//! wheel cannot push a robot harder than μ·g; torque: a motor of stall torque τ_m on a wheel of radius
//! R accelerates a robot of mass m at most at 2τ_m/(m·R); the smaller of the two is the limit). An
//! external push f (the bar's force along the heading over the robot's mass, or its torque over the
//! yaw inertia; units of v per second) acts on the body too. The wheels' speed loop, which has an
//! integral as a motor drive's has, counters the push as far as traction lets it:
//!
//! v̇ = clamp((v_c − v)/τ − f, −a, a) + f
//!
//! so that a push within the limit leaves the lag's response unchanged (a steady push does not make
//! the robot creep), one during a start at the limit slows or speeds the ramp by f, and one past the
//! limit (|f| > a) makes the robot slide. With f = 0 it is v̇ = clamp((v_c − v)/τ, −a, a), or with no
//! lag v̇ = ±a until v = v_c: the kinematic unicycle of (2.2)–(2.3) behind a lag and a limit.
//!
//! Under a held command and push the solution is piecewise in closed form ([`Course`]): a ramp at
//! ±a + f while the wheels' gap |v_c − v − f·τ| exceeds a·τ, then the lag's exponential towards v_c
//! (with no lag, the command itself), and, only when the push overpowers the wheels, a slide at
//! f ∓ a once the gap leaves the band on the other side. [`Course::at`] gives the speed and its
//! integral at any time; the pose of a unicycle, whose rate u(t)·(cos θ(t), sin θ(t)) with
//! θ(t) = θ₀ + ∫r then depends on t alone, is Simpson's quadrature of it on each piece between the
//! kinks ([`step`]).

/// One speed's drive: its lag and its rate limit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    /// τ of the first-order lag (s); 0: none.
    pub tau_s: f64,
    /// The largest |v̇| the wheels give (units of v per second); `f64::INFINITY`: none.
    pub max_rate: f64,
}

/// How a speed moves on one piece of its course.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Regime {
    /// At a constant rate (the wheels at their limit, plus the push).
    Ramp(f64),
    /// The lag towards v_c.
    Lag,
    /// At the command (no lag, and the wheels hold the push).
    Command,
}

/// One speed over a step under a held command and push: at most three pieces, each from its start
/// time, speed and integral of the speed.
#[derive(Clone, Copy, Debug)]
pub struct Course {
    pieces: [(f64, f64, f64, Regime); 3],
    n: usize,
    vc: f64,
    tau_s: f64,
}

impl Axis {
    /// The course of a speed from `v0` under the held command `vc` and push `push`, its kinks found
    /// up to `horizon`.
    pub fn course(&self, v0: f64, vc: f64, push: f64, horizon: f64) -> Course {
        let (a, tau) = (self.max_rate, self.tau_s);
        let mut c = Course { pieces: [(0.0, v0, 0.0, Regime::Command); 3], n: 0, vc, tau_s: tau };
        let ramp = |s: f64| Regime::Ramp(s * a + push);
        // The push wins over the wheels: past the band, on the side it pushes towards.
        let slide = ramp(-push.signum());
        // The wheels answer the gap the push leaves them: v_c − v − f·τ.
        let shift = push * tau;
        let gap = vc - v0 - shift;
        let mut regime = if !a.is_finite() {
            if tau > 0.0 {
                Regime::Lag
            } else {
                Regime::Command
            }
        } else if gap.abs() > a * tau {
            ramp(gap.signum())
        } else if tau > 0.0 {
            Regime::Lag
        } else if push.abs() <= a {
            Regime::Command
        } else {
            slide
        };
        let (mut t, mut v, mut i) = (0.0, v0, 0.0);
        while c.n < 3 {
            c.pieces[c.n] = (t, v, i, regime);
            c.n += 1;
            let g = vc - v - shift;
            // When this piece ends, where the speed then is, and what follows.
            let (dt, v_end, next) = match regime {
                Regime::Ramp(_) => {
                    let s = g.signum();
                    let closing = a + s * push;
                    if g.abs() <= a * tau || closing <= 0.0 {
                        break;
                    }
                    let dt = (g.abs() - a * tau) / closing;
                    let v_end = vc - shift - s * a * tau;
                    (
                        dt,
                        v_end,
                        if tau > 0.0 {
                            Regime::Lag
                        } else if push.abs() <= a {
                            Regime::Command
                        } else {
                            slide
                        },
                    )
                }
                Regime::Lag if a.is_finite() && push.abs() > a => {
                    let b = -push.signum() * a * tau;
                    let dt = tau * ((g + push * tau) / (b + push * tau)).ln().max(0.0);
                    (dt, vc - shift - b, slide)
                }
                _ => break,
            };
            if dt.is_nan() || t + dt >= horizon {
                break;
            }
            i = c.at_piece(c.n - 1, t + dt).1;
            t += dt;
            v = v_end;
            regime = next;
        }
        c
    }

    /// The speed at `t` from `v0` under the held command `vc` (no push), and its integral over (0, t).
    pub fn at(&self, v0: f64, vc: f64, t: f64) -> (f64, f64) {
        self.course(v0, vc, 0.0, t).at(t)
    }
}

impl Course {
    /// The times after 0 at which the speed's regime changes, in order.
    pub fn kinks(&self) -> impl Iterator<Item = f64> + '_ {
        self.pieces[1..self.n].iter().map(|p| p.0)
    }

    fn at_piece(&self, k: usize, t: f64) -> (f64, f64) {
        let (t0, v0, i0, regime) = self.pieces[k];
        let dt = t - t0;
        match regime {
            Regime::Ramp(rate) => (v0 + rate * dt, i0 + v0 * dt + 0.5 * rate * dt * dt),
            Regime::Command => (self.vc, i0 + self.vc * dt),
            Regime::Lag => {
                let w = self.vc;
                let decay = (-dt / self.tau_s).exp();
                (w - (w - v0) * decay, i0 + w * dt - (w - v0) * self.tau_s * (1.0 - decay))
            }
        }
    }

    /// The speed at `t` and its integral over (0, t). At a kink the piece that starts there is used,
    /// so that a quadrature over (0, h) sees no jump at its first node.
    pub fn at(&self, t: f64) -> (f64, f64) {
        let k = (1..self.n).rev().find(|&k| self.pieces[k].0 <= t).unwrap_or(0);
        self.at_piece(k, t)
    }
}

/// Both robots' drive: the limits on u and on r, the same for the two robots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Drive {
    pub u: Axis,
    pub r: Axis,
}

/// One unicycle over `h`: its actual speeds (u, r) driven towards the held command (u_c, r_c) under
/// the held pushes (f_u, f_r) (m/s², rad/s²), its pose (x, y, θ) moved with them; both updated in
/// place.
pub fn step(
    drive: &Drive,
    (uc, rc): (f64, f64),
    (fu, fr): (f64, f64),
    (u, r): (&mut f64, &mut f64),
    (x, y, theta): (&mut f64, &mut f64, &mut f64),
    h: f64,
) {
    let cu = drive.u.course(*u, uc, fu, h);
    let cr = drive.r.course(*r, rc, fr, h);
    let mut cuts = [h; 6];
    cuts[0] = 0.0;
    for (slot, k) in cuts[1..].iter_mut().zip(cu.kinks().chain(cr.kinks())) {
        *slot = k.min(h);
    }
    cuts.sort_by(f64::total_cmp);
    let rate = |t: f64| {
        let (ut, _) = cu.at(t);
        let (_, turned) = cr.at(t);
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
    let (ue, _) = cu.at(h);
    let (re, turned) = cr.at(h);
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
        assert_eq!(a.course(0.0, 1.3, 0.0, 1.0).kinks().collect::<Vec<_>>(), [0.65]);
        let (v, d) = a.at(0.0, 1.3, 0.2);
        assert!((v - 0.4).abs() < 1e-15 && (d - 0.04).abs() < 1e-15, "{v} {d}");
        let (v, d) = a.at(0.0, 1.3, 1.0);
        assert!((v - 1.3).abs() < 1e-15 && (d - (0.5 * 2.0 * 0.65 * 0.65 + 1.3 * 0.35)).abs() < 1e-12, "{v} {d}");
        // Braking is limited alike.
        assert_eq!(a.at(1.0, -1.0, 0.5).0, 0.0);
    }

    #[test]
    fn the_limited_lag_matches_a_fine_euler_integration_of_its_equation() {
        // v̇ = clamp((v_c − v)/τ, −a, a) (no push) by explicit Euler at 1 µs, against the closed form.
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
            step(&drive, (uc, rc), (0.0, 0.0), (&mut u, &mut r), (&mut x, &mut y, &mut th), 1e-3);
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
        step(&drive, (0.5, 0.0), (0.0, 0.0), (&mut u, &mut r), (&mut x, &mut y, &mut th), 0.1);
        assert_eq!((u, r, th), (0.5, 0.0, 0.0));
        assert!((x - 0.05).abs() < 1e-15 && y == 0.0);
    }

    /// v̇ = clamp((v_c − v)/τ − f, −a, a) + f by explicit Euler at 1 µs from `v0` over `t`: (v, ∫v).
    fn euler(axis: Axis, v0: f64, vc: f64, f: f64, t: f64) -> (f64, f64) {
        let (mut v, mut i, h) = (v0, 0.0, 1e-6);
        for _ in 0..(t / h).round() as u64 {
            i += h * v;
            let wheels = ((vc - v) / axis.tau_s - f).clamp(-axis.max_rate, axis.max_rate);
            v += h * (wheels + f);
        }
        (v, i)
    }

    #[test]
    fn a_pushed_drive_matches_a_fine_euler_integration_in_every_regime() {
        // (τ, a, v₀, v_c, f): a push that slows the ramp, one that speeds it, one against the lag
        // within the wheels' limit (countered: the speed stays), and two that overpower the wheels
        // (|f| > a: the robot slides once the gap leaves the band), from either side.
        for (tau, a, v0, vc, f) in [
            (0.01, 6.0, 0.0, 1.3, -1.5),
            (0.01, 6.0, 0.0, 1.3, 2.0),
            (0.02, 6.0, 0.5, 0.5, -3.0),
            (0.02, 2.0, 0.0, 0.4, -5.0),
            (0.02, 2.0, 1.0, 0.0, 3.0),
            (0.02, f64::INFINITY, 0.0, 0.8, -4.0),
        ] {
            let axis = Axis { tau_s: tau, max_rate: a };
            for t in [0.01, 0.05, 0.2, 0.4] {
                let (v, i) = axis.course(v0, vc, f, t).at(t);
                let (ev, ei) = euler(axis, v0, vc, f, t);
                assert!(
                    (v - ev).abs() < 1e-4 && (i - ei).abs() < 1e-6,
                    "τ {tau} a {a} f {f} t {t}: {v} vs {ev}, {i} vs {ei}"
                );
            }
        }
    }

    #[test]
    fn a_push_within_the_wheels_limit_is_countered_and_one_past_it_slides_the_robot() {
        let axis = Axis { tau_s: 0.01, max_rate: 6.0 };
        assert_eq!(axis.course(1.0, 1.0, -5.9, 1.0).at(1.0).0, 1.0);
        // Past the limit the wheels give all they have at once, and the robot slides at f + a.
        let (v, d) = axis.course(1.0, 1.0, -8.0, 1.0).at(1.0);
        assert!((v - (1.0 - 2.0)).abs() < 1e-12 && (d - (1.0 - 1.0)).abs() < 1e-12, "{v} {d}");
        // With no lag the wheels hold the command against it, and give way to one past their limit.
        let stiff = Axis { tau_s: 0.0, max_rate: 6.0 };
        assert_eq!(stiff.course(1.0, 1.0, -5.0, 1.0).at(0.5).0, 1.0);
        let (v, _) = stiff.course(1.0, 1.0, -8.0, 1.0).at(0.5);
        assert!((v - (1.0 - 0.5 * 2.0)).abs() < 1e-12, "{v}");
    }
}
