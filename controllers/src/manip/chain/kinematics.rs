//! Forward kinematics of the DH chain (3.1): the link frames T₀ᵢ = T₀ᵢ₋₁ Rot_z(θ) Trans_z(d)
//! Trans_x(a) Rot_x(α) kept as rotation R₀ᵢ and origin p₀ᵢ, the end effector's pose p = f(q), each
//! joint's axis, and each link's centre of mass and inertia in world axes (what the
//! composite-rigid-body and Newton–Euler passes (3.5) read).

use nalgebra::{Matrix3, Matrix4, SVector, Vector3};

use super::linalg::{add, col, join, mat_vec, rotate_inertia, scale, split, sub, v3};
use super::{Chain, Joint, Scalar, MAX_JOINTS};

/// Each link frame of a chain at one q, in the base's world axes: rotation R₀ᵢ and origin p₀ᵢ
/// (3.1). Kept as rotation and position (no homogeneous 4 × 4), so nothing copies out of views.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kinematics<T: Scalar, const N: usize> {
    /// Link i's frame.
    pub frames: [Frame<T>; N],
}

/// One link frame: R₀ᵢ and p₀ᵢ.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Frame<T: Scalar> {
    /// R₀ᵢ: the frame's orientation, world axes.
    pub rot: Matrix3<T>,
    /// p₀ᵢ: the frame's origin, world.
    pub pos: Vector3<T>,
}

/// Link frames from homogeneous transforms (for the `*_at` entry points).
pub(super) fn from_frames<T: Scalar, const N: usize>(f: &[Matrix4<T>; N]) -> Kinematics<T, N> {
    Kinematics {
        frames: core::array::from_fn(|i| {
            let (rot, pos) = split(&f[i]);
            Frame { rot, pos }
        }),
    }
}

impl<T: Scalar, const N: usize> Kinematics<T, N> {
    /// T₀ᵢ of link i as a homogeneous transform.
    pub fn frame(&self, i: usize) -> Matrix4<T> {
        join(&self.frames[i].rot, &self.frames[i].pos)
    }
}

/// Each link's centre of mass and inertia in world axes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Bodies<T: Scalar, const N: usize> {
    pub(super) links: [Body<T>; N],
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Body<T: Scalar> {
    pub(super) com: Vector3<T>,
    pub(super) inertia: Matrix3<T>,
}

impl<T: Scalar, const N: usize> Chain<T, N> {
    const FITS: () = assert!(N >= 1 && N <= MAX_JOINTS, "a chain has 1 to 9 joints");

    /// The link frames R₀ᵢ, p₀ᵢ at q (3.1): T₀ᵢ = T₀ᵢ₋₁ Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α),
    /// with the product written out for the DH structure.
    pub fn kinematics(&self, q: &SVector<T, N>) -> Kinematics<T, N> {
        let mut k = Kinematics { frames: [Frame { rot: Matrix3::zeros(), pos: Vector3::zeros() }; N] };
        self.kinematics_into(q, &mut k);
        k
    }

    /// [`Self::kinematics`] into `k`, every frame overwritten.
    pub fn kinematics_into(&self, q: &SVector<T, N>, k: &mut Kinematics<T, N>) {
        let () = Self::FITS;
        let (mut r, mut p) = split(&self.base);
        for (i, l) in self.links.iter().enumerate() {
            let (d, (st, ct)) = match l.joint {
                Joint::Revolute => (l.d, (l.theta + q[i]).sin_cos_joint()),
                Joint::Prismatic => (l.d + q[i], (l.sin_theta, l.cos_theta)),
            };
            let (sa, ca) = (l.sin_alpha, l.cos_alpha);
            let (x, y, z) = (col(&r, 0), col(&r, 1), col(&r, 2));
            // R r with r = [[cθ, −sθcα, sθsα], [sθ, cθcα, −cθsα], [0, sα, cα]]:
            // x' = cθx + sθy, y' = cα u + sα z, z' = cα z − sα u with u = −sθx + cθy.
            let x1 = add(&scale(&x, ct), &scale(&y, st));
            let u = sub(&scale(&y, ct), &scale(&x, st));
            let y1 = add(&scale(&u, ca), &scale(&z, sa));
            let z1 = sub(&scale(&z, ca), &scale(&u, sa));
            // p' = p + R (a cθ, a sθ, d) = p + a x' + d z.
            p = add(&p, &add(&scale(&x1, l.a), &scale(&z, d)));
            r = Matrix3::new(x1.x, y1.x, z1.x, x1.y, y1.y, z1.y, x1.z, y1.z, z1.z);
            k.frames[i] = Frame { rot: r, pos: p };
        }
    }

    /// T₀ᵢ for every link: the frame after joint i, in the base frame (3.1).
    pub fn frames(&self, q: &SVector<T, N>) -> [Matrix4<T>; N] {
        let k = self.kinematics(q);
        core::array::from_fn(|i| k.frame(i))
    }

    /// The end effector's pose, p = f(q) (3.1).
    pub fn forward(&self, q: &SVector<T, N>) -> Matrix4<T> {
        self.kinematics(q).frame(N - 1)
    }

    /// Joint j's axis z and a point o on it (frame j−1), world.
    #[inline(always)]
    pub(super) fn axis(&self, k: &Kinematics<T, N>, j: usize) -> (Vector3<T>, Vector3<T>) {
        if j == 0 {
            let b = &self.base;
            (v3(b[(0, 2)], b[(1, 2)], b[(2, 2)]), v3(b[(0, 3)], b[(1, 3)], b[(2, 3)]))
        } else {
            (col(&k.frames[j - 1].rot, 2), k.frames[j - 1].pos)
        }
    }

    pub(super) fn bodies(&self, k: &Kinematics<T, N>) -> Bodies<T, N> {
        let mut b = Bodies { links: [Body { com: Vector3::zeros(), inertia: Matrix3::zeros() }; N] };
        self.bodies_into(k, &mut b);
        b
    }

    pub(super) fn bodies_into(&self, k: &Kinematics<T, N>, b: &mut Bodies<T, N>) {
        for (i, (l, f)) in self.links.iter().zip(k.frames.iter()).enumerate() {
            b.links[i] = Body {
                com: add(&f.pos, &mat_vec(&f.rot, &l.com)),
                inertia: rotate_inertia(&f.rot, &l.inertia, l.diagonal_inertia),
            };
        }
    }
}
