//! Scenario B in one task coordinate (thesis §3.3): two manipulators rigidly holding one object.
//!
//! The plant is the true closed chain in f64: with rigid grasps every body shares the object's
//! acceleration, so each substep solves the constrained dynamics for that acceleration and for the
//! grasp forces (no spring stands in for the grasp). The wrist sensors report the grasp force as a
//! real sensor would: at the sample instant, under the command held over the last period.

pub mod claims;
mod family;
mod run;
pub use run::*;

/// B1's trace kind.
pub const PAIR_TRACE: crate::output::columns::TraceKind =
    crate::output::columns::TraceKind { name: KIND, columns: crate::one_d::columns::column };

use crate::link::LinkKind;
use crate::link::{LinkError, RobotLink};
use crate::output::columns::Cell;
use serde::{Deserialize, Serialize};
use std::path::Path;
use tacit_controllers::manip::one_d::{
    ImpedanceParams, ManipFollower, ManipFollowerParams, ManipLeader, ManipLeaderParams, ManipSensors, TeamParams,
};
use tacit_controllers::{Configure, Reply};

use crate::input::{invalid, ScenarioError, SimSection};
use crate::one_d::input::{plausible_1d, EstimatorToml, LeaderToml, ManipInitial, POSITION_LIMIT_M};
use crate::one_d::team::{TeamPlant, TeamScenario};

