//! The B2/B3 plant's two solvers side by side in one run: wall time per simulated tick with the
//! structured solve (each robot's M by Cholesky, the grasp wrenches through the Schur complement)
//! and with the dense LU of the whole system, interleaved so that both see the same machine load;
//! and how far apart their traces end up. Then the floor under the structured solve: what one
//! robot's dynamics pass (frames, J, M, h and J̇q̇) costs, times the passes a tick makes (two robots
//! at each factorisation: per substep one a stage, the first stage's being the last one's, and the
//! wrist reading at the end; four for RK4, three for B3's RK3). Reported, never asserted (the tests
//! check the traces).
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

/// The dynamics passes alone: µs per pass (best of 5 batches) and per tick.
fn floor<const R: usize, const N: usize>(name: &str, sc: &ArmScenario<R, N>) {
    let chain = &sc.plant.robots[0].chain;
    let (q, qd) = (sc.initial.q[0], sc.initial.qd[0].add_scalar(0.1));
    let calls = 20_000;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let start = Instant::now();
        let mut sink = 0.0;
        for k in 0..calls {
            let d = chain.dynamics(&std::hint::black_box(q.add_scalar(k as f64 * 1e-9)), &qd);
            sink += d.mass[(0, 0)] + d.h[0];
        }
        std::hint::black_box(sink);
        best = best.min(start.elapsed().as_secs_f64() / calls as f64);
    }
    let stages = sc.plant.integrator.stages();
    let passes = (stages * 2 * sc.sim.substeps) as usize;
    println!(
        "{name}: one robot's dynamics pass (N = {N}) {:.2} µs; {passes} a tick ({} substep(s) × {stages} \
         factorisations ({:?}) × 2 robots) = {:.1} µs/tick before the grasp algebra, the controllers and the trace",
        best * 1e6,
        sc.sim.substeps,
        sc.plant.integrator,
        best * 1e6 * passes as f64
    );
}

fn main() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/manipulator");
    let b2 = PlanarScenario::load(&dir.join("b2-planar-transport.toml")).unwrap();
    let b3 = SpatialScenario::load(&dir.join("b3-spatial-transport.toml")).unwrap();
    compare("B2", &b2);
    compare("B3", &b3);
    floor("B2", &b2);
    floor("B3", &b3);
}
