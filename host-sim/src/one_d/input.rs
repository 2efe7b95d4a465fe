//! What the one-coordinate loaders share, below the team and the pair: the `[initial]`, `[leader]`
//! and estimator tables, and the plausibility checks of a one-coordinate run.

use crate::input::ScenarioError;
use serde::{Deserialize, Serialize};
use tacit_controllers::manip::one_d::{
    Estimator, ImpedanceParams, Integration, ManipLeaderParams, MassAdaptation, SinusoidParams,
};

#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ManipInitial {
    pub object_position_m: f64,
    pub object_velocity_mps: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub(crate) enum EstimatorToml {
    Ppc {
        rho0_m: f32,
        rho_inf_m: f32,
        decay_per_s: f32,
        gain_mps: f32,
        /// `"euler"` (default), `"taylor2"`, `"euler-previous"`, `"euler-compensated"` or `"exponential"`.
        #[serde(default)]
        integration: Integration,
    },
    Baseline {
        kp_per_s2: f32,
        kv_per_s: f32,
    },
}

impl EstimatorToml {
    pub(crate) fn to_params(&self) -> Estimator {
        match *self {
            EstimatorToml::Ppc { rho0_m, rho_inf_m, decay_per_s, gain_mps, integration } => {
                Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, gain_mps, integration }
            }
            EstimatorToml::Baseline { kp_per_s2, kv_per_s } => Estimator::Baseline { kp_per_s2, kv_per_s },
        }
    }
}

/// `[leader.mass_adaptation]`: the keys of [`MassAdaptation`] a file sets; M̂_F comes from the followers.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct MassAdaptationToml {
    gain: f32,
    min_kg: f32,
    max_kg: f32,
}

impl MassAdaptationToml {
    /// The law's parameters with M̂_F = `followers_mass_kg`.
    pub(crate) fn params(&self, followers_mass_kg: f32) -> MassAdaptation {
        MassAdaptation { gain: self.gain, min_kg: self.min_kg, max_kg: self.max_kg, followers_mass_kg }
    }
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct LeaderToml {
    pub(crate) impedance: ImpedanceParams,
    trajectory: SinusoidParams,
    #[serde(default)]
    mass_adaptation: Option<MassAdaptationToml>,
}

impl LeaderToml {
    /// The leader's parameters; `followers_mass_kg` is M̂_F, the followers' `object_mass_kg`.
    pub(crate) fn to_params(&self, followers_mass_kg: f32) -> ManipLeaderParams {
        ManipLeaderParams {
            impedance: self.impedance,
            trajectory: self.trajectory,
            mass_adaptation: self.mass_adaptation.as_ref().map(|a| a.params(followers_mass_kg)),
        }
    }
}

/// The range a one-coordinate run stays in before it counts as diverged (|p_o| < 1 km).
pub const POSITION_LIMIT_M: f64 = 1e3;

/// Refuses a one-coordinate scenario's gravity, grasp offsets and initial state outside plausible
/// ranges (by key): a start at or past [`POSITION_LIMIT_M`] would count as diverged at once.
pub(crate) fn plausible_1d(
    origin: &str,
    gravity_mps2: f64,
    offsets: &[f64],
    initial: &ManipInitial,
    offset_key: impl Fn(usize) -> String,
) -> Result<(), ScenarioError> {
    use crate::input::in_range;
    in_range(origin, "plant.gravity_mps2", gravity_mps2, -100.0, 100.0, "m/s²")?;
    for (k, l) in offsets.iter().enumerate() {
        in_range(origin, &offset_key(k), *l, -100.0, 100.0, "m")?;
    }
    let lim = 0.1 * POSITION_LIMIT_M;
    in_range(origin, "initial.object_position_m", initial.object_position_m, -lim, lim, "m")?;
    in_range(origin, "initial.object_velocity_mps", initial.object_velocity_mps, -100.0, 100.0, "m/s")
}