/// `[plant]` of a manipulator scenario.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManipPlant {
    pub leader_mass_kg: f64,
    pub follower_mass_kg: f64,
    pub object_mass_kg: f64,
    /// Gravity along the task axis (m/s²).
    pub gravity_mps2: f64,
    /// l_l: leader end effector minus object position (m).
    pub leader_grasp_offset_m: f64,
    pub follower_grasp_offset_m: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FollowerToml {
    impedance: ImpedanceParams,
    estimator: EstimatorToml,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManipToml {
    #[allow(dead_code)]
    kind: String,
    name: String,
    description: String,
    sim: SimSection,
    plant: ManipPlant,
    initial: ManipInitial,
    leader: LeaderToml,
    follower: FollowerToml,
    faults: Option<crate::link::faults::Faults>,
}

/// A validated one-coordinate manipulator scenario.
#[derive(Clone, Debug)]
pub struct ManipScenario {
    pub name: String,
    pub description: String,
    pub sim: SimSection,
    pub plant: ManipPlant,
    pub initial: ManipInitial,
    pub leader: ManipLeaderParams,
    pub follower: ManipFollowerParams,
    /// `[faults]` (none if absent).
    pub faults: Option<crate::link::faults::Faults>,
}

/// The `kind` every manipulator scenario file declares.
pub const KIND: &str = "manipulator-1d";

impl ManipScenario {
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&crate::input::read_text(path)?, &path.display().to_string())
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let raw: ManipToml = crate::input::parse_toml(text, origin)?;
        let fi = raw.follower.impedance;
        // Two robots: c_l = 1 − c_f (3.13), which makes κ of (N.5) the two-robot factor.
        let team = TeamParams { robots: 2, leader_load_share: 1.0 - fi.load_share };
        let sc = ManipScenario {
            name: raw.name,
            description: raw.description,
            sim: raw.sim,
            plant: raw.plant,
            initial: raw.initial,
            leader: raw.leader.to_params(fi.object_mass_kg),
            follower: ManipFollowerParams { impedance: fi, estimator: raw.follower.estimator.to_params(), team },
            faults: raw.faults,
        };
        sc.validate(origin)?;
        if let Some(f) = &sc.faults {
            f.validate::<ManipSensors, ManipSensors>(origin, sc.sim.control_rate_hz)?;
            f.validate_times(origin, sc.sim.duration_s)?;
        }
        Ok(sc)
    }

    fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        self.sim.validate(origin)?;
        let p = &self.plant;
        for (k, v) in [
            ("plant.leader_mass_kg", p.leader_mass_kg),
            ("plant.follower_mass_kg", p.follower_mass_kg),
            ("plant.object_mass_kg", p.object_mass_kg),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(invalid(origin, k, format!("is {}; it must be > 0", crate::input::num(v))));
            }
        }
        plausible_1d(
            origin,
            p.gravity_mps2,
            &[p.leader_grasp_offset_m, p.follower_grasp_offset_m],
            &self.initial,
            |k| {
                if k == 0 {
                    "plant.leader_grasp_offset_m".into()
                } else {
                    "plant.follower_grasp_offset_m".into()
                }
            },
        )?;
        let rate = self.sim.control_rate_hz as f32;
        let mut l = ManipLeader::new();
        tacit_controllers::Controller::configure(
            &mut l,
            &Configure { control_rate_hz: rate, hold_ticks: self.sim.hold_ticks, params: self.leader },
        )
        .map_err(|e| {
            invalid(origin, &crate::one_d::team::leader_key(e.param, "follower"), crate::input::refusal_reason(&e))
        })?;
        let mut f = ManipFollower::new();
        tacit_controllers::Controller::configure(
            &mut f,
            &Configure { control_rate_hz: rate, hold_ticks: self.sim.hold_ticks, params: self.follower },
        )
        .map_err(|e| invalid(origin, &format!("follower.{}", e.param), crate::input::refusal_reason(&e)))?;
        let (li, fi) = (&self.leader.impedance, &self.follower.impedance);
        if ((li.load_share + fi.load_share) - 1.0).abs() > 1e-6 {
            return Err(invalid(
                origin,
                "follower.impedance.load_share",
                format!("c_l + c_f must be 1 (3.13); they are {} + {}", li.load_share, fi.load_share),
            ));
        }
        if (li.internal_force_n + fi.internal_force_n).abs() > 1e-6 {
            return Err(invalid(
                origin,
                "follower.impedance.internal_force_n",
                "internal forces must cancel (they lie in the null space of G, (3.9))".into(),
            ));
        }
        if li.target_inertia_kg != fi.target_inertia_kg {
            return Err(invalid(
                origin,
                "follower.impedance.target_inertia_kg",
                "both robots must use the same target inertia".into(),
            ));
        }
        // Assumption 3.1 holds by construction: p_df(0) = p_o(0) gives e(0) = 0 < ρ(0).
        Ok(())
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// κ = (2 + r)/(1 + r c_l): the follower's error is e = κ(p_o − p_df) (see `tacit_controllers::manip::one_d`).
    pub fn kappa(&self) -> f64 {
        let i = &self.follower.impedance;
        let r = i.object_mass_kg as f64 / i.target_inertia_kg as f64;
        (2.0 + r) / (1.0 + r * (1.0 - i.load_share as f64))
    }

    /// ρ(t) of the PPC estimator, or `None` for the baseline.
    pub fn rho(&self, t: f64) -> Option<f64> {
        crate::one_d::team::rho_of(&self.follower.estimator, t)
    }

    /// The same two robots as a team scenario (the N-robot path; `docs/n-followers.md`).
    pub fn team(&self) -> crate::one_d::team::TeamScenario {
        crate::one_d::team::TeamScenario::from(self)
    }
}

/// One tick of a manipulator run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManipRecord {
    pub tick: u64,
    pub t: f64,
    pub p_o: f64,
    pub v_o: f64,
    /// Acceleration held over the period that starts at this sample.
    pub a_o: f64,
    /// Grasp forces at the sample (under the previous command), as the wrists measured them.
    pub f_l: f64,
    pub f_f: f64,
    pub cmd_l: tacit_controllers::manip::one_d::ManipCommand,
    pub cmd_f: tacit_controllers::manip::one_d::ManipCommand,
    pub rho: Option<f64>,
}

