//! The designed gains place the eigenvalues of Λ (2.46) where asked.

use nalgebra::{Matrix2, Matrix3};
use tacit_controllers::mobile::chained::{design3, design4};

/// Coefficients (c₂, c₁, c₀) of det(sI − A) = s³ + c₂s² + c₁s + c₀.
fn charpoly3(a: &Matrix3<f64>) -> [f64; 3] {
    let minors = a[(0, 0)] * a[(1, 1)] - a[(0, 1)] * a[(1, 0)] + a[(0, 0)] * a[(2, 2)] - a[(0, 2)] * a[(2, 0)]
        + a[(1, 1)] * a[(2, 2)]
        - a[(1, 2)] * a[(2, 1)];
    [-a.trace(), minors, -a.determinant()]
}

fn target3(l: [f64; 3]) -> [f64; 3] {
    [-(l[0] + l[1] + l[2]), l[0] * l[1] + l[0] * l[2] + l[1] * l[2], -(l[0] * l[1] * l[2])]
}

const CASES_K: [f32; 4] = [0.05, 0.2, 1.0, 3.0];
const CASES_L: [[f32; 3]; 5] =
    [[-0.5, -0.5, -0.5], [-0.3, -1.0, -2.0], [-1.5, -0.7, -0.2], [-4.0, -4.0, -0.1], [-0.9, -1.1, -1.3]];

#[test]
fn n4_gains_give_the_requested_spectrum() {
    for k in CASES_K {
        for l in CASES_L {
            let g = design4(k, l).unwrap();
            let lam: Matrix3<f64> = g.lambda().map(|x| x as f64);
            let got = charpoly3(&lam);
            let want = target3(l.map(|x| x as f64));
            for i in 0..3 {
                let tol = 1e-4 * (1.0 + want[i].abs());
                assert!((got[i] - want[i]).abs() < tol, "k={k} λ={l:?}: coefficient {i}: {} vs {}", got[i], want[i]);
            }
            // And each requested λ is a root: det(λI − Λ) ≈ 0.
            for &li in &l {
                let d = (Matrix3::identity() * li as f64 - lam).determinant();
                assert!(d.abs() < 1e-3 * (1.0 + want[2].abs()), "k={k} λ={l:?}: det({li}I − Λ) = {d}");
            }
            // Distinct eigenvalues can be checked directly.
            if l[0] != l[1] && l[1] != l[2] && l[0] != l[2] {
                let mut ev: Vec<f64> = lam
                    .complex_eigenvalues()
                    .iter()
                    .map(|c| {
                        assert!(c.im.abs() < 1e-3, "complex eigenvalue {c}");
                        c.re
                    })
                    .collect();
                ev.sort_by(f64::total_cmp);
                let mut want: Vec<f64> = l.iter().map(|&x| x as f64).collect();
                want.sort_by(f64::total_cmp);
                for (a, b) in ev.iter().zip(&want) {
                    assert!((a - b).abs() < 1e-3 * (1.0 + b.abs()), "k={k}: eigenvalues {ev:?} vs {want:?}");
                }
            }
        }
    }
}

#[test]
fn n3_gains_give_the_requested_spectrum() {
    for k in CASES_K {
        for l in [[-0.5f32, -0.5], [-0.2, -3.0], [-1.0, -0.1], [-2.5, -2.5]] {
            let g = design3(k, l).unwrap();
            let lam: Matrix2<f64> = g.lambda().map(|x| x as f64);
            let (tr, det) = (lam.trace(), lam.determinant());
            let (l1, l2) = (l[0] as f64, l[1] as f64);
            assert!((tr - (l1 + l2)).abs() < 1e-5 * (1.0 + tr.abs()), "k={k} λ={l:?}: trace {tr}");
            assert!((det - l1 * l2).abs() < 1e-4 * (1.0 + det.abs()), "k={k} λ={l:?}: det {det}");
        }
    }
}

#[test]
fn design_refuses_non_positive_k_and_non_negative_eigenvalues() {
    assert!(design3(0.0, [-1.0, -1.0]).is_err());
    assert!(design4(-0.2, [-1.0, -1.0, -1.0]).is_err());
    assert!(design4(0.2, [-1.0, 0.0, -1.0]).is_err());
    assert!(design3(0.2, [0.5, -1.0]).is_err());
    assert!(design4(f32::NAN, [-1.0, -1.0, -1.0]).is_err());
}
