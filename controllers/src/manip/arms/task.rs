//! Task coordinates: the rows of a 6-vector a task uses, the rotation vector, and the object as one robot sees it.

use crate::manip::chain::Scalar;
use nalgebra::{Matrix3, SMatrix, SVector, Vector3};

/// Rows of the geometric Jacobian a planar task uses: x, y and yaw.
pub const PLANAR_ROWS: [usize; 3] = [0, 1, 5];

/// The task rows for R coordinates: planar for R = 3, all six for R = 6.
pub const fn task_rows<const R: usize>() -> [usize; R] {
    let mut rows = [0; R];
    let mut k = 0;
    while k < R {
        rows[k] = if R == 3 { PLANAR_ROWS[k] } else { k };
        k += 1;
    }
    rows
}

pub(super) fn rpy(r: [f32; 3]) -> Matrix3<f32> {
    *nalgebra::Rotation3::from_euler_angles(r[0], r[1], r[2]).matrix()
}

/// The rotation vector of `m` (log map), through libm.
pub fn rotation_vector(m: &Matrix3<f32>) -> Vector3<f32> {
    let c = ((m.trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
    let angle = libm::acosf(c);
    let axis2 = Vector3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]);
    // angle/(2 sin angle) → 1/2 + angle²/12 near zero; near π the axis is ill-posed (not reached in B3).
    let k = if angle < 1e-2 { 0.5 + angle * angle / 12.0 } else { angle / (2.0 * libm::sinf(angle)) };
    axis2 * k
}

/// The task rows of a 6-vector (v; ω).
pub fn select<T: Scalar, const R: usize>(full: &SVector<T, 6>) -> SVector<T, R> {
    let rows = task_rows::<R>();
    SVector::from_fn(|k, _| full[rows[k]])
}

/// The task rows of a 6 × C matrix (a geometric Jacobian).
pub fn select_rows<T: Scalar, const R: usize, const C: usize>(full: &SMatrix<T, 6, C>) -> SMatrix<T, R, C> {
    let rows = task_rows::<R>();
    SMatrix::from_fn(|k, c| full[(rows[k], c)])
}

/// The task rows and columns of a 6 × 6 matrix.
pub fn select_square<T: Scalar, const R: usize>(full: &SMatrix<T, 6, 6>) -> SMatrix<T, R, R> {
    let rows = task_rows::<R>();
    SMatrix::from_fn(|a, b| full[(rows[a], rows[b])])
}

/// (top; bottom).
pub fn stack<T: Scalar>(top: &Vector3<T>, bottom: &Vector3<T>) -> SVector<T, 6> {
    SVector::<T, 6>::new(top.x, top.y, top.z, bottom.x, bottom.y, bottom.z)
}

/// The object's state as one robot sees it through its own kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObjectView<const R: usize> {
    /// p_o in task coordinates.
    pub pose: SVector<f32, R>,
    /// ṗ_o (linear velocity of the centre of mass; angular velocity), task rows.
    pub twist: SVector<f32, R>,
    /// R_o.
    pub rotation: Matrix3<f32>,
    /// ω in world axes.
    pub omega: Vector3<f32>,
}

/// The task rows and columns of J_oi = [[I, −\[l\]×], [0, I]] (3.3), entry by entry (the 6 × 6 is
/// never formed).
pub fn object_jacobian_rows<T: Scalar, const R: usize>(l: &Vector3<T>) -> SMatrix<T, R, R> {
    let rows = task_rows::<R>();
    // −[l]×, row-major.
    let minus_skew = [[T::zero(), l.z, -l.y], [-l.z, T::zero(), l.x], [l.y, -l.x, T::zero()]];
    SMatrix::from_fn(|a, b| {
        let (i, j) = (rows[a], rows[b]);
        if i == j {
            T::one()
        } else if i < 3 && j >= 3 {
            minus_skew[i][j - 3]
        } else {
            T::zero()
        }
    })
}

/// The task rows and columns of the block diagonal diag(`top`, `bottom`) of two 3 × 3 blocks.
pub fn block_diagonal_rows<T: Scalar, const R: usize>(top: &Matrix3<T>, bottom: &Matrix3<T>) -> SMatrix<T, R, R> {
    let rows = task_rows::<R>();
    SMatrix::from_fn(|a, b| {
        let (i, j) = (rows[a], rows[b]);
        match (i < 3, j < 3) {
            (true, true) => top[(i, j)],
            (false, false) => bottom[(i - 3, j - 3)],
            _ => T::zero(),
        }
    })
}