impl ManipRecord {
    pub fn p_dl(&self) -> f64 {
        self.cmd_l.desired_m as f64
    }
    pub fn p_df(&self) -> f64 {
        self.cmd_f.desired_m as f64
    }
}

/// The closed chain, the clock and the two links: [`crate::one_d::team::TeamSim`] with one follower.
pub struct ManipSim {
    inner: crate::one_d::team::TeamSim,
    record: Option<ManipRecord>,
}

impl ManipSim {
    pub fn new(sc: &ManipScenario, link: LinkKind) -> Result<Self, LinkError> {
        Ok(Self::wrap(crate::one_d::team::TeamSim::new(&sc.team(), link)?))
    }

    /// Against the `manip-leader` and `manip-follower` firmware images in QEMU.
    pub fn new_qemu(sc: &ManipScenario, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        Ok(Self::wrap(crate::one_d::team::TeamSim::new_qemu(&sc.team(), opts)?))
    }

    /// On `link`; `qemu` says how to start the images and is read only for [`LinkKind::Qemu`].
    pub fn open(sc: &ManipScenario, link: LinkKind, qemu: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        Ok(Self::wrap(crate::one_d::team::TeamSim::open(&sc.team(), link, qemu)?))
    }

    fn wrap(inner: crate::one_d::team::TeamSim) -> Self {
        ManipSim { inner, record: None }
    }

    /// What the faults did so far, leader then follower.
    pub fn fault_counts(&self) -> [crate::link::faults::FaultCounts; 2] {
        let c = self.inner.fault_counts();
        [c.first().copied().unwrap_or_default(), c.get(1).copied().unwrap_or_default()]
    }

    pub fn with_links(
        sc: &ManipScenario,
        leader: Box<dyn RobotLink<ManipLeader>>,
        follower: Box<dyn RobotLink<ManipFollower>>,
    ) -> Result<Self, LinkError> {
        Ok(Self::wrap(crate::one_d::team::TeamSim::with_links(&sc.team(), leader, vec![follower])?))
    }

    pub fn steps(&self) -> u64 {
        self.inner.steps()
    }

    pub fn last_record(&self) -> Option<&ManipRecord> {
        self.record.as_ref()
    }

    /// Solves the rigid closed chain for the common acceleration and the grasp forces, given the
    /// robots' task-space forces: (M_l + M_f + M_o) a = U_l + U_f − (M_l + M_f + M_o) g, and from
    /// (3.5) F_i = M_i (a + g) − U_i (the object's (3.8) then holds: M_o(a + g) = −F_l − F_f).
    pub fn constrained(&self, u_l: f64, u_f: f64) -> (f64, f64, f64) {
        let mut f = [0.0; 2];
        let a = self.inner.constrained_into(&[u_l, u_f], &mut f);
        (a, f[0], f[1])
    }

    /// One tick; `None` at the end.
    pub fn step(&mut self) -> Result<Option<&ManipRecord>, LinkError> {
        let Some(r) = self.inner.step()? else { return Ok(None) };
        let rec = self.record.insert(ManipRecord {
            tick: r.tick,
            t: r.t,
            p_o: r.p_o,
            v_o: r.v_o,
            a_o: r.a_o,
            f_l: r.forces[0],
            f_f: r.forces[1],
            cmd_l: r.commands[0],
            cmd_f: r.commands[1],
            rho: r.rho,
        });
        Ok(Some(rec))
    }
}

