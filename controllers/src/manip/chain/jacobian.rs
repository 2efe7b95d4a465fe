//! The end effector's geometric Jacobian J(q) (3.1), rows (v; ω): from q, from frames already computed
//! by [`Chain::frames`], and from a [`Kinematics`] (the three entry points share one loop).

use nalgebra::{Matrix4, SMatrix, SVector, Vector3};

use super::kinematics::from_frames;
use super::linalg::{cross, sub};
use super::{Chain, Joint, Kinematics, Scalar};

impl<T: Scalar, const N: usize> Chain<T, N> {
    /// The end effector's geometric Jacobian J(q) (3.1).
    pub fn jacobian(&self, q: &SVector<T, N>) -> SMatrix<T, 6, N> {
        self.jacobian_of(&self.kinematics(q))
    }

    /// [`Self::jacobian`] from frames already computed by [`Self::frames`].
    pub fn jacobian_at(&self, f: &[Matrix4<T>; N]) -> SMatrix<T, 6, N> {
        self.jacobian_of(&from_frames(f))
    }

    /// J(q) = [z_{j−1} × (p_e − o_{j−1}); z_{j−1}] per revolute joint, [z_{j−1}; 0] per prismatic (3.1).
    pub fn jacobian_of(&self, k: &Kinematics<T, N>) -> SMatrix<T, 6, N> {
        let mut j = SMatrix::<T, 6, N>::zeros();
        self.jacobian_into(k, &mut j);
        j
    }

    pub(super) fn jacobian_into(&self, k: &Kinematics<T, N>, j: &mut SMatrix<T, 6, N>) {
        let pe = k.frames[N - 1].pos;
        for c in 0..N {
            let (z, o) = self.axis(k, c);
            let (v, w) = match self.links[c].joint {
                Joint::Revolute => (cross(&z, &sub(&pe, &o)), z),
                Joint::Prismatic => (z, Vector3::zeros()),
            };
            for r in 0..3 {
                j[(r, c)] = v[r];
                j[(r + 3, c)] = w[r];
            }
        }
    }
}
