//! The closed chain's geometry: task rows and Jacobians, poses and their errors, where each grasp
//! and the object are in a state, and placing a chain's joints on a pose (inverse kinematics).

use super::*;

/// Puts task-row values back into a 6-vector (zeros elsewhere).
pub fn expand<const R: usize>(x: &SVector<f64, R>) -> SVector<f64, 6> {
    let mut full = SVector::<f64, 6>::zeros();
    for (k, &r) in task_rows::<R>().iter().enumerate() {
        full[r] = x[k];
    }
    full
}

/// The rotation vector of `m` (log map), robust at the identity, where rounding can push the
/// trace past 3 (angles near π, where the axis is ill-posed, do not occur in these scenarios).
///
/// (B3's follower starts where the inverse kinematics ([`place`]) ends from a guess far from any
/// solution, and that end moves with the last bits of this function: an atan2 form tried here put
/// the follower's base yaw at 1.53 rad instead of 3.07 rad. So it stays as it is.)
pub fn rotation_vector(m: &Matrix3<f64>) -> Vector3<f64> {
    let c = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let angle = c.acos();
    let axis2 = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]);
    // angle / (2 sin angle) → 1/2 + angle²/12 near zero.
    let k = if angle < 1e-4 { 0.5 + angle * angle / 12.0 } else { angle / (2.0 * angle.sin()) };
    axis2 * k
}

/// The task rows of a 6 × N geometric Jacobian.
pub fn task_jacobian<const R: usize, const N: usize>(full: &SMatrix<f64, 6, N>) -> SMatrix<f64, R, N> {
    select_rows(full)
}

/// J_oi of (3.3) for the world-axes lever `l`, task rows and columns.
pub fn object_jacobian<const R: usize>(l: &Vector3<f64>) -> SMatrix<f64, R, R> {
    object_jacobian_rows(l)
}

/// An end effector's pose as (position; rotation vector) in world axes.
pub fn ee_pose<const N: usize>(c: &Chain<f64, N>, q: &SVector<f64, N>) -> (Vector3<f64>, Matrix3<f64>) {
    let f = c.kinematics(q).frames[N - 1];
    (f.pos, f.rot)
}

/// The pose error (p − p_t; rotation vector of R R_tᵀ), task rows.
pub fn pose_error<const R: usize>(
    p: &Vector3<f64>,
    r: &Matrix3<f64>,
    pt: &Vector3<f64>,
    rt: &Matrix3<f64>,
) -> SVector<f64, R> {
    select(&stack(&(p - pt), &rotation_vector(&(r * rt.transpose()))))
}

impl<const R: usize, const N: usize, const K: usize> ClosedChain<R, N, K> {
    /// l_i in world axes.
    pub fn lever(&self, i: usize, s: &ChainState<N, K>) -> Vector3<f64> {
        s.rot * self.robots[i].grasp
    }

    /// Where robot i's end effector must be for the object at (p, R): (p + R l_i, R R_g).
    pub fn grasp_pose(&self, i: usize, p: &Vector3<f64>, rot: &Matrix3<f64>) -> (Vector3<f64>, Matrix3<f64>) {
        (p + rot * self.robots[i].grasp, rot * self.robots[i].grasp_rot)
    }

    /// The grasp error e_i, task rows.
    pub fn grasp_error(&self, s: &ChainState<N, K>, i: usize) -> SVector<f64, R> {
        let (p, r) = ee_pose(&self.robots[i].chain, &s.q[i]);
        self.grasp_error_at(&p, &r, s, i)
    }

    /// [`Self::grasp_error`] from robot i's end-effector position and orientation, already computed.
    pub(super) fn grasp_error_at(
        &self,
        p: &Vector3<f64>,
        r: &Matrix3<f64>,
        s: &ChainState<N, K>,
        i: usize,
    ) -> SVector<f64, R> {
        let (pt, rt) = self.grasp_pose(i, &s.p, &s.rot);
        pose_error(p, r, &pt, &rt)
    }

    /// The object's pose in task coordinates: planar (x, y, yaw), spatial (p; rotation vector).
    pub fn object_pose(&self, s: &ChainState<N, K>) -> SVector<f64, R> {
        let orient =
            if R == 3 { Vector3::new(0.0, 0.0, s.rot[(1, 0)].atan2(s.rot[(0, 0)])) } else { rotation_vector(&s.rot) };
        select(&stack(&s.p, &orient))
    }

    /// The object's twist (v; ω), task rows.
    pub fn object_twist(&self, s: &ChainState<N, K>) -> SVector<f64, R> {
        select(&stack(&s.v, &s.w))
    }

    pub(super) fn object_inertia_world(&self, rot: &Matrix3<f64>) -> Matrix3<f64> {
        rot * Matrix3::from_diagonal(&self.object_inertia_kgm2) * rot.transpose()
    }
}

/// Solves a chain's joints for an end-effector pose by damped least squares from `guess`, in the
/// task rows. `None` if it does not converge to 1e-12.
pub fn place<const R: usize, const N: usize>(
    c: &Chain<f64, N>,
    target: &(Vector3<f64>, Matrix3<f64>),
    guess: &SVector<f64, N>,
) -> Option<SVector<f64, N>> {
    let mut q = *guess;
    for _ in 0..500 {
        let (p, r) = ee_pose(c, &q);
        let e = pose_error::<R>(&p, &r, &target.0, &target.1);
        if e.norm() < 1e-12 {
            return Some(q);
        }
        let j = task_jacobian::<R, N>(&c.jacobian(&q));
        let jjt = j * j.transpose() + SMatrix::<f64, R, R>::identity() * 1e-6;
        q -= j.transpose() * jjt.try_inverse()? * e;
    }
    None
}

/// The homogeneous transform from its top three rows (row-major).
pub fn base_transform(b: &[f32; 12]) -> Matrix4<f64> {
    let v = |k: usize| b[k] as f64;
    Matrix4::new(v(0), v(1), v(2), v(3), v(4), v(5), v(6), v(7), v(8), v(9), v(10), v(11), 0.0, 0.0, 0.0, 1.0)
}
