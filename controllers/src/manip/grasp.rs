//! Object-frame kinematics and the grasp matrix of two rigid grasps, thesis (3.2)–(3.9).

use nalgebra::{Matrix3, Matrix6, SMatrix, Vector2, Vector3};

/// J_oi of (3.3) for planar motion (x, y, φ): ṗ_i = J_oi ṗ_o with l_i = p_i − p_o (3.2).
pub fn planar_object_jacobian(l: &Vector2<f32>) -> Matrix3<f32> {
    Matrix3::new(1.0, 0.0, -l.y, 0.0, 1.0, l.x, 0.0, 0.0, 1.0)
}

/// J_oi of (3.3) for spatial motion: `[[I, −[l]×], [0, I]]`.
pub fn spatial_object_jacobian<T: crate::manip::chain::Scalar>(l: &Vector3<T>) -> Matrix6<T> {
    let mut j = Matrix6::identity();
    let skew = l.cross_matrix();
    j.fixed_view_mut::<3, 3>(0, 3).copy_from(&(-skew));
    j
}

/// The planar grasp matrix G = [J_olᵀ J_ofᵀ] (3.9), 3 × 6.
pub fn planar_grasp(l_l: &Vector2<f32>, l_f: &Vector2<f32>) -> SMatrix<f32, 3, 6> {
    let mut g = SMatrix::<f32, 3, 6>::zeros();
    g.fixed_view_mut::<3, 3>(0, 0).copy_from(&planar_object_jacobian(l_l).transpose());
    g.fixed_view_mut::<3, 3>(0, 3).copy_from(&planar_object_jacobian(l_f).transpose());
    g
}

/// The spatial grasp matrix G = [J_olᵀ J_ofᵀ] (3.9), 6 × 12.
pub fn spatial_grasp(l_l: &Vector3<f32>, l_f: &Vector3<f32>) -> SMatrix<f32, 6, 12> {
    let mut g = SMatrix::<f32, 6, 12>::zeros();
    g.fixed_view_mut::<6, 6>(0, 0).copy_from(&spatial_object_jacobian(l_l).transpose());
    g.fixed_view_mut::<6, 6>(0, 6).copy_from(&spatial_object_jacobian(l_f).transpose());
    g
}

/// The projector I − G^#G onto forces that do not move the object (internal forces), with
/// G^# = Gᵀ(GGᵀ)⁻¹ the right pseudo-inverse (§3.1). `None` if GGᵀ is singular.
pub fn internal_projector<const R: usize, const C: usize>(g: &SMatrix<f32, R, C>) -> Option<SMatrix<f32, C, C>> {
    let ggt = g * g.transpose();
    let inv = ggt.try_inverse()?;
    Some(SMatrix::<f32, C, C>::identity() - g.transpose() * inv * g)
}
