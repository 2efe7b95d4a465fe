//! The grasp matrix and the internal-force projector (3.9).

use nalgebra::{SVector, Vector2, Vector3};
use tacit_controllers::manip::grasp::*;

#[test]
fn object_jacobian_maps_object_twist_to_grasp_velocity() {
    // A planar object spinning at ω about its origin: a grasp at l moves at ω × l.
    let l = Vector2::new(0.4, -0.2);
    let v = planar_object_jacobian(&l) * nalgebra::Vector3::new(0.0, 0.0, 2.0);
    assert!((v - nalgebra::Vector3::new(0.4, 0.8, 2.0)).norm() < 1e-6, "{v:?}");
    let l3 = Vector3::new(0.3, 0.1, -0.2);
    let w = Vector3::new(0.5, -1.0, 2.0);
    let twist = SVector::<f32, 6>::from_iterator([0.0, 0.0, 0.0, w.x, w.y, w.z]);
    let v3 = spatial_object_jacobian(&l3) * twist;
    assert!((v3.fixed_rows::<3>(0) - w.cross(&l3)).norm() < 1e-6);
}

#[test]
fn projector_keeps_only_forces_that_do_not_move_the_object() {
    let (l_l, l_f) = (Vector2::new(0.5, 0.0), Vector2::new(-0.5, 0.0));
    let g = planar_grasp(&l_l, &l_f);
    let p = internal_projector(&g).unwrap();
    // G(I − G^#G) = 0 and the projector is idempotent.
    assert!((g * p).abs().max() < 1e-5);
    assert!((p * p - p).abs().max() < 1e-5);
    // Squeezing along the bar is internal: it passes unchanged.
    let squeeze = SVector::<f32, 6>::from_iterator([-10.0, 0.0, 0.0, 10.0, 0.0, 0.0]);
    assert!((g * squeeze).norm() < 1e-5);
    assert!((p * squeeze - squeeze).norm() < 1e-4);
    // Lifting together is not: it is removed.
    let lift = SVector::<f32, 6>::from_iterator([0.0, 5.0, 0.0, 0.0, 5.0, 0.0]);
    assert!((p * lift).norm() < 1e-4);

    let g3 = spatial_grasp(&Vector3::new(0.5, 0.0, 0.1), &Vector3::new(-0.5, 0.1, 0.0));
    let p3 = internal_projector(&g3).unwrap();
    assert!((g3 * p3).abs().max() < 1e-4);
    assert!((p3 * p3 - p3).abs().max() < 1e-4);
}
