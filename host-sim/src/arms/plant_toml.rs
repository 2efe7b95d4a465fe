//! `[plant]` of the B2/B3/B6 files: the rigid grasps' Baumgarte rate, the integrator, and the
//! optional compliant grasps ([`GraspCompliance`]) with the substeps they need.

use crate::arms::closed_chain::{ChainState, ClosedChain, GraspCompliance, Integrator, MAX_GRASP_RATE_STEP};
use crate::input::{invalid, ScenarioError, SimSection};
use serde::Deserialize;

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PlantToml {
    pub(crate) baumgarte_per_s: f64,
    /// `"rk4"` (the default) or `"rk3"`.
    #[serde(default)]
    pub(crate) integrator: Integrator,
    /// Compliant grasps: k_t (N/m). Absent: rigid grasps.
    #[serde(default)]
    pub(crate) grasp_stiffness_n_per_m: Option<f64>,
    /// k_r (N·m/rad); required with `grasp_stiffness_n_per_m`.
    #[serde(default)]
    pub(crate) grasp_stiffness_nm_per_rad: Option<f64>,
    /// ζ (on a 1 kg, 0.01 kg·m² hand); required with `grasp_stiffness_n_per_m`.
    #[serde(default)]
    pub(crate) grasp_damping_ratio: Option<f64>,
}

impl PlantToml {
    /// The compliant grasps the keys ask for, `None` for rigid ones: both stiffnesses finite and
    /// > 0, the damping ratio finite and ≥ 0, all three given or none, else an error naming the key.
    pub(crate) fn compliance(&self, origin: &str) -> Result<Option<GraspCompliance>, ScenarioError> {
        let keys = [
            ("plant.grasp_stiffness_n_per_m", self.grasp_stiffness_n_per_m),
            ("plant.grasp_stiffness_nm_per_rad", self.grasp_stiffness_nm_per_rad),
            ("plant.grasp_damping_ratio", self.grasp_damping_ratio),
        ];
        if keys.iter().all(|(_, v)| v.is_none()) {
            return Ok(None);
        }
        let mut vals = [0.0; 3];
        for (k, (key, v)) in keys.iter().enumerate() {
            let v = v.ok_or_else(|| {
                invalid(origin, key, "is missing: a compliant grasp needs all three of grasp_stiffness_n_per_m, grasp_stiffness_nm_per_rad and grasp_damping_ratio".into())
            })?;
            let ok = v.is_finite() && if k < 2 { v > 0.0 } else { v >= 0.0 };
            if !ok {
                let need = if k < 2 { "finite and > 0" } else { "finite and ≥ 0" };
                return Err(invalid(origin, key, format!("is {v}; it must be {need}")));
            }
            vals[k] = v;
        }
        Ok(Some(GraspCompliance { stiffness_n_per_m: vals[0], stiffness_nm_per_rad: vals[1], damping_ratio: vals[2] }))
    }
}

/// Refuses `sim.substeps` too few for the compliant grasps at the start: a substep h must keep
/// |λ|·h ≤ [`MAX_GRASP_RATE_STEP`] for the fastest grasp mode ([`ClosedChain::fastest_grasp_rate`]).
pub(crate) fn check_grasp_substeps<const R: usize, const N: usize, const K: usize>(
    plant: &ClosedChain<R, N, K>,
    s: &ChainState<N, K>,
    sim: &SimSection,
    origin: &str,
) -> Result<(), ScenarioError> {
    if plant.compliance.is_none() {
        return Ok(());
    }
    let rate = plant.fastest_grasp_rate(s).ok_or_else(|| {
        invalid(origin, "initial", "the compliant grasps' modes have no finite rate here (a singular arm)".into())
    })?;
    let h = 1.0 / (sim.control_rate_hz * sim.substeps as f64);
    if rate * h > MAX_GRASP_RATE_STEP {
        let need = (rate / (sim.control_rate_hz * MAX_GRASP_RATE_STEP)).ceil();
        return Err(invalid(
            origin,
            "sim.substeps",
            format!(
                "is {}; the compliant grasps' fastest mode at the start is {rate:.0} 1/s, so one substep takes \
                 |λ|·h = {:.2}, more than {MAX_GRASP_RATE_STEP}: set sim.substeps = {need} or more",
                sim.substeps,
                rate * h
            ),
        ));
    }
    Ok(())
}
