//! The joint-space inertia M(q) of (3.5) by the composite-rigid-body algorithm (Featherstone, *Rigid
//! Body Dynamics Algorithms*, ch. 6; Pinocchio's `crba`), written in world axes against the end
//! effector's Jacobian columns, and the textbook sum M = Σᵢ mᵢ J_vᵢᵀ J_vᵢ + J_ωᵢᵀ Rᵢ Iᵢ Rᵢᵀ J_ωᵢ kept
//! as its reference.

use nalgebra::{Matrix3, Matrix4, SMatrix, SVector, Vector3};

use super::kinematics::{from_frames, Bodies};
use super::linalg::{add, cross, dot, mat_vec, parallel_axis, scale, sub};
use super::{Chain, Joint, Kinematics, Scalar};

impl<T: Scalar, const N: usize> Chain<T, N> {
    /// M(q) by the composite-rigid-body algorithm (3.5).
    pub fn mass_matrix(&self, q: &SVector<T, N>) -> SMatrix<T, N, N> {
        let k = self.kinematics(q);
        self.crba(&k, &self.bodies(&k), &self.jacobian_of(&k))
    }

    pub(super) fn crba(&self, k: &Kinematics<T, N>, b: &Bodies<T, N>, jac: &SMatrix<T, 6, N>) -> SMatrix<T, N, N> {
        let mut m = SMatrix::<T, N, N>::zeros();
        self.crba_into(k, b, jac, &mut m);
        m
    }

    /// [`Self::mass_matrix`] from frames already computed by [`Self::frames`].
    pub fn mass_matrix_at(&self, f: &[Matrix4<T>; N]) -> SMatrix<T, N, N> {
        let k = from_frames(f);
        self.crba(&k, &self.bodies(&k), &self.jacobian_of(&k))
    }

    /// M(q) = Σᵢ mᵢ J_vᵢᵀ J_vᵢ + J_ωᵢᵀ Rᵢ Iᵢ Rᵢᵀ J_ωᵢ from each link's centre-of-mass Jacobian (3.5):
    /// the textbook sum, kept as the reference the composite-rigid-body algorithm is checked against.
    pub fn mass_matrix_jacobian_sum(&self, q: &SVector<T, N>) -> SMatrix<T, N, N> {
        let k = self.kinematics(q);
        let b = self.bodies(&k);
        let mut m = SMatrix::<T, N, N>::zeros();
        let mut jv = [Vector3::zeros(); N];
        let mut jw = [Vector3::zeros(); N];
        for (i, l) in self.links.iter().enumerate() {
            for j in 0..=i {
                let (z, o) = self.axis(&k, j);
                (jv[j], jw[j]) = match self.links[j].joint {
                    Joint::Revolute => (cross(&z, &sub(&b.links[i].com, &o)), z),
                    Joint::Prismatic => (z, Vector3::zeros()),
                };
            }
            for a in 0..=i {
                let iw_a = mat_vec(&b.links[i].inertia, &jw[a]);
                for c in a..=i {
                    m[(a, c)] += dot(&jv[a], &jv[c]) * l.mass + dot(&iw_a, &jw[c]);
                }
            }
        }
        for a in 0..N {
            for c in 0..a {
                m[(a, c)] = m[(c, a)];
            }
        }
        m
    }

    /// The composite-rigid-body algorithm (3.5): M_ai = J_aᵀ h_i for a ≤ i, where h_i = (P; L) is the
    /// momentum of the composite of links i…N−1 under joint i's unit rate (P linear, L its moment
    /// about the end effector) and J_a the end effector's Jacobian column of joint a, `jac`.
    ///
    /// (For a revolute joint a, J_a = (z_a × (p_e − o_a); z_a), and J_aᵀh = z_a · (L_c + (c − o_a) × P),
    /// the torque about joint a's axis; for a prismatic one J_a = (z_a; 0) and J_aᵀh = z_a · P.)
    pub(super) fn crba_into(
        &self,
        k: &Kinematics<T, N>,
        b: &Bodies<T, N>,
        jac: &SMatrix<T, 6, N>,
        m: &mut SMatrix<T, N, N>,
    ) {
        let pe = k.frames[N - 1].pos;
        let (mut mass, mut com, mut inertia) = (T::zero(), Vector3::zeros(), Matrix3::zeros());
        for i in (0..N).rev() {
            let l = &self.links[i];
            // Add link i to the composite of links i+1…N−1. About the new centre the two parallel-axis
            // terms are one, μ(|d|²1 − d dᵀ) with d = c − c_i and μ = m m_i / (m + m_i).
            let m_new = mass + l.mass;
            let bi = &b.links[i];
            let inv = T::one() / m_new;
            let c_new = scale(&add(&scale(&com, mass), &scale(&bi.com, l.mass)), inv);
            inertia = inertia + bi.inertia + parallel_axis(mass * l.mass * inv, &sub(&com, &bi.com));
            (mass, com) = (m_new, c_new);
            // The composite's momentum under joint i's unit rate: P (linear), L_c about its centre,
            // then L about the end effector, L_c + (c − p_e) × P.
            let (z, o) = self.axis(k, i);
            let (p, lc) = match l.joint {
                Joint::Revolute => (scale(&cross(&z, &sub(&com, &o)), mass), mat_vec(&inertia, &z)),
                Joint::Prismatic => (scale(&z, mass), Vector3::zeros()),
            };
            let lp = add(&lc, &cross(&sub(&com, &pe), &p));
            let h = [p.x, p.y, p.z, lp.x, lp.y, lp.z];
            for a in 0..i + 1 {
                let ja = jac.fixed_view::<6, 1>(0, a);
                let mut v = T::zero();
                for (r, hr) in h.iter().enumerate() {
                    v += ja[r] * *hr;
                }
                m[(a, i)] = v;
                m[(i, a)] = v;
            }
        }
    }
}
