//! Scenarios B2 (planar) and B3 (spatial): two mobile manipulators carrying one rigid object on the
//! closed-chain plant of [`crate::arms::closed_chain`]; B6 ([`TeamArmScenario`]): three planar ones.
//!
//! Each robot's sensor frame is built from that robot's own joints and its own wrist only
//! ([`ArmSim::sample`]); the object pose and velocity it needs it computes from its kinematics.
//! The wrists report the grasp wrench as a real sensor would: at the sample instant, under the
//! command held over the last period.

pub mod closed_chain;
pub mod columns;
mod family;
pub mod mcap;
mod plant_toml;
mod run;
mod scenario;
mod sim;
mod team;

use crate::output::claim::{Claim, Judged, Reach, Window};
use crate::output::columns::Cell;
pub(crate) use plant_toml::*;
pub use run::*;
pub use scenario::*;
pub use sim::*;
pub use team::*;

use crate::arms::closed_chain::{base_transform, place, ChainState, ClosedChain, Holder};
use crate::input::{invalid, parse_toml, ScenarioError, SimSection};
use crate::link::LinkKind;
use crate::link::{LinkError, RobotLink};
use nalgebra::{Matrix3, Rotation3, SMatrix, SVector, Vector3};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tacit_controllers::manip::arms::{
    ArmCommand, ArmEstimator, ArmFollowerParams, ArmImpedance, ArmLeaderParams, ArmLink, ArmParams, ArmPath, ArmRanges,
    ArmSensors, FieldParams, ObjectModel, Posture, RobotModel, TransportFollower, TransportLeader, Waypoint,
};
use tacit_controllers::manip::chain::{Chain, Link};
use tacit_controllers::{Configure, Controller, Mode, Reply};

/// Metrics of a B2/B3 run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ArmMetrics {
    pub steps: u64,
    /// Samples where some |e_j| ≥ ρ_j (PPC estimator only), e = κ(p_o − p_df).
    pub funnel_violations: u64,
    pub max_abs_xi: f64,
    /// Samples in the last quarter of the run (0 when the run stopped before it: then the `tail_*`
    /// numbers measure nothing, and summary.json writes them as null).
    pub tail_samples: u64,
    /// Per coordinate, over the whole run and over the last quarter.
    pub max_abs_e_track: Vec<f64>,
    pub tail_max_abs_e_track: Vec<f64>,
    pub tail_max_abs_e_est: Vec<f64>,
    pub max_grasp_force_n: f64,
    pub max_grasp_moment_nm: f64,
    /// The least clearance between the grasp segment and any obstacle (m), if there are obstacles.
    pub min_obstacle_clearance_m: Option<f64>,
    pub max_grasp_constraint_error: f64,
    /// The closed chain blew up here (no finite solution of its dynamics); the run stopped.
    pub diverged_at_s: Option<f64>,
    /// Ticks on which either robot reported a fault.
    pub fault_ticks: u64,
    pub first_fault_s: Option<f64>,
    /// What the `[faults]` did to each robot's link, leader then follower.
    pub fault_counts: [crate::link::faults::FaultCounts; 2],
    /// Over the last quarter: max |F_i − F_d,i| per robot, F_d from the plant's true state (3.12).
    pub tail_load_share_residual_n: [f64; 2],
    /// The largest load (M_o a + C_o ṗ + G_o) magnitude over the last quarter, for scale.
    pub tail_max_load_n: f64,
    pub kappa: f64,
    /// The leader's M̂_o over the run (constant without `[leader.mass_adaptation]`).
    pub mass: crate::one_d::team::MassMetrics,
}

fn segment_clearance(a: [f64; 2], b: [f64; 2], c: [f64; 3]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let s = if len2 > 0.0 { (((c[0] - a[0]) * dx + (c[1] - a[1]) * dy) / len2).clamp(0.0, 1.0) } else { 0.0 };
    let (px, py) = (a[0] + s * dx - c[0], a[1] + s * dy - c[1]);
    (px * px + py * py).sqrt() - c[2]
}

