//! Chained form: Astolfi's discontinuous stabiliser (2.51) and gain design by eigenvalue placement,
//! and a linear time-varying trajectory-tracking law for the 4-state chained form.
//!
//! With ξ = (z₂, z₃/z₁, …, z_n/z₁^{n−2}) (2.49), the law (2.51) gives ξ̇ = Λξ (2.50), Λ as in (2.46).
//! [`design3`] and [`design4`] choose p₂…p_n so that Λ has the requested real, negative eigenvalues.
//! [`design_tracking`] chooses the gains of [`TrackingGains::law`] from the roots of a Hurwitz cubic.

use crate::config::{self, ConfigError, Reason};
use crate::math::sincos;
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3, Vector4};

/// |cos| below this makes a leader law singular (u ∝ 1/cos): commands go to zero, flagged `SINGULAR`.
pub const COS_MIN: f32 = 1.0e-3;

/// Gains for n = 3: k and (p₂, p₃).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains3 {
    /// k of (2.51) (1/s).
    pub k: f32,
    /// (p₂, p₃) of (2.51), the first row of Λ (2.46).
    pub p: Vector2<f32>,
}

/// Gains for n = 4: k and (p₂, p₃, p₄).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains4 {
    /// k of (2.51) (1/s).
    pub k: f32,
    /// (p₂, p₃, p₄) of (2.51), the first row of Λ (2.46).
    pub p: Vector3<f32>,
}

/// The parameter names used in refusals.
pub const K_KEY: &str = "k_per_s";
/// The parameter names used in refusals.
pub const EIGEN_KEY: &str = "eigenvalues_per_s";
/// The parameter names used in refusals (tracking law).
pub const K1_KEY: &str = "k1_per_s";
/// The parameter names used in refusals (tracking law): roots per metre travelled.
pub const TRACKING_EIGEN_KEY: &str = "eigenvalues_per_m";

fn check(k_key: &'static str, k: f32, eig_key: &'static str, eig: &[f32]) -> Result<(), ConfigError> {
    config::positive(k_key, k)?;
    for &l in eig {
        config::finite(eig_key, l)?;
        if l >= 0.0 {
            return Err(ConfigError { param: eig_key, reason: Reason::NotNegative });
        }
    }
    Ok(())
}

/// (a₂, a₁, a₀) with (s − λ₁)(s − λ₂)(s − λ₃) = s³ + a₂s² + a₁s + a₀.
fn monic_cubic([l1, l2, l3]: [f32; 3]) -> Vector3<f32> {
    let a2 = -(l1 + l2 + l3);
    let a1 = l1 * l2 + l1 * l3 + l2 * l3;
    let a0 = -(l1 * l2 * l3);
    Vector3::new(a2, a1, a0)
}

/// Gains placing σ(Λ) at {λ₁, λ₂} for n = 3, Λ = [[p₂, p₃], [−k, k]] (2.46), condition (2.52).
///
/// trace Λ = p₂ + k = λ₁ + λ₂ and det Λ = k(p₂ + p₃) = λ₁λ₂.
pub fn design3(k: f32, eig: [f32; 2]) -> Result<Gains3, ConfigError> {
    check(K_KEY, k, EIGEN_KEY, &eig)?;
    let [l1, l2] = eig;
    let p2 = l1 + l2 - k;
    let p3 = l1 * l2 / k - p2;
    Ok(Gains3 { k, p: Vector2::new(p2, p3) })
}

/// Gains placing σ(Λ) at {λ₁, λ₂, λ₃} for n = 4, Λ = [[p₂, p₃, p₄], [−k, k, 0], [0, −k, 2k]] (2.46).
///
/// Matches det(sI − Λ) to s³ + a₂s² + a₁s + a₀ = (s − λ₁)(s − λ₂)(s − λ₃), condition (2.52).
pub fn design4(k: f32, eig: [f32; 3]) -> Result<Gains4, ConfigError> {
    check(K_KEY, k, EIGEN_KEY, &eig)?;
    let a = monic_cubic(eig);
    let (a2, a1, a0) = (a.x, a.y, a.z);
    let p2 = -a2 - 3.0 * k;
    let p3 = a1 / k + 3.0 * a2 + 7.0 * k;
    let p4 = -a0 / (k * k) - 2.0 * a1 / k - 4.0 * a2 - 8.0 * k;
    Ok(Gains4 { k, p: Vector3::new(p2, p3, p4) })
}

impl Gains3 {
    /// Λ of (2.46) for n = 3.
    pub fn lambda(&self) -> Matrix2<f32> {
        Matrix2::new(self.p.x, self.p.y, -self.k, self.k)
    }

    /// Astolfi's law (2.51) for n = 3: v = (−k z₁, p₂z₂ + p₃z₃/z₁). The caller keeps z₁ away from 0.
    pub fn law(&self, z: &Vector3<f32>) -> Vector2<f32> {
        Vector2::new(-self.k * z.x, self.p.x * z.y + self.p.y * z.z / z.x)
    }
}

impl Gains4 {
    /// Λ of (2.46) for n = 4.
    pub fn lambda(&self) -> Matrix3<f32> {
        Matrix3::new(
            self.p.x,
            self.p.y,
            self.p.z, //
            -self.k,
            self.k,
            0.0, //
            0.0,
            -self.k,
            2.0 * self.k,
        )
    }

