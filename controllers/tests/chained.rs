//! Unit checks of `tacit_controllers::mobile::chained`.

use tacit_controllers::config::Reason;
use tacit_controllers::mobile::chained::*;
#[test]
fn spec_table_values() {
    let g3 = design3(0.2, [-0.5, -0.5]).unwrap();
    assert!((g3.p.x + 1.2).abs() < 1e-6 && (g3.p.y - 2.45).abs() < 1e-5);
    let g4 = design4(0.2, [-0.5, -0.5, -0.5]).unwrap();
    assert!((g4.p.x + 2.1).abs() < 1e-5);
    assert!((g4.p.y - 9.65).abs() < 1e-4);
    assert!((g4.p.z + 18.225).abs() < 1e-3);
}

#[test]
fn refuses_bad_gains() {
    assert_eq!(design3(0.0, [-1.0, -1.0]).unwrap_err().param, K_KEY);
    assert_eq!(design3(-1.0, [-1.0, -1.0]).unwrap_err().reason, Reason::NotPositive);
    assert_eq!(design4(0.2, [-1.0, 0.0, -1.0]).unwrap_err().reason, Reason::NotNegative);
    assert_eq!(design4(0.2, [-1.0, 0.3, -1.0]).unwrap_err().param, EIGEN_KEY);
    assert_eq!(design4(0.2, [f32::NAN, -1.0, -1.0]).unwrap_err().reason, Reason::NotFinite);
}