/// F_d,i of (3.12) from the plant's true state: F_int,i − J_oi⁻ᵀ c_i (M_o a + C_o ṗ + G_o), and the load.
pub fn load_share_targets<const R: usize, const N: usize>(
    sc: &ArmScenario<R, N>,
    state: &ChainState<N>,
    accel: &SVector<f64, R>,
) -> ([SVector<f64, R>; 2], SVector<f64, R>) {
    let pl = &sc.plant;
    let i_w = state.rot * Matrix3::from_diagonal(&pl.object_inertia_kgm2) * state.rot.transpose();
    let mut mo6 = SMatrix::<f64, 6, 6>::identity() * pl.object_mass_kg;
    mo6.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_w);
    let mo: SMatrix<f64, R, R> = tacit_controllers::manip::arms::select_square(&mo6);
    let g = -pl.gravity * pl.object_mass_kg;
    let gyro = state.w.cross(&(i_w * state.w));
    let bias6 = SVector::<f64, 6>::new(g.x, g.y, g.z, gyro.x, gyro.y, gyro.z);
    let bias: SVector<f64, R> = tacit_controllers::manip::arms::select(&bias6);
    let load = mo * accel + bias;
    let jo = crate::arms::closed_chain::object_jacobian::<R>;
    let (l0, l1) = (pl.lever(0, state), pl.lever(1, state));
    let (j0, j1) = (jo(&l0), jo(&l1));
    let rot6 = {
        let mut m = SMatrix::<f64, 6, 6>::zeros();
        m.fixed_view_mut::<3, 3>(0, 0).copy_from(&state.rot);
        m.fixed_view_mut::<3, 3>(3, 3).copy_from(&state.rot);
        tacit_controllers::manip::arms::select_square::<f64, R>(&m)
    };
    let f_set = rot6 * sc.leader.arm.impedance.internal_wrench.map(|v| v as f64);
    let ggt_inv = (j0.transpose() * j0 + j1.transpose() * j1).try_inverse().unwrap_or_else(SMatrix::zeros);
    let resultant = j0.transpose() * f_set - j1.transpose() * f_set;
    let f_int0 = f_set - j0 * (ggt_inv * resultant);
    let f_int1 = -f_set - j1 * (ggt_inv * resultant);
    let shares = [sc.leader.arm.impedance.load_share as f64, sc.follower.arm.impedance.load_share as f64];
    let inv_t = |j: &SMatrix<f64, R, R>| j.try_inverse().unwrap_or_else(SMatrix::zeros).transpose();
    ([f_int0 - inv_t(&j0) * load * shares[0], f_int1 - inv_t(&j1) * load * shares[1]], load)
}

/// The joint torques that hold the initial state at rest with each grasp carrying F_d,i of (3.12).
pub fn holding_torques<const R: usize, const N: usize>(sc: &ArmScenario<R, N>) -> [SVector<f64, N>; 2] {
    let s = &sc.initial;
    let (want, _) = load_share_targets(sc, s, &SVector::zeros());
    [0, 1].map(|i| {
        let c = &sc.plant.robots[i].chain;
        let j = crate::arms::closed_chain::task_jacobian::<R, N>(&c.jacobian(&s.q[i]));
        c.gravity_torque(&s.q[i]) - j.transpose() * want[i]
    })
}

/// Runs a B2/B3 scenario to the end, handing each record to `sink`.
pub fn run<const R: usize, const N: usize>(
    sc: &ArmScenario<R, N>,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&ArmRecord<R, N>),
) -> anyhow::Result<ArmMetrics> {
    run_checked(sc, link, qemu, |r| {
        sink(r);
        Ok(())
    })
}

