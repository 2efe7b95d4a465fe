//! The LDLᵀ factorisation of the joint-space inertia M(q) (3.5) and of J M⁻¹ Jᵀ, without square
//! roots: the solves that replace M⁻¹ and (J M⁻¹ Jᵀ)⁻¹ in the task-space model (3.5), (3.6).

use nalgebra::{SMatrix, SVector};

use super::Scalar;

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
