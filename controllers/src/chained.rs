//! Chained form: Astolfi's discontinuous stabiliser (2.51) and gain design by eigenvalue placement.
//!
//! With ξ = (z₂, z₃/z₁, …, z_n/z₁^{n−2}) (2.49), the law (2.51) gives ξ̇ = Λξ (2.50), Λ as in (2.46).
//! [`design3`] and [`design4`] choose p₂…p_n so that Λ has the requested real, negative eigenvalues.

use crate::config::{self, ConfigError, Reason};
use nalgebra::{Matrix2, Matrix3, Vector2, Vector3, Vector4};

/// Gains for n = 3: k and (p₂, p₃).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains3 {
    pub k: f32,
    pub p: Vector2<f32>,
}

/// Gains for n = 4: k and (p₂, p₃, p₄).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Gains4 {
    pub k: f32,
    pub p: Vector3<f32>,
}

/// The parameter names used in refusals.
pub const K_KEY: &str = "k_per_s";
/// The parameter names used in refusals.
pub const EIGEN_KEY: &str = "eigenvalues_per_s";

fn check(k: f32, eig: &[f32]) -> Result<(), ConfigError> {
    config::positive(K_KEY, k)?;
    for &l in eig {
        config::finite(EIGEN_KEY, l)?;
        if l >= 0.0 {
            return Err(ConfigError { param: EIGEN_KEY, reason: Reason::NotNegative });
        }
    }
    Ok(())
}

/// Gains placing σ(Λ) at {λ₁, λ₂} for n = 3, Λ = [[p₂, p₃], [−k, k]] (2.46), condition (2.52).
///
/// trace Λ = p₂ + k = λ₁ + λ₂ and det Λ = k(p₂ + p₃) = λ₁λ₂.
pub fn design3(k: f32, eig: [f32; 2]) -> Result<Gains3, ConfigError> {
    check(k, &eig)?;
    let [l1, l2] = eig;
    let p2 = l1 + l2 - k;
    let p3 = l1 * l2 / k - p2;
    Ok(Gains3 { k, p: Vector2::new(p2, p3) })
}

/// Gains placing σ(Λ) at {λ₁, λ₂, λ₃} for n = 4, Λ = [[p₂, p₃, p₄], [−k, k, 0], [0, −k, 2k]] (2.46).
///
/// Matches det(sI − Λ) to s³ + a₂s² + a₁s + a₀ = (s − λ₁)(s − λ₂)(s − λ₃), condition (2.52).
pub fn design4(k: f32, eig: [f32; 3]) -> Result<Gains4, ConfigError> {
    check(k, &eig)?;
    let [l1, l2, l3] = eig;
    let a2 = -(l1 + l2 + l3);
    let a1 = l1 * l2 + l1 * l3 + l2 * l3;
    let a0 = -(l1 * l2 * l3);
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