/// Metrics of a manipulator run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ManipMetrics {
    pub steps: u64,
    /// Samples where |e| ≥ ρ (PPC estimator only), e = κ(p_o − p_df).
    pub funnel_violations: u64,
    pub max_abs_xi: f64,
    /// Samples in the last quarter of the run (0 when the run stopped before it: then the `tail_*`
    /// numbers measure nothing, and summary.json writes them as null).
    pub tail_samples: u64,
    /// Over the last quarter of the run.
    pub tail_max_abs_e_est_m: f64,
    pub tail_max_abs_e_track_m: f64,
    pub max_abs_grasp_force_n: f64,
    /// The state left the physical range or went non-finite; the run was stopped there.
    pub diverged_at_s: Option<f64>,
    /// Ticks on which either robot reported a fault (e.g. a wrist force past its sensor's range).
    pub fault_ticks: u64,
    pub first_fault_s: Option<f64>,
    pub final_rho_m: Option<f64>,
    pub kappa: f64,
    /// The last quarter once ρ has settled, where the claims against ρ_∞ are judged.
    pub settled: super::settled::Settled,
    /// What the scenario's faults did, leader then follower.
    pub fault_counts: [crate::link::faults::FaultCounts; 2],
}

/// Runs a manipulator scenario to the end (or to divergence), handing each record to `sink`.
pub fn run(sc: &ManipScenario, link: LinkKind, sink: impl FnMut(&ManipRecord)) -> anyhow::Result<ManipMetrics> {
    run_with(sc, link, &crate::link::qemu::QemuOptions::default(), sink)
}

/// [`run`], with QEMU options for `LinkKind::Qemu`.
pub fn run_with(
    sc: &ManipScenario,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&ManipRecord),
) -> anyhow::Result<ManipMetrics> {
    run_checked(sc, link, qemu, |r| {
        sink(r);
        Ok(())
    })
}

/// [`run_with`], stopping at the first error of `sink` (a failed trace write) and returning it.
pub fn run_checked(
    sc: &ManipScenario,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&ManipRecord) -> anyhow::Result<()>,
) -> anyhow::Result<ManipMetrics> {
    let mut sim = ManipSim::open(sc, link, qemu)?;
    let steps = sim.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let settled = super::settled::Settled::new(&sc.follower.estimator, steps, sc.sim.control_rate_hz);
    let mut m = ManipMetrics { kappa, settled, ..Default::default() };
    while let Some(r) = sim.step()? {
        m.steps += 1;
        sink(r)?;
        if !(r.p_o.is_finite() && r.p_o.abs() < POSITION_LIMIT_M && r.f_l.abs() < 1e6) {
            m.diverged_at_s = Some(r.t);
            break;
        }
        if let Some(rho) = r.rho {
            let xi = kappa * (r.p_o - r.p_df()) / rho;
            m.max_abs_xi = m.max_abs_xi.max(xi.abs());
            if xi.abs() >= 1.0 {
                m.funnel_violations += 1;
            }
            m.final_rho_m = Some(rho);
        }
        m.max_abs_grasp_force_n = m.max_abs_grasp_force_n.max(r.f_l.abs()).max(r.f_f.abs());
        if r.cmd_l.status.mode == tacit_controllers::Mode::Fault
            || r.cmd_f.status.mode == tacit_controllers::Mode::Fault
        {
            m.fault_ticks += 1;
            m.first_fault_s.get_or_insert(r.t);
        }
        m.settled.observe(r.tick, (r.p_dl() - r.p_df()).abs(), (r.p_o - r.p_dl()).abs());
        if r.tick >= tail_from {
            m.tail_samples += 1;
            m.tail_max_abs_e_est_m = m.tail_max_abs_e_est_m.max((r.p_dl() - r.p_df()).abs());
            m.tail_max_abs_e_track_m = m.tail_max_abs_e_track_m.max((r.p_o - r.p_dl()).abs());
        }
    }
    m.fault_counts = sim.fault_counts();
    Ok(m)
}