    /// Astolfi's law (2.51) for n = 4: v = (−k z₁, p₂z₂ + p₃z₃/z₁ + p₄z₄/z₁²). The caller keeps z₁ away
    /// from 0.
    pub fn law(&self, z: &Vector4<f32>) -> Vector2<f32> {
        let z1 = z.x;
        Vector2::new(-self.k * z1, self.p.x * z.y + self.p.y * z.z / z1 + self.p.z * z.w / (z1 * z1))
    }
}

/// Gains of the chained-form tracking law: k₁ and (k₂, k₃, k₄).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackingGains {
    /// k₁ > 0 of the z̃₁ loop (1/s).
    pub k1: f32,
    /// (k₂, k₃, k₄), the coefficients of the Hurwitz cubic μ³ + k₂μ² + k₃μ + k₄ (1/m, 1/m², 1/m³).
    pub k: Vector3<f32>,
}

/// Tracking gains: k₁ as given, and μ³ + k₂μ² + k₃μ + k₄ = (μ − μ₁)(μ − μ₂)(μ − μ₃) for the requested
/// real, negative roots μᵢ (per metre the reference travels along z₁).
///
/// With u₁ = u₁d the (z̃₂, z̃₃, z̃₄) part of the linearised error of [`TrackingGains::law`] has the
/// characteristic polynomial λ³ + k₂|u₁d|λ² + k₃u₁d²λ + k₄|u₁d|³, whose roots are |u₁d|·μᵢ: the same
/// decay per metre forward or backward, and Hurwitz iff the cubic in μ is.
pub fn design_tracking(k1: f32, eig: [f32; 3]) -> Result<TrackingGains, ConfigError> {
    check(K1_KEY, k1, TRACKING_EIGEN_KEY, &eig)?;
    Ok(TrackingGains { k1, k: monic_cubic(eig) })
}

impl TrackingGains {
    /// De Luca–Oriolo–Samson (1998) tracking law: v₁ = u₁d − k₁z̃₁, v₂ = u₂d − k₂|u₁d|z̃₂ − k₃u₁d z̃₃ − k₄|u₁d|z̃₄.
    ///
    /// `e` is z̃ = z − z_d, (u₁d, u₂d) the reference's chained inputs. A. De Luca, G. Oriolo, C. Samson,
    /// "Feedback control of a nonholonomic car-like robot", in J.-P. Laumond (ed.), Robot Motion
    /// Planning and Control, LNCIS 229, Springer 1998: trajectory tracking by approximate
    /// linearisation of the chained form about the reference. Smooth, no division: defined at every
    /// state; exponential tracking is local and needs u₁d bounded away from 0.
    pub fn law(&self, e: &Vector4<f32>, u1d: f32, u2d: f32) -> Vector2<f32> {
        let a = u1d.abs();
        let k = &self.k;
        Vector2::new(u1d - self.k1 * e.x, u2d - k.x * a * e.y - k.y * u1d * e.z - k.z * a * e.w)
    }
}

/// The car (2.58) with wheelbase l at heading θ and steering φ, in the chart of the chained form (2.59).
#[derive(Clone, Copy, Debug)]
pub struct CarChart {
    pub(crate) l: f32,
    pub(crate) sin_t: f32,
    pub(crate) cos_t: f32,
    pub(crate) sin_p: f32,
    pub(crate) cos_p: f32,
    pub(crate) sec_t: f32,
    pub(crate) tan_t: f32,
    pub(crate) tan_p: f32,
}

impl CarChart {
    /// The chart at (θ, φ); `None` where (2.59) is singular: |cos θ| < [`COS_MIN`], or cos φ < [`COS_MIN`]
    /// (which also catches |φ| ≥ π/2, a jack-knife, where the car model no longer holds).
    pub fn new(l: f32, theta: f32, phi: f32) -> Option<CarChart> {
        let (sin_t, cos_t) = sincos(theta);
        let (sin_p, cos_p) = sincos(phi);
        if cos_t.abs() < COS_MIN || cos_p < COS_MIN {
            return None;
        }
        let sec_t = 1.0 / cos_t;
        Some(CarChart { l, sin_t, cos_t, sin_p, cos_p, sec_t, tan_t: sin_t * sec_t, tan_p: sin_p / cos_p })
    }

    /// Chained form (2.59) at rear point (x, y): z = (x, sec³θ tan φ / l, tan θ, y).
    pub fn z(&self, x: f32, y: f32) -> Vector4<f32> {
        let sec_t = self.sec_t;
        Vector4::new(x, sec_t * sec_t * sec_t * self.tan_p / self.l, self.tan_t, y)
    }

    /// Car inputs from chained inputs: u = v₁/(cos φ cos θ) (2.63), r = −(3/l) sin²φ tan θ sec θ·v₁ + l cos²φ cos³θ·v₂ (2.64).
    pub fn inputs(&self, v: &Vector2<f32>) -> (f32, f32) {
        let (l, sin_p, cos_p, cos_t) = (self.l, self.sin_p, self.cos_p, self.cos_t);
        let u = v.x / (cos_p * cos_t);
        let r = -(3.0 / l) * sin_p * sin_p * self.tan_t * self.sec_t * v.x
            + l * cos_p * cos_p * cos_t * cos_t * cos_t * v.y;
        (u, r)
    }
}