/// [`run`], stopping at the first error of `sink` (a failed trace write) and returning it.
pub fn run_checked<const R: usize, const N: usize>(
    sc: &ArmScenario<R, N>,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&ArmRecord<R, N>) -> anyhow::Result<()>,
) -> anyhow::Result<ArmMetrics> {
    run_observed(sc, link, qemu, |r, _| sink(r))
}

/// [`run_checked`], handing `sink` the plant's state at each sample too (the arms, for drawing).
pub fn run_observed<const R: usize, const N: usize>(
    sc: &ArmScenario<R, N>,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&ArmRecord<R, N>, &ChainState<N>) -> anyhow::Result<()>,
) -> anyhow::Result<ArmMetrics> {
    let mut sim = ArmSim::open(sc, link, qemu)?;
    let steps = sim.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let obstacles = sc.obstacles();
    let mut m = ArmMetrics {
        kappa,
        max_abs_e_track: vec![0.0; R],
        tail_max_abs_e_track: vec![0.0; R],
        tail_max_abs_e_est: vec![0.0; R],
        mass: crate::one_d::team::MassMetrics::new(sc.plant.object_mass_kg, sc.leader.arm.object.mass_kg as f64),
        ..Default::default()
    };
    // The previous sample's state and acceleration: a wrench at a sample was measured under them.
    let mut prev: Option<(ChainState<N>, SVector<f64, R>)> = None;
    loop {
        let state = *sim.state();
        let Some(r) = sim.step()? else { break };
        m.steps += 1;
        sink(r, &state)?;
        let fl = r.p_dl();
        let e_track = r.pose - fl;
        let e_est = fl - r.p_df();
        if let Some(rho) = r.rho {
            let xi = (r.pose - r.p_df()).component_div(&rho) * kappa;
            let worst = xi.abs().max();
            m.max_abs_xi = m.max_abs_xi.max(worst);
            if worst >= 1.0 {
                m.funnel_violations += 1;
            }
        }
        for k in 0..R {
            m.max_abs_e_track[k] = m.max_abs_e_track[k].max(e_track[k].abs());
        }
        for w in &r.wrench {
            let f = if R == 3 { w.rows(0, 2).norm() } else { w.rows(0, 3).norm() };
            let mo = if R == 3 { w[2].abs() } else { w.rows(3, 3).norm() };
            m.max_grasp_force_n = m.max_grasp_force_n.max(f);
            m.max_grasp_moment_nm = m.max_grasp_moment_nm.max(mo);
        }
        for o in &obstacles {
            let c = segment_clearance(r.grasp_xy[0], r.grasp_xy[1], *o);
            m.min_obstacle_clearance_m = Some(m.min_obstacle_clearance_m.map_or(c, |v: f64| v.min(c)));
        }
        m.max_grasp_constraint_error = m.max_grasp_constraint_error.max(r.grasp_error);
        if r.cmd_l.status().mode == Mode::Fault || r.cmd_f.status().mode == Mode::Fault {
            m.fault_ticks += 1;
            m.first_fault_s.get_or_insert(r.t);
        }
        let projected = r.cmd_l.status().flags & tacit_controllers::flags::MASS_PROJECTED != 0;
        m.mass.observe(r.t, r.cmd_l.object_mass_kg as f64, projected, r.tick >= tail_from);
        if r.tick >= tail_from {
            m.tail_samples += 1;
            for k in 0..R {
                m.tail_max_abs_e_track[k] = m.tail_max_abs_e_track[k].max(e_track[k].abs());
                m.tail_max_abs_e_est[k] = m.tail_max_abs_e_est[k].max(e_est[k].abs());
            }
            if let Some((ps, pa)) = &prev {
                let (want, load) = load_share_targets(sc, ps, pa);
                m.tail_max_load_n = m.tail_max_load_n.max(load.norm());
                for ((worst, w), f) in m.tail_load_share_residual_n.iter_mut().zip(&want).zip(&r.wrench) {
                    *worst = worst.max((f - w).norm());
                }
            }
        }
        prev = Some((state, r.accel));
    }
    m.diverged_at_s = sim.diverged_at();
    m.fault_counts = sim.fault_counts();
    Ok(m)
}

