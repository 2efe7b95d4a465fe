//! A serial chain from a Denavit–Hartenberg table: forward kinematics, the geometric Jacobian, the
//! joint-space inertia M(q) by the composite-rigid-body algorithm, and inverse dynamics by recursive
//! Newton–Euler (which gives the Coriolis/centrifugal term C(q, q̇)q̇ and G(q)), for the manipulator
//! model (3.1), (3.5). [`Chain::update_dynamics`] computes all of them at once from one set of
//! frames, into a work space the caller keeps; [`Ldlt`] solves with M without a square root.
//!
//! Fixed size (`N` joints, at most 9), no allocation, generic over the scalar: f32 on the robot, f64
//! in the simulator's plant and the tests. A holonomic mobile base is two prismatic joints and one
//! revolute joint at the head of the table.

use nalgebra::{Matrix3, Matrix4, RealField, SMatrix, SVector, Vector3};

/// The scalars a chain computes in: f32 on the robot, f64 in the simulator's plant and the tests.
///
/// Only the joint angle's sine and cosine differ: f32 uses [`crate::math::sincos`], because
/// `libm::sinf`/`cosf` work in double precision, which the Cortex-M4F emulates in software.
pub trait Scalar: RealField + Copy {
    /// (sin x, cos x).
    fn sin_cos_joint(self) -> (Self, Self);
}

impl Scalar for f32 {
    fn sin_cos_joint(self) -> (f32, f32) {
        crate::math::sincos(self)
    }
}

impl Scalar for f64 {
    fn sin_cos_joint(self) -> (f64, f64) {
        libm::sincos(self)
    }
}

/// The largest chain supported.
pub const MAX_JOINTS: usize = 9;

/// Revolute joints move θ, prismatic joints move d.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "defmt", derive(defmt::Format))]
pub enum Joint {
    /// Turns about z: the joint value is θ (rad).
    Revolute,
    /// Slides along z: the joint value is d (m).
    Prismatic,
}

/// One row of the (standard) DH table, T = Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α), with the link's
/// inertial data in its own frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Link<T: Scalar> {
    /// What the joint moves: θ or d.
    pub joint: Joint,
    /// DH a: the link length along x (m).
    pub a: T,
    /// DH α: the link twist about x (rad).
    pub alpha: T,
    /// d for a revolute joint; the offset added to q for a prismatic one.
    pub d: T,
    /// θ for a prismatic joint; the offset added to q for a revolute one.
    pub theta: T,
    /// Link mass (kg).
    pub mass: T,
    /// Centre of mass in the link frame.
    pub com: Vector3<T>,
    /// Inertia about the centre of mass, in the link frame.
    pub inertia: Matrix3<T>,
    /// sin α and cos α, computed once by [`Link::from_dh`].
    pub sin_alpha: T,
    /// cos α (see `sin_alpha`).
    pub cos_alpha: T,
    /// sin θ and cos θ of a prismatic joint's fixed θ, computed once by [`Link::from_dh`].
    pub sin_theta: T,
    /// cos θ (see `sin_theta`).
    pub cos_theta: T,
    /// Whether `inertia` is diagonal (its world rotation then takes half the work).
    pub diagonal_inertia: bool,
}

impl<T: Scalar> Link<T> {
    /// A link from its DH row `[a, α, d, θ]` and its inertial data (centre of mass and inertia about
    /// it, both in the link frame).
    pub fn from_dh(joint: Joint, dh: [T; 4], mass: T, com: Vector3<T>, inertia: Matrix3<T>) -> Self {
        let [a, alpha, d, theta] = dh;
        let (sin_alpha, cos_alpha) = alpha.sin_cos();
        let (sin_theta, cos_theta) = theta.sin_cos_joint();
        let z = T::zero();
        let diagonal_inertia = inertia[(0, 1)] == z
            && inertia[(0, 2)] == z
            && inertia[(1, 0)] == z
            && inertia[(1, 2)] == z
            && inertia[(2, 0)] == z
            && inertia[(2, 1)] == z;
        Link {
            joint,
            a,
            alpha,
            d,
            theta,
            mass,
            com,
            inertia,
            sin_alpha,
            cos_alpha,
            sin_theta,
            cos_theta,
            diagonal_inertia,
        }
    }
}

