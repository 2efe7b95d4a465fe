//! Integrating the closed chain: its energies, the Runge–Kutta step, and [`Periods`], the plant over
//! control periods under held commands.

use super::*;

impl<const R: usize, const N: usize, const K: usize> ClosedChain<R, N, K> {
    /// Kinetic energy of robots and object.
    pub fn kinetic_energy(&self, s: &ChainState<N, K>) -> f64 {
        let i_w = self.object_inertia_world(&s.rot);
        let mut e = 0.5 * (self.object_mass_kg * s.v.norm_squared() + s.w.dot(&(i_w * s.w)));
        for (i, holder) in self.robots.iter().enumerate() {
            e += 0.5 * s.qd[i].dot(&(holder.chain.mass_matrix(&s.q[i]) * s.qd[i]));
        }
        e
    }

    /// Potential energy of robots and object in gravity.
    pub fn potential_energy(&self, s: &ChainState<N, K>) -> f64 {
        let mut e = -self.object_mass_kg * self.gravity.dot(&s.p);
        for (i, holder) in self.robots.iter().enumerate() {
            e += holder.chain.potential_energy(&s.q[i]);
        }
        e
    }

    /// One step of `h` seconds under constant joint torques, with [`Self::integrator`]. The
    /// orientation is carried as a rotation vector δ relative to the step's start, R = exp(δ) R₀
    /// with δ̇ = ω (exact for a fixed rotation axis, second order otherwise).
    pub fn step(&self, s: &ChainState<N, K>, tau: &[SVector<f64, N>; K], h: f64) -> Option<ChainState<N, K>> {
        let mut scratch = Factored::zeroed();
        let start = self.solve_in(s, tau, &mut scratch)?;
        self.step_from(s, tau, h, &start, &mut scratch)
    }

    /// [`Self::step`] with the solution at its start already at hand (its accelerations are k₁), so
    /// a caller that needed it anyway does not solve the same system twice; each stage's
    /// factorisation is made in `scratch`.
    pub fn step_from(
        &self,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
        h: f64,
        start: &Solved<R, N, K>,
        scratch: &mut Factored<R, N, K>,
    ) -> Option<ChainState<N, K>> {
        #[derive(Clone, Copy)]
        struct Y<const N: usize, const K: usize> {
            q: [SVector<f64, N>; K],
            qd: [SVector<f64, N>; K],
            p: Vector3<f64>,
            delta: Vector3<f64>,
            v: Vector3<f64>,
            w: Vector3<f64>,
        }
        let r0 = s.rot;
        let to_state = |y: &Y<N, K>| ChainState {
            q: y.q,
            qd: y.qd,
            p: y.p,
            rot: *Rotation3::new(y.delta).matrix() * r0,
            v: y.v,
            w: y.w,
        };
        let rate = |y: &Y<N, K>, d: &Solved<R, N, K>| -> Y<N, K> {
            let acc = expand(&d.xdd);
            Y {
                q: y.qd,
                qd: d.qdd,
                p: y.v,
                delta: y.w,
                v: Vector3::new(acc[0], acc[1], acc[2]),
                w: Vector3::new(acc[3], acc[4], acc[5]),
            }
        };
        let mut deriv = |y: &Y<N, K>| -> Option<Y<N, K>> { Some(rate(y, &self.solve_in(&to_state(y), tau, scratch)?)) };
        let add = |y: &Y<N, K>, d: &Y<N, K>, k: f64| Y {
            q: std::array::from_fn(|i| y.q[i] + d.q[i] * k),
            qd: std::array::from_fn(|i| y.qd[i] + d.qd[i] * k),
            p: y.p + d.p * k,
            delta: y.delta + d.delta * k,
            v: y.v + d.v * k,
            w: y.w + d.w * k,
        };
        let y0 = Y { q: s.q, qd: s.qd, p: s.p, delta: Vector3::zeros(), v: s.v, w: s.w };
        // At the start δ = 0, so to_state(y0) is `s` exactly: k₁ is `start`'s.
        let k1 = rate(&y0, start);
        let k2 = deriv(&add(&y0, &k1, h / 2.0))?;
        let mut out = y0;
        match self.integrator {
            Integrator::Rk4 => {
                let k3 = deriv(&add(&y0, &k2, h / 2.0))?;
                let k4 = deriv(&add(&y0, &k3, h))?;
                for (k, w) in [(&k1, 1.0), (&k2, 2.0), (&k3, 2.0), (&k4, 1.0)] {
                    out = add(&out, k, h * w / 6.0);
                }
            }
            Integrator::Rk3 => {
                let k3 = deriv(&add(&y0, &k2, h * 0.75))?;
                for (k, w) in [(&k1, 2.0), (&k2, 3.0), (&k3, 4.0)] {
                    out = add(&out, k, h * w / 9.0);
                }
            }
        }
        Some(to_state(&out))
    }
}