/// The claims of the scenario's `[claims]` table, each judged on this run, with what was measured.
/// Every claim is over the whole run, so a run that stopped early (diverged) holds none of them: each
/// is failed by what the run reached, or not evaluated (and says why).
pub fn judge<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, m: &ArmMetrics) -> Vec<Judged> {
    use crate::output::claim::sig;
    let c = &sc.claims;
    let reach = Reach::of(m.diverged_at_s, m.steps, sc.steps());
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| sig(*x, 2)).collect::<Vec<_>>().join(", "));
    let mut out = vec![
        reach.every(
            format!("tracking |p_o − p_dl| within {:?} at every sample", c.max_tracking_error.as_slice()),
            m.max_abs_e_track.iter().zip(c.max_tracking_error.iter()).all(|(v, b)| v <= b),
            format!("max |p_o − p_dl| = {} (m; rad for rotations)", list(&m.max_abs_e_track)),
        ),
        reach.every(
            format!("grasp forces ≤ {} N", c.max_grasp_force_n),
            m.max_grasp_force_n <= c.max_grasp_force_n,
            format!("max {} N", sig(m.max_grasp_force_n, 3)),
        ),
        reach.every(
            format!("grasp moments ≤ {} N·m", c.max_grasp_moment_nm),
            m.max_grasp_moment_nm <= c.max_grasp_moment_nm,
            format!("max {} N·m", sig(m.max_grasp_moment_nm, 3)),
        ),
        reach.every(
            "no controller fault",
            m.fault_ticks == 0,
            match m.first_fault_s {
                Some(t) => format!("{} fault ticks, the first at t = {} s", m.fault_ticks, sig(t, 3)),
                None => "0 fault ticks".into(),
            },
        ),
        reach.to_end("the closed chain stays bounded to the end", format!("ran all {} ticks", m.steps)),
    ];
    if let Some(cl) = m.min_obstacle_clearance_m {
        out.push(reach.every(
            format!("obstacle clearance ≥ {} m", c.min_obstacle_clearance_m),
            cl >= c.min_obstacle_clearance_m,
            format!("least clearance {} m", sig(cl, 3)),
        ));
    }
    let quarter = Window::last_quarter(m.tail_samples, (sc.steps() - sc.steps() / 4) as f64 / sc.sim.control_rate_hz);
    if let Some(b) = &c.tail_max_tracking_error {
        out.push(reach.over(
            &quarter,
            format!("tracking |p_o − p_dl| within {:?} over the last quarter", b.as_slice()),
            m.tail_max_abs_e_track.iter().zip(b.iter()).all(|(v, b)| v <= b),
            format!("last quarter max |p_o − p_dl| = {} (m; rad for rotations)", list(&m.tail_max_abs_e_track)),
        ));
    }
    if sc.leader.mass_adaptation.is_some() {
        let ms = &m.mass;
        out.push(reach.over(
            &quarter,
            format!(
                "M̂_o settles within 1% of M_o = {} kg over the last quarter (docs/adaptive-mass.md §5)",
                ms.true_kg
            ),
            ms.tail_max_abs_error_kg < 0.01 * ms.true_kg,
            format!(
                "M̂_o {} → {} kg, last quarter max |M̂_o − M_o| = {} kg, projection active on {} ticks",
                sig(ms.initial_kg, 4),
                sig(ms.final_kg, 4),
                sig(ms.tail_max_abs_error_kg, 2),
                ms.projection_ticks
            ),
        ));
    }
    if matches!(sc.follower.estimator, ArmEstimator::Ppc { .. }) {
        out.push(reach.every(
            "estimation error inside ρ at every sample",
            m.funnel_violations == 0,
            format!("{} violations in {} samples, max |ξ| = {}", m.funnel_violations, m.steps, sig(m.max_abs_xi, 3)),
        ));
    }
    out
}