/// A serial chain of `N` links, its DH frame 0 placed at `base` in the world, under `gravity` (world).
///
/// DH puts joint 1's axis on z₀, so a base that slides along world x needs `base` to turn z₀ onto x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chain<T: Scalar, const N: usize> {
    /// DH frame 0 in the world, as a homogeneous transform.
    pub base: Matrix4<T>,
    /// The DH table, joint 1 first.
    pub links: [Link<T>; N],
    /// Gravity in world axes (m/s²).
    pub gravity: Vector3<T>,
}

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

/// The model terms of a chain at (q, q̇), from one pass over its links: the controllers' and the
/// plant's (3.1), (3.4), (3.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dynamics<T: Scalar, const N: usize> {
    /// The link frames.
    pub kin: Kinematics<T, N>,
    /// J(q): the end effector's geometric Jacobian, rows (v; ω) (3.1).
    pub jacobian: SMatrix<T, 6, N>,
    /// M(q), by the composite-rigid-body algorithm (3.5).
    pub mass: SMatrix<T, N, N>,
    /// h = C(q, q̇)q̇ + G(q), by recursive Newton–Euler (3.5).
    pub h: SVector<T, N>,
    /// J̇ q̇: the end effector's spatial acceleration at q̈ = 0, without gravity (3.4).
    pub bias: SVector<T, 6>,
    /// Work space: each link's centre of mass and world inertia, and its Newton–Euler wrench.
    bodies: Bodies<T, N>,
    wrench: [(Vector3<T>, Vector3<T>); N],
}

impl<T: Scalar, const N: usize> Dynamics<T, N> {
    /// All zeros: a work space for [`Chain::update_dynamics`], which overwrites every term.
    pub fn zeroed() -> Self {
        let body = Body { com: Vector3::zeros(), inertia: Matrix3::zeros() };
        Dynamics {
            kin: Kinematics { frames: [Frame { rot: Matrix3::zeros(), pos: Vector3::zeros() }; N] },
            jacobian: SMatrix::zeros(),
            mass: SMatrix::zeros(),
            h: SVector::zeros(),
            bias: SVector::zeros(),
            bodies: Bodies { links: [body; N] },
            wrench: [(Vector3::zeros(), Vector3::zeros()); N],
        }
    }
}

#[inline(always)]
fn v3<T: Scalar>(x: T, y: T, z: T) -> Vector3<T> {
    Vector3::new(x, y, z)
}

#[inline(always)]
fn add<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    v3(a.x + b.x, a.y + b.y, a.z + b.z)
}

#[inline(always)]
fn sub<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    v3(a.x - b.x, a.y - b.y, a.z - b.z)
}

#[inline(always)]
fn scale<T: Scalar>(a: &Vector3<T>, k: T) -> Vector3<T> {
    v3(a.x * k, a.y * k, a.z * k)
}

#[inline(always)]
fn dot<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a.x * b.x + a.y * b.y + a.z * b.z
}

#[inline(always)]
fn cross<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    v3(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

#[inline(always)]
fn col<T: Scalar>(m: &Matrix3<T>, j: usize) -> Vector3<T> {
    v3(m[(0, j)], m[(1, j)], m[(2, j)])
}

/// m · v, written out.
#[inline(always)]
fn mat_vec<T: Scalar>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    v3(
        m[(0, 0)] * v.x + m[(0, 1)] * v.y + m[(0, 2)] * v.z,
        m[(1, 0)] * v.x + m[(1, 1)] * v.y + m[(1, 2)] * v.z,
        m[(2, 0)] * v.x + m[(2, 1)] * v.y + m[(2, 2)] * v.z,
    )
}

/// R I Rᵀ: a link's inertia in world axes.
fn rotate_inertia<T: Scalar>(r: &Matrix3<T>, i: &Matrix3<T>, diagonal: bool) -> Matrix3<T> {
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
fn parallel_axis<T: Scalar>(m: T, d: &Vector3<T>) -> Matrix3<T> {
    let (xx, yy, zz) = (d.x * d.x, d.y * d.y, d.z * d.z);
    let (xy, xz, yz) = (-d.x * d.y * m, -d.x * d.z * m, -d.y * d.z * m);
    Matrix3::new((yy + zz) * m, xy, xz, xy, (xx + zz) * m, yz, xz, yz, (xx + yy) * m)
}

/// The rotation and translation of a homogeneous transform.
fn split<T: Scalar>(m: &Matrix4<T>) -> (Matrix3<T>, Vector3<T>) {
    let r =
        Matrix3::new(m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], m[(2, 0)], m[(2, 1)], m[(2, 2)]);
    (r, v3(m[(0, 3)], m[(1, 3)], m[(2, 3)]))
}

