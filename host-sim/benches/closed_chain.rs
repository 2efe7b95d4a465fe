//! The B2/B3 plant's two solvers side by side in one run: wall time per simulated tick with the
//! structured solve (each robot's M by Cholesky, the grasp wrenches through the Schur complement)
//! and with the dense LU of the whole system, interleaved so that both see the same machine load;
//! and how far apart their traces end up. Reported, never asserted (the tests check the traces).
//!
//! `cargo bench -p tacit-sim --bench closed_chain`

use std::path::Path;
use std::time::Instant;
use tacit_sim::arms::closed_chain::KktSolver;
use tacit_sim::arms::{ArmScenario, ArmSim, PlanarScenario, SpatialScenario};
use tacit_sim::LinkKind;

/// One whole run: seconds per tick, and the object's pose at every tick.
fn run<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, solver: KktSolver) -> (f64, Vec<[f64; R]>) {
    let mut sc = sc.clone();
    sc.plant.solver = solver;
    let mut sim = ArmSim::new(&sc, LinkKind::InProc).unwrap();
    let mut poses = Vec::new();
    let start = Instant::now();
    while let Some(r) = sim.step().unwrap() {
        poses.push(std::array::from_fn(|k| r.pose[k]));
    }
    (start.elapsed().as_secs_f64() / poses.len().max(1) as f64, poses)
}

fn compare<const R: usize, const N: usize>(name: &str, sc: &ArmScenario<R, N>) {
    let (mut dense, mut structured) = (Vec::new(), Vec::new());
    let mut diff = 0.0f64;
    for _ in 0..3 {
        let (td, pd) = run(sc, KktSolver::Dense);
        let (ts, ps) = run(sc, KktSolver::Structured);
        dense.push(td);
        structured.push(ts);
        for (a, b) in pd.iter().zip(&ps) {
            for k in 0..R {
                diff = diff.max((a[k] - b[k]).abs());
            }
        }
    }
    let best = |v: &[f64]| v.iter().copied().fold(f64::INFINITY, f64::min) * 1e6;
    println!(
        "{name}: {:.1} µs/tick dense, {:.1} µs/tick structured (best of 3 interleaved runs): {:.2}× faster; \
         max |pose difference| over the run {diff:.1e}",
        best(&dense),
        best(&structured),
        best(&dense) / best(&structured)
    );
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/manipulator");
    compare("B2", &PlanarScenario::load(&dir.join("b2-planar-transport.toml")).unwrap());
    compare("B3", &SpatialScenario::load(&dir.join("b3-spatial-transport.toml")).unwrap());
}