/// The claims, each with whether this run kept it (a claim not evaluated is not kept) and what was
/// measured.
pub fn claims<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, m: &ArmMetrics) -> Vec<Claim> {
    judge(sc, m).iter().map(Judged::to_claim).collect()
}

/// The coordinate suffixes of the trace columns.
pub fn suffixes<const R: usize>() -> &'static [&'static str] {
    if R == 3 {
        &["_x", "_y", "_rz"]
    } else {
        &["_x", "_y", "_z", "_rx", "_ry", "_rz"]
    }
}

/// The `trace.csv` header: each per-coordinate column of the 1-D trace, suffixed.
pub fn trace_columns<const R: usize>() -> Vec<String> {
    let mut cols = vec!["t".to_string()];
    for base in ["p_o", "v_o", "p_dl", "p_df", "e_track", "e_est", "rho", "F_l", "F_f", "U_l", "U_f"] {
        for s in suffixes::<R>() {
            cols.push(format!("{base}{s}"));
        }
    }
    cols.push("m_hat".into());
    cols.push("status_l".into());
    cols.push("status_f".into());
    cols
}

/// One B2/B3 `trace.csv` row of `r`, in [`trace_columns`] order, into `out` (cleared first).
pub fn trace_cells<const R: usize, const N: usize>(r: &ArmRecord<R, N>, out: &mut Vec<Cell>) {
    let (pdl, pdf) = (r.p_dl(), r.p_df());
    let rho = r.rho.unwrap_or_else(|| SVector::repeat(f64::NAN));
    let groups = [
        r.pose,
        r.twist,
        pdl,
        pdf,
        r.pose - pdl,
        pdl - pdf,
        rho,
        r.wrench[0],
        r.wrench[1],
        r.cmd_l.task_force.map(|v| v as f64),
        r.cmd_f.task_force.map(|v| v as f64),
    ];
    out.clear();
    out.push(Cell::F64(r.t));
    for g in groups {
        out.extend(g.iter().map(|v| Cell::F64(*v)));
    }
    out.push(Cell::F64(r.cmd_l.object_mass_kg as f64));
    out.extend([r.cmd_l.status().word(), r.cmd_f.status().word()].map(Cell::Word));
}

/// Streams a B2/B3 `trace.csv`.
pub struct ArmTrace<W: std::io::Write> {
    w: csv::Writer<W>,
    row: Vec<Cell>,
}

impl<W: std::io::Write> ArmTrace<W> {
    pub fn new<const R: usize>(out: W) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        let cols = trace_columns::<R>();
        w.write_record(&cols)?;
        Ok(ArmTrace { w, row: Vec::with_capacity(cols.len()) })
    }

    pub fn write<const R: usize, const N: usize>(&mut self, r: &ArmRecord<R, N>) -> csv::Result<()> {
        trace_cells(r, &mut self.row);
        crate::output::columns::write_row(&mut self.w, &self.row)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

impl<const R: usize, const N: usize> From<&ArmRecord<R, N>> for crate::output::plot::ArmPoint {
    fn from(r: &ArmRecord<R, N>) -> Self {
        let (dl, df) = (r.p_dl(), r.p_df());
        let rho = r.rho.map_or(vec![f64::NAN; R], |v| v.iter().copied().collect());
        let force = |w: &nalgebra::SVector<f64, R>| if R == 3 { w.rows(0, 2).norm() } else { w.rows(0, 3).norm() };
        crate::output::plot::ArmPoint {
            t: r.t,
            e_est: (dl - df).iter().copied().collect(),
            e_track: (r.pose - dl).iter().copied().collect(),
            rho,
            f_l: force(&r.wrench[0]),
            f_f: force(&r.wrench[1]),
            p_o: [r.pose[0], r.pose[1]],
            p_dl: [dl[0], dl[1]],
            p_df: [df[0], df[1]],
            grasps: r.grasp_xy,
        }
    }
}