/// The homogeneous transform of a rotation and a translation.
fn join<T: Scalar>(r: &Matrix3<T>, p: &Vector3<T>) -> Matrix4<T> {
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

/// Link frames from homogeneous transforms (for the `*_at` entry points).
fn from_frames<T: Scalar, const N: usize>(f: &[Matrix4<T>; N]) -> Kinematics<T, N> {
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
struct Bodies<T: Scalar, const N: usize> {
    links: [Body<T>; N],
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Body<T: Scalar> {
    com: Vector3<T>,
    inertia: Matrix3<T>,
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
    fn axis(&self, k: &Kinematics<T, N>, j: usize) -> (Vector3<T>, Vector3<T>) {
        if j == 0 {
            let b = &self.base;
            (v3(b[(0, 2)], b[(1, 2)], b[(2, 2)]), v3(b[(0, 3)], b[(1, 3)], b[(2, 3)]))
        } else {
            (col(&k.frames[j - 1].rot, 2), k.frames[j - 1].pos)
        }
    }

    fn bodies(&self, k: &Kinematics<T, N>) -> Bodies<T, N> {
        let mut b = Bodies { links: [Body { com: Vector3::zeros(), inertia: Matrix3::zeros() }; N] };
        self.bodies_into(k, &mut b);
        b
    }

    fn bodies_into(&self, k: &Kinematics<T, N>, b: &mut Bodies<T, N>) {
        for (i, (l, f)) in self.links.iter().zip(k.frames.iter()).enumerate() {
            b.links[i] = Body {
                com: add(&f.pos, &mat_vec(&f.rot, &l.com)),
                inertia: rotate_inertia(&f.rot, &l.inertia, l.diagonal_inertia),
            };
        }
    }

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

    fn jacobian_into(&self, k: &Kinematics<T, N>, j: &mut SMatrix<T, 6, N>) {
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

    /// M(q) by the composite-rigid-body algorithm (3.5).
    pub fn mass_matrix(&self, q: &SVector<T, N>) -> SMatrix<T, N, N> {
        let k = self.kinematics(q);
        self.crba(&k, &self.bodies(&k), &self.jacobian_of(&k))
    }

    fn crba(&self, k: &Kinematics<T, N>, b: &Bodies<T, N>, jac: &SMatrix<T, 6, N>) -> SMatrix<T, N, N> {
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
    fn crba_into(&self, k: &Kinematics<T, N>, b: &Bodies<T, N>, jac: &SMatrix<T, 6, N>, m: &mut SMatrix<T, N, N>) {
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
    fn rnea(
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

    /// Every model term at (q, q̇) from one set of frames (3.1), (3.4), (3.5): J, M by the
    /// composite-rigid-body algorithm, h = C q̇ + G and J̇ q̇ from one Newton–Euler pass at q̈ = 0.
    pub fn dynamics(&self, q: &SVector<T, N>, qd: &SVector<T, N>) -> Dynamics<T, N> {
        let mut d = Dynamics::zeroed();
        self.update_dynamics(q, qd, &mut d);
        d
    }

    /// [`Self::dynamics`] into `d`, every term overwritten: a caller that keeps `d` between calls
    /// builds nothing on the stack and copies nothing.
    pub fn update_dynamics(&self, q: &SVector<T, N>, qd: &SVector<T, N>, d: &mut Dynamics<T, N>) {
        self.kinematics_into(q, &mut d.kin);
        self.bodies_into(&d.kin, &mut d.bodies);
        (d.h, d.bias) = self.rnea(&d.kin, &d.bodies, &mut d.wrench, qd, &SVector::zeros(), &self.gravity);
        self.jacobian_into(&d.kin, &mut d.jacobian);
        self.crba_into(&d.kin, &d.bodies, &d.jacobian, &mut d.mass);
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

/// The LDLᵀ factorisation M = L D Lᵀ (L unit lower triangular, D diagonal) of a symmetric positive
/// definite matrix, written out for fixed sizes and without square roots (which the Cortex-M4F's
/// libm computes in software): solving with it replaces the general inverses of M and of J M⁻¹ Jᵀ
/// (3.5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ldlt<T: Scalar, const N: usize> {
    /// L below the diagonal; above it, row j's L_jk D_k (the factorisation's scratch).
    l: SMatrix<T, N, N>,
    /// 1 / D_i.
    inv_d: SVector<T, N>,
}

impl<T: Scalar, const N: usize> Ldlt<T, N> {
    /// The factorisation of `m` (its lower triangle is read), or `None` if `m` is not positive
    /// definite (a pivot ≤ 0 or not finite).
    pub fn new(m: &SMatrix<T, N, N>) -> Option<Self> {
        let mut c = Self::zeroed();
        c.factor(m).then_some(c)
    }

    /// All zeros: a work space for [`Self::factor`].
    pub fn zeroed() -> Self {
        Ldlt { l: SMatrix::zeros(), inv_d: SVector::zeros() }
    }

    /// Factorises `m` (its lower triangle is read) into `self`, overwriting all of it; false if
    /// `m` is not positive definite (a pivot ≤ 0 or not finite), and `self` is then unusable.
    pub fn factor(&mut self, m: &SMatrix<T, N, N>) -> bool {
        let l = &mut self.l;
        for j in 0..N {
            // t_k = L_jk D_k, kept above the diagonal at (k, j).
            let mut d = m[(j, j)];
            for k in 0..j {
                let t = l[(j, k)] * (T::one() / self.inv_d[k]);
                l[(k, j)] = t;
                d -= l[(j, k)] * t;
            }
            // Not greater than 0, or NaN.
            if d.partial_cmp(&T::zero()) != Some(core::cmp::Ordering::Greater) {
                return false;
            }
            let inv = T::one() / d;
            self.inv_d[j] = inv;
            for i in j + 1..N {
                let mut s = m[(i, j)];
                for k in 0..j {
                    s -= l[(i, k)] * l[(k, j)];
                }
                l[(i, j)] = s * inv;
            }
        }
        true
    }

    /// M⁻¹ B for B with C columns: L y = b, z = D⁻¹ y, Lᵀ x = z.
    pub fn solve<const C: usize>(&self, b: &SMatrix<T, N, C>) -> SMatrix<T, N, C> {
        let mut x = *b;
        for c in 0..C {
            for i in 1..N {
                let mut s = x[(i, c)];
                for k in 0..i {
                    s -= self.l[(i, k)] * x[(k, c)];
                }
                x[(i, c)] = s;
            }
            for i in (0..N).rev() {
                let mut s = x[(i, c)] * self.inv_d[i];
                for k in i + 1..N {
                    s -= self.l[(k, i)] * x[(k, c)];
                }
                x[(i, c)] = s;
            }
        }
        x
    }

    /// L⁻¹ b, the first half of [`Self::solve`]. (`solve` keeps both halves written out: on the
    /// Cortex-M4F that saves about 250 instructions per B3 step and 0.8 KB of flash, measured by
    /// `cargo xtask budget`.)
    pub fn forward(&self, b: &SVector<T, N>) -> SVector<T, N> {
        let mut y = *b;
        for i in 1..N {
            let mut s = y[i];
            for k in 0..i {
                s -= self.l[(i, k)] * y[k];
            }
            y[i] = s;
        }
        y
    }

    /// L⁻ᵀ D⁻¹ y, the second half of [`Self::solve`]: `backward(forward(b))` is M⁻¹ b.
    pub fn backward(&self, y: &SVector<T, N>) -> SVector<T, N> {
        let mut x = *y;
        for i in (0..N).rev() {
            let mut s = x[i] * self.inv_d[i];
            for k in i + 1..N {
                s -= self.l[(k, i)] * x[k];
            }
            x[i] = s;
        }
        x
    }

    /// D⁻¹ as a vector.
    pub fn inv_d(&self) -> &SVector<T, N> {
        &self.inv_d
    }

    /// W = B L⁻ᵀ for B with C rows (a Jacobian): the forward substitution on B's columns. With it
    /// B M⁻¹ Bᵀ = W D⁻¹ Wᵀ ([`Self::gram`]) and B M⁻¹ b = W D⁻¹ L⁻¹ b ([`Self::forward`]).
    pub fn forward_rows<const C: usize>(&self, b: &SMatrix<T, C, N>) -> SMatrix<T, C, N> {
        let mut w = *b;
        for i in 1..N {
            for k in 0..i {
                let wk = w.column(k).into_owned();
                w.column_mut(i).axpy(-self.l[(i, k)], &wk, T::one());
            }
        }
        w
    }

    /// W D⁻¹ Wᵀ = Σ_k W_k W_kᵀ / D_k over W's columns, the upper triangle mirrored so that it is
    /// symmetric to the bit ([`Self::forward_rows`]).
    pub fn gram<const C: usize>(&self, w: &SMatrix<T, C, N>) -> SMatrix<T, C, C> {
        let mut g = SMatrix::<T, C, C>::zeros();
        for k in 0..N {
            let wk = w.column(k).into_owned();
            let scaled = wk * self.inv_d[k];
            for c in 0..C {
                g.column_mut(c).axpy(scaled[c], &wk, T::one());
            }
        }
        for c in 0..C {
            for r in c + 1..C {
                g[(r, c)] = g[(c, r)];
            }
        }
        g
    }

    /// M⁻¹, symmetric.
    pub fn inverse(&self) -> SMatrix<T, N, N> {
        self.solve(&SMatrix::<T, N, N>::identity())
    }
}

/// Operational-space quantities of a chain for an `R`-coordinate task (rows of the geometric
/// Jacobian picked by `rows`: e.g. x, y, yaw = [0, 1, 5] for planar tasks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TaskSpace<T: Scalar, const R: usize, const N: usize> {
    /// J: the task Jacobian, ẋ = J q̇.
    pub jacobian: SMatrix<T, R, N>,
    /// Λ = (J M⁻¹ Jᵀ)⁻¹: the task-space inertia M_i of (3.5).
    pub inertia: SMatrix<T, R, R>,
    /// J̄ = M⁻¹ Jᵀ Λ: the dynamically consistent generalised inverse of J.
    pub jbar: SMatrix<T, N, R>,
}

impl<T: Scalar, const R: usize, const N: usize> TaskSpace<T, R, N> {
    /// τ = Jᵀ U + (I − Jᵀ J̄ᵀ) τ_in, thesis (3.6): the task force U and a secondary torque that
    /// produces no task acceleration.
    pub fn torques(&self, u: &SVector<T, R>, tau_in: &SVector<T, N>) -> SVector<T, N> {
        // Jᵀu + (I − JᵀJ̄ᵀ)τ_in = Jᵀ(u − J̄ᵀτ_in) + τ_in, without forming the N × N projector.
        self.jacobian.transpose() * (u - self.jbar.transpose() * tau_in) + tau_in
    }
}

impl<T: Scalar, const N: usize> Chain<T, N> {
    /// The task-space model at `q`, or `None` at a singular configuration (J M⁻¹ Jᵀ not invertible).
    pub fn task_space<const R: usize>(&self, q: &SVector<T, N>, rows: [usize; R]) -> Option<TaskSpace<T, R, N>> {
        let kin = self.kinematics(q);
        let full = self.jacobian_of(&kin);
        let mut j = SMatrix::<T, R, N>::zeros();
        for (k, &r) in rows.iter().enumerate() {
            if r >= 6 {
                return None;
            }
            for c in 0..N {
                j[(k, c)] = full[(r, c)];
            }
        }
        let m = self.crba(&kin, &self.bodies(&kin), &full);
        // Λ = (J M⁻¹ Jᵀ)⁻¹ and J̄ = M⁻¹ Jᵀ Λ through LDLᵀ solves of M and of J M⁻¹ Jᵀ.
        let minv_jt = Ldlt::new(&m)?.solve(&j.transpose());
        let inertia = Ldlt::new(&(j * minv_jt))?.inverse();
        let jbar = minv_jt * inertia;
        Some(TaskSpace { jacobian: j, inertia, jbar })
    }

    /// Manipulability w(q) = √det(J Jᵀ) of an `R`-coordinate task, the quantity the secondary
    /// objective of §3.2.3 keeps large.
    pub fn manipulability<const R: usize>(&self, q: &SVector<T, N>, rows: [usize; R]) -> T {
        let full = self.jacobian(q);
        let mut j = SMatrix::<T, R, N>::zeros();
        for (k, &r) in rows.iter().enumerate() {
            if r < 6 {
                j.row_mut(k).copy_from(&full.row(r));
            }
        }
        // √det(JJᵀ) = Π Lᵢᵢ for the Cholesky factor L; a singular JJᵀ has none, and w = 0.
        match (j * j.transpose()).cholesky() {
            Some(ch) => ch.l_dirty().diagonal().iter().fold(T::one(), |acc, &d| acc * d),
            None => T::zero(),
        }
    }
}
