//! Helpers shared by the integration tests in `tests/tests/`.

pub mod schema;

use std::path::PathBuf;
use tacit_sim::manip_1d::team::TeamRecord;
use tacit_sim::output::metrics::Metrics;
use tacit_sim::{LinkKind, Record, RunOptions, Scenario, Simulation};

/// Every shipped Scenario A file name, without the extension.
pub const MOBILE: [&str; 14] = [
    "a1-follower-manoeuvres",
    "a1-follower-manoeuvres-1khz",
    "a1-follower-manoeuvres-robot",
    "a2-open-loop-forward",
    "a3-open-loop-backward",
    "a4-closed-loop-forward-pos",
    "a5-closed-loop-backward-pos",
    "a5-closed-loop-backward-pos-1khz",
    "a5-closed-loop-backward-pos-robot",
    "a5-closed-loop-backward-pos-robot-500hz",
    "a6-closed-loop-forward-neg",
    "a7-closed-loop-backward-neg",
    "a8-closed-loop-tracking",
    "a9-closed-loop-tracking-backward",
];

/// Path of a shipped scenario.
pub fn scenario_path(name: &str) -> PathBuf {
    tacit_sim::default_scenario_dir().join("mobile").join(format!("{name}.toml"))
}

/// Loads a shipped scenario; panics with the loader's message if it is invalid.
pub fn load(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a scenario in memory and returns its metrics.
pub fn run(sc: &Scenario, link: LinkKind) -> Metrics {
    let opts = RunOptions {
        link,
        out: None,
        trace_every: 1,
        plots: false,
        animate: false,
        progress: false,
        qemu: Default::default(),
    };
    tacit_sim::run_scenario(sc, &opts).unwrap_or_else(|e| panic!("{}: {e:#}", sc.name)).summary.metrics
}

/// Every number of a record as raw bits, so that −0.0 ≠ 0.0 and NaN = NaN compare as bits do.
pub fn record_bits(r: &Record) -> Vec<u64> {
    let s = &r.state;
    let d = &r.derived;
    let mut v: Vec<u64> = [
        r.t, s.x_l, s.y_l, s.theta_l, s.x_f, s.y_f, s.theta_f, d.theta, d.length, d.phi_l, d.phi_f, d.force, d.torque,
        r.rho_f, r.rho_tau, r.xi_f, r.xi_tau,
    ]
    .iter()
    .map(|x| x.to_bits())
    .collect();
    for c in [&r.leader, &r.follower] {
        v.extend([c.u_mps.to_bits() as u64, c.r_radps.to_bits() as u64, c.status.funnel_margin.to_bits() as u64]);
        v.extend([c.status.word() as u64, c.status.frame_errors as u64]);
    }
    v.push(r.tick);
    v.push(d.contact_failure as u64);
    v
}

/// An N-robot record as raw bits: the object, every grasp force, and each robot's command (force,
/// desired position, object mass in use, status word).
pub fn team_record_bits(r: &TeamRecord) -> Vec<u64> {
    let mut v = vec![r.p_o.to_bits()];
    v.extend(r.forces.iter().map(|f| f.to_bits()));
    for c in &r.commands {
        v.extend(
            [c.force_n.to_bits(), c.desired_m.to_bits(), c.object_mass_kg.to_bits(), c.status.word()].map(u64::from),
        );
    }
    v
}

/// Steps two simulations side by side and returns the first tick where their records differ.
pub fn first_difference(a: &mut Simulation, b: &mut Simulation) -> Option<(u64, String)> {
    loop {
        let ra = a.step().unwrap_or_else(|e| panic!("{e}"));
        let rb = b.step().unwrap_or_else(|e| panic!("{e}"));
        match (ra, rb) {
            (None, None) => return None,
            (Some(x), Some(y)) => {
                if record_bits(x) != record_bits(y) {
                    return Some((x.tick, format!("{x:?}\n  vs\n{y:?}")));
                }
            }
            (x, y) => return Some((0, format!("runs of different length: {:?} vs {:?}", x.is_some(), y.is_some()))),
        }
    }
}
