//! The written-out 3-vector, 3 × 3 and homogeneous-transform operations the chain's algorithms share
//! component by component: sums, products, cross products, a link
//! inertia's world rotation R I Rᵀ and the parallel-axis term used by the composite-rigid-body
//! algorithm (3.5), and the split/join of a homogeneous transform (3.1).

use nalgebra::{Matrix3, Matrix4, Vector3};

use super::Scalar;

#[inline(always)]
pub(super) fn v3<T: Scalar>(x: T, y: T, z: T) -> Vector3<T> {
    Vector3::new(x, y, z)
}

#[inline(always)]
pub(super) fn add<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    v3(a.x + b.x, a.y + b.y, a.z + b.z)
}

#[inline(always)]
pub(super) fn sub<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    v3(a.x - b.x, a.y - b.y, a.z - b.z)
}

#[inline(always)]
pub(super) fn scale<T: Scalar>(a: &Vector3<T>, k: T) -> Vector3<T> {
    v3(a.x * k, a.y * k, a.z * k)
}

#[inline(always)]
pub(super) fn dot<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a.x * b.x + a.y * b.y + a.z * b.z
}

#[inline(always)]
pub(super) fn cross<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

#[inline(always)]
pub(super) fn col<T: Scalar>(m: &Matrix3<T>, j: usize) -> Vector3<T> {
    v3(m[(0, j)], m[(1, j)], m[(2, j)])
}

/// m · v, written out.
#[inline(always)]
pub(super) fn mat_vec<T: Scalar>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    v3(
        m[(0, 0)] * v.x + m[(0, 1)] * v.y + m[(0, 2)] * v.z,
        m[(1, 0)] * v.x + m[(1, 1)] * v.y + m[(1, 2)] * v.z,
        m[(2, 0)] * v.x + m[(2, 1)] * v.y + m[(2, 2)] * v.z,
    )
}

/// R I Rᵀ: a link's inertia in world axes.
pub(super) fn rotate_inertia<T: Scalar>(r: &Matrix3<T>, i: &Matrix3<T>, diagonal: bool) -> Matrix3<T> {
    if diagonal {
        // Σ_k I_kk r_k r_kᵀ over R's columns.
        let (d0, d1, d2) = (i[(0, 0)], i[(1, 1)], i[(2, 2)]);
        let e =
            |a: usize, b: usize| d0 * r[(a, 0)] * r[(b, 0)] + d1 * r[(a, 1)] * r[(b, 1)] + d2 * r[(a, 2)] * r[(b, 2)];
        let (xy, xz, yz) = (e(0, 1), e(0, 2), e(1, 2));
        return Matrix3::new(e(0, 0), xy, xz, xy, e(1, 1), yz, xz, yz, e(2, 2));
    }
    let mut ri = Matrix3::zeros();
    for a in 0..3 {
        for b in 0..3 {
            ri[(a, b)] = r[(a, 0)] * i[(0, b)] + r[(a, 1)] * i[(1, b)] + r[(a, 2)] * i[(2, b)];
        }
    }
    let mut out = Matrix3::zeros();
    for a in 0..3 {
        for b in a..3 {
            let v = ri[(a, 0)] * r[(b, 0)] + ri[(a, 1)] * r[(b, 1)] + ri[(a, 2)] * r[(b, 2)];
            out[(a, b)] = v;
            out[(b, a)] = v;
        }
    }
    out
}

/// m (|d|² 1 − d dᵀ): the parallel-axis term of a point mass m at offset d.
pub(super) fn parallel_axis<T: Scalar>(m: T, d: &Vector3<T>) -> Matrix3<T> {
    let (xx, yy, zz) = (d.x * d.x, d.y * d.y, d.z * d.z);
    let (xy, xz, yz) = (-d.x * d.y * m, -d.x * d.z * m, -d.y * d.z * m);
    Matrix3::new((yy + zz) * m, xy, xz, xy, (xx + zz) * m, yz, xz, yz, (xx + yy) * m)
}

/// The rotation and translation of a homogeneous transform.
pub(super) fn split<T: Scalar>(m: &Matrix4<T>) -> (Matrix3<T>, Vector3<T>) {
    let r =
        Matrix3::new(m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    (r, v3(m[(0, 3)], m[(1, 3)], m[(2, 3)]))
}

/// The homogeneous transform of a rotation and a translation.
pub(super) fn join<T: Scalar>(r: &Matrix3<T>, p: &Vector3<T>) -> Matrix4<T> {
    let (o, z) = (T::one(), T::zero());
    Matrix4::new(
        r[(0, 0)],
        r[(0, 1)],
        r[(0, 2)],
        p.x,
        r[(1, 0)],
        r[(1, 1)],
        r[(1, 2)],
        p.y,
        r[(2, 0)],
        r[(2, 1)],
        r[(2, 2)],
        p.z,
        z,
        z,
        z,
        o,
    )
}