/// Load-sharing residuals over the last quarter: max |F_i − (F_int,i − c_i M_o (a + g))| per robot.
///
/// Each wrist should carry its share of the object's inertial and gravity load plus its internal
/// force, the steady form of (3.12); F_i at a sample was measured under the previous period's a.
pub fn load_share_residuals(sc: &ManipScenario, records: &[ManipRecord]) -> (f64, f64) {
    let m_o = sc.plant.object_mass_kg;
    let g = sc.plant.gravity_mps2;
    let (li, fi) = (sc.leader.impedance, sc.follower.impedance);
    let from = records.len() - records.len() / 4;
    let mut worst = (0.0f64, 0.0f64);
    for w in records[from.max(1)..].iter().zip(&records[from.max(1) - 1..]) {
        let (r, prev) = w;
        let load = m_o * (prev.a_o + g);
        let want_l = li.internal_force_n as f64 - li.load_share as f64 * load;
        let want_f = fi.internal_force_n as f64 - fi.load_share as f64 * load;
        worst.0 = worst.0.max((r.f_l - want_l).abs());
        worst.1 = worst.1.max((r.f_f - want_f).abs());
    }
    worst
}

/// The exact `trace.csv` header for one coordinate.
pub const TRACE_COLUMNS: [&str; 14] =
    ["t", "p_o", "v_o", "p_dl", "p_df", "e_track", "e_est", "rho", "F_l", "F_f", "U_l", "U_f", "status_l", "status_f"];

/// One B1 `trace.csv` row of `r`, in [`TRACE_COLUMNS`] order, into `out` (cleared first).
pub fn trace_cells(r: &ManipRecord, out: &mut Vec<Cell>) {
    out.clear();
    out.extend(
        [
            r.t,
            r.p_o,
            r.v_o,
            r.p_dl(),
            r.p_df(),
            r.p_o - r.p_dl(),
            r.p_dl() - r.p_df(),
            r.rho.unwrap_or(f64::NAN),
            r.f_l,
            r.f_f,
            r.cmd_l.force_n as f64,
            r.cmd_f.force_n as f64,
        ]
        .map(Cell::F64),
    );
    out.extend([r.cmd_l.status().word(), r.cmd_f.status().word()].map(Cell::Word));
}

/// Streams the one-coordinate `trace.csv`.
pub struct ManipTrace<W: std::io::Write> {
    w: csv::Writer<W>,
    row: Vec<Cell>,
}

impl<W: std::io::Write> ManipTrace<W> {
    pub fn new(out: W) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        w.write_record(TRACE_COLUMNS)?;
        Ok(ManipTrace { w, row: Vec::with_capacity(TRACE_COLUMNS.len()) })
    }

    pub fn write(&mut self, r: &ManipRecord) -> csv::Result<()> {
        trace_cells(r, &mut self.row);
        crate::output::columns::write_row(&mut self.w, &self.row)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}

impl From<&ManipScenario> for TeamScenario {
    /// B1's two robots as a team of two.
    fn from(sc: &ManipScenario) -> Self {
        let p = &sc.plant;
        TeamScenario {
            name: sc.name.clone(),
            description: sc.description.clone(),
            sim: sc.sim.clone(),
            plant: TeamPlant {
                object_mass_kg: p.object_mass_kg,
                gravity_mps2: p.gravity_mps2,
                robot_mass_kg: vec![p.leader_mass_kg, p.follower_mass_kg],
                grasp_offset_m: vec![p.leader_grasp_offset_m, p.follower_grasp_offset_m],
            },
            initial: sc.initial.clone(),
            leader: sc.leader,
            // c_l = 1 − c_f (3.13) from the follower's current share, so edits of a loaded B1
            // scenario's shares carry over.
            followers: vec![ManipFollowerParams {
                team: TeamParams { robots: 2, leader_load_share: 1.0 - sc.follower.impedance.load_share },
                ..sc.follower
            }],
            faults: sc.faults.clone(),
        }
    }
}

impl From<&ManipRecord> for crate::output::plot::ManipPoint {
    fn from(r: &ManipRecord) -> Self {
        crate::output::plot::ManipPoint {
            t: r.t,
            e_est: r.p_dl() - r.p_df(),
            e_track: r.p_o - r.p_dl(),
            rho: r.rho.unwrap_or(f64::NAN),
            f_l: r.f_l,
            f_f: r.f_f,
        }
    }
}
