//! Scenario B beyond the thesis, in one coordinate: N robots (`docs/n-followers.md`) and an unknown
//! object mass with the leader's adaptive law (`docs/adaptive-mass.md`).
//!
//! By concept: `scenario_b_beyond/n_robots.rs` (B4 and the N-robot path), and
//! `scenario_b_beyond/adaptive_mass.rs` (B5 and the leader's mass law); here, the loaders and
//! helpers both use.

#[path = "scenario_b_beyond/adaptive_mass.rs"]
mod adaptive_mass;
#[path = "scenario_b_beyond/n_robots.rs"]
mod n_robots;

use tacit_controllers::manip::one_d::Estimator;
use tacit_sim::one_d::pair::ManipScenario;
use tacit_sim::one_d::team::{self, TeamMetrics, TeamScenario};
use tacit_sim::LinkKind;

fn dir() -> std::path::PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator")
}

fn load_b1(name: &str) -> ManipScenario {
    ManipScenario::load(&dir().join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"))
}

fn load_team(name: &str) -> TeamScenario {
    TeamScenario::load(&dir().join(format!("{name}.toml"))).unwrap_or_else(|e| panic!("{e}"))
}

fn run(sc: &TeamScenario) -> TeamMetrics {
    team::run(sc, LinkKind::InProc, &Default::default(), |_| {}).unwrap()
}

fn rho_inf(sc: &TeamScenario) -> f64 {
    match sc.followers[0].estimator {
        Estimator::Ppc { rho_inf_m, .. } => rho_inf_m as f64,
        Estimator::Baseline { .. } => panic!("not a PPC scenario"),
    }
}

/// Gravity along the task axis in the plant and in every controller.
fn vertical(mut sc: TeamScenario) -> TeamScenario {
    sc.plant.gravity_mps2 = 9.81;
    sc.leader.impedance.gravity_mps2 = 9.81;
    for f in &mut sc.followers {
        f.impedance.gravity_mps2 = 9.81;
    }
    sc
}
