//! Inverse dynamics by recursive Newton–Euler (Luh, Walker and Paul; Featherstone ch. 5; Pinocchio's
//! `rnea`) in world axes: τ = M(q)q̈ + C(q, q̇)q̇ + G(q) of (3.5), the end effector's bias
//! acceleration J̇ q̇ of (3.4), and from them G(q), C(q, q̇)q̇ and the potential energy that checks G.

use nalgebra::{Matrix4, SVector, Vector3};

use super::kinematics::{from_frames, Bodies};
use super::linalg::{add, col, cross, dot, mat_vec, scale, sub};
use super::{Chain, Joint, Kinematics, Scalar};

impl<T: Scalar, const N: usize> Chain<T, N> {
    /// Inverse dynamics τ = M(q)q̈ + C(q, q̇)q̇ + G(q) by recursive Newton–Euler, with gravity `g`.
    pub fn inverse_dynamics(
        &self,
        q: &SVector<T, N>,
        qd: &SVector<T, N>,
        qdd: &SVector<T, N>,
        g: &Vector3<T>,
    ) -> SVector<T, N> {
        let k = self.kinematics(q);
        self.rnea(&k, &self.bodies(&k), &mut [(Vector3::zeros(), Vector3::zeros()); N], qd, qdd, g).0
    }

    /// Recursive Newton–Euler from frames already computed by [`Self::frames`]: the joint torques
    /// M q̈ + C q̇ + G (with gravity `g`), and the end effector's spatial acceleration (v̇; ω̇) =
    /// J q̈ + J̇ q̇ of its origin, without gravity (with q̈ = 0 this is the bias J̇ q̇ of (3.4)).
    pub fn newton_euler_at(
        &self,
        f: &[Matrix4<T>; N],
        qd: &SVector<T, N>,
        qdd: &SVector<T, N>,
        g: &Vector3<T>,
    ) -> (SVector<T, N>, SVector<T, 6>) {
        let k = from_frames(f);
        self.rnea(&k, &self.bodies(&k), &mut [(Vector3::zeros(), Vector3::zeros()); N], qd, qdd, g)
    }

    /// Recursive Newton–Euler in world axes (3.5): forward pass for each link's angular
    /// velocity/acceleration and origin acceleration (gravity as a base acceleration of −g), then
    /// the backward pass for the wrench through each joint, about its axis point.
    pub(super) fn rnea(
        &self,
        k: &Kinematics<T, N>,
        b: &Bodies<T, N>,
        wrench: &mut [(Vector3<T>, Vector3<T>); N],
        qd: &SVector<T, N>,
        qdd: &SVector<T, N>,
        g: &Vector3<T>,
    ) -> (SVector<T, N>, SVector<T, 6>) {
        let mut w = Vector3::zeros();
        let mut dw = Vector3::zeros();
        let mut a_o = -g;
        let (mut z_prev, mut o_prev) = self.axis(k, 0);
        // Each link's force m a_c and moment I ω̇ + ω × Iω about its centre.
        for (i, l) in self.links.iter().enumerate() {
            let o = k.frames[i].pos;
            let p = sub(&o, &o_prev);
            let zq = scale(&z_prev, qd[i]);
            match l.joint {
                Joint::Revolute => {
                    let w_new = add(&w, &zq);
                    dw = add(&add(&dw, &scale(&z_prev, qdd[i])), &cross(&w, &zq));
                    w = w_new;
                    a_o = add(&add(&a_o, &cross(&dw, &p)), &cross(&w, &cross(&w, &p)));
                }
                Joint::Prismatic => {
                    let two = T::one() + T::one();
                    let a = add(&add(&a_o, &cross(&dw, &p)), &cross(&w, &cross(&w, &p)));
                    a_o = add(&add(&a, &scale(&z_prev, qdd[i])), &scale(&cross(&w, &zq), two));
                }
            }
            let pc = sub(&b.links[i].com, &o);
            let a_c = add(&add(&a_o, &cross(&dw, &pc)), &cross(&w, &cross(&w, &pc)));
            let iw = &b.links[i].inertia;
            o_prev = o;
            z_prev = col(&k.frames[i].rot, 2);
            wrench[i] = (scale(&a_c, l.mass), add(&mat_vec(iw, &dw), &cross(&w, &mat_vec(iw, &w))));
        }
        let mut tau = SVector::<T, N>::zeros();
        let mut f_next = Vector3::zeros();
        let mut n_next = Vector3::zeros();
        let mut o_next = Vector3::zeros();
        for i in (0..N).rev() {
            // The wrench link i needs, about origin i−1 (the joint's axis point).
            let (z, o_joint) = self.axis(k, i);
            let (force, moment) = &wrench[i];
            let f_i = add(force, &f_next);
            let n_i = add(
                &add(moment, &cross(&sub(&b.links[i].com, &o_joint), force)),
                &add(&n_next, &cross(&sub(&o_next, &o_joint), &f_next)),
            );
            tau[i] = match self.links[i].joint {
                Joint::Revolute => dot(&z, &n_i),
                Joint::Prismatic => dot(&z, &f_i),
            };
            f_next = f_i;
            n_next = n_i;
            o_next = o_joint;
        }
        let acc = add(&a_o, g);
        (tau, SVector::<T, 6>::new(acc.x, acc.y, acc.z, dw.x, dw.y, dw.z))
    }

    /// G(q): the joint torques that hold the chain still under its gravity (3.5).
    pub fn gravity_torque(&self, q: &SVector<T, N>) -> SVector<T, N> {
        let z = SVector::<T, N>::zeros();
        self.inverse_dynamics(q, &z, &z, &self.gravity)
    }

    /// C(q, q̇)q̇: the Coriolis and centrifugal torques (3.5).
    pub fn coriolis(&self, q: &SVector<T, N>, qd: &SVector<T, N>) -> SVector<T, N> {
        let z = SVector::<T, N>::zeros();
        self.inverse_dynamics(q, qd, &z, &Vector3::zeros())
    }

    /// The chain's potential energy Σ −mᵢ gᵀcᵢ (for checks of G).
    pub fn potential_energy(&self, q: &SVector<T, N>) -> T {
        let k = self.kinematics(q);
        let b = self.bodies(&k);
        let mut e = T::zero();
        for (i, l) in self.links.iter().enumerate() {
            e -= dot(&self.gravity, &b.links[i].com) * l.mass;
        }
        e
    }
}