/// The plant over control periods under held commands: the factorisation at the last sample (which
/// does not depend on the torques, so the period's first solve reuses it) and the work spaces of the
/// integrator's stages, kept between periods.
pub struct Periods<const R: usize, const N: usize, const K: usize = 2> {
    /// The factorisation at the sample, when it was made (else the dense solve is taken).
    at_sample: Option<Box<Factored<R, N, K>>>,
    /// The next sample's factorisation, made before it is known that the period ended well.
    spare: Box<Factored<R, N, K>>,
    stage: Box<Factored<R, N, K>>,
}

impl<const R: usize, const N: usize, const K: usize> Periods<R, N, K> {
    /// From the sample state `s`.
    pub fn new(plant: &ClosedChain<R, N, K>, s: &ChainState<N, K>) -> Self {
        Periods { at_sample: plant.factor(s), spare: Factored::zeroed(), stage: Factored::zeroed() }
    }

    /// The largest grasp error |e_i| at the sample `s` (any robot, any task row): the sample's
    /// factorisation has it, else it is computed.
    pub fn grasp_error(&self, plant: &ClosedChain<R, N, K>, s: &ChainState<N, K>) -> f64 {
        match &self.at_sample {
            Some(f) => f.grasp_error(),
            None => (0..K).map(|i| plant.grasp_error(s, i).abs().max()).fold(0.0, f64::max),
        }
    }

    /// The solution at the sample `s` under `tau`, from the sample's factorisation.
    pub fn at_sample(
        &self,
        plant: &ClosedChain<R, N, K>,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
    ) -> Option<Solved<R, N, K>> {
        plant.solve_with(self.at_sample.as_deref(), s, tau)
    }

    /// One period from the sample `s` under `tau` held, in `substeps` steps of `h`, from the
    /// solution at the sample `start` ([`Self::at_sample`]): the next sample's state and its
    /// solution under the same `tau` (what the wrists read there), whose factorisation the next
    /// period's [`Self::at_sample`] reuses. `None` where a solve has no finite solution.
    pub fn advance(
        &mut self,
        plant: &ClosedChain<R, N, K>,
        s: &ChainState<N, K>,
        tau: &[SVector<f64, N>; K],
        (h, substeps): (f64, u32),
        start: &Solved<R, N, K>,
    ) -> Option<(ChainState<N, K>, Solved<R, N, K>)> {
        let mut next = plant.step_from(s, tau, h, start, &mut self.stage)?;
        for _ in 1..substeps {
            let first = plant.solve_in(&next, tau, &mut self.stage)?;
            next = plant.step_from(&next, tau, h, &first, &mut self.stage)?;
        }
        let ok = plant.factor_into(&next, &mut self.spare);
        let read = plant.solve_with(ok.then_some(&*self.spare), &next, tau)?;
        if ok {
            match self.at_sample.as_mut() {
                Some(f) => std::mem::swap(f, &mut self.spare),
                None => self.at_sample = Some(std::mem::replace(&mut self.spare, Factored::zeroed())),
            }
        } else {
            self.at_sample = None;
        }
        Some((next, read))
    }
}
