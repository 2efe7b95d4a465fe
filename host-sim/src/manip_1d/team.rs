//! Scenario B in one task coordinate with N robots: one leader and N − 1 followers rigidly holding
//! one object, no messages between them (`docs/n-followers.md`).
//!
//! The plant is B1's rigid closed chain with N bodies: every body shares the object's acceleration,
//! each substep solves the constrained dynamics for it and for the N grasp forces, and each wrist
//! reports its grasp force at the sample, under the command held over the last period. The
//! two-robot [`crate::manip_1d::pair::ManipSim`] runs on this plant, so B1 and an N = 2 team are one code path.

use crate::input::{invalid, ScenarioError, SimSection};
use crate::link::faults::{Counts, FaultCounts, Faults};
use crate::link::LinkKind;
use crate::link::{LinkError, RobotLink};
use crate::manip_1d::input::{EstimatorToml, LeaderToml, ManipInitial};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tacit_controllers::manip::one_d::{
    error_factor, Estimator, ImpedanceParams, Integration, ManipCommand, ManipFollower, ManipFollowerParams,
    ManipLeader, ManipLeaderParams, TeamParams,
};
use tacit_controllers::{flags, Configure, Mode, Reply};

/// The `kind` every N-robot one-coordinate scenario file declares.
pub const KIND: &str = "manipulator-1d-team";

/// The most followers a team scenario may hold.
pub const MAX_FOLLOWERS: usize = 16;

/// Link names of the followers, in order (the first keeps B1's name).
const FOLLOWER_NAMES: [&str; MAX_FOLLOWERS] = [
    "follower",
    "follower 2",
    "follower 3",
    "follower 4",
    "follower 5",
    "follower 6",
    "follower 7",
    "follower 8",
    "follower 9",
    "follower 10",
    "follower 11",
    "follower 12",
    "follower 13",
    "follower 14",
    "follower 15",
    "follower 16",
];

/// `[plant]` of a team scenario: the object, and each robot's task-space inertia and grasp offset,
/// leader first.
#[derive(Clone, Debug, Deserialize, Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TeamPlant {
    pub object_mass_kg: f64,
    /// Gravity along the task axis (m/s²).
    pub gravity_mps2: f64,
    /// M_i of the leader, then of each follower (kg).
    pub robot_mass_kg: Vec<f64>,
    /// l_i = p_i − p_o of the leader, then of each follower (m).
    pub grasp_offset_m: Vec<f64>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FollowerEntry {
    impedance: ImpedanceParams,
    estimator: EstimatorToml,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TeamToml {
    #[allow(dead_code)]
    kind: String,
    name: String,
    description: String,
    sim: SimSection,
    plant: TeamPlant,
    initial: ManipInitial,
    leader: LeaderToml,
    /// `[[follower]]`, one table per follower.
    follower: Vec<FollowerEntry>,
}

/// A validated one-coordinate scenario with one leader and N − 1 followers.
#[derive(Clone, Debug)]
pub struct TeamScenario {
    pub name: String,
    pub description: String,
    pub sim: SimSection,
    pub plant: TeamPlant,
    pub initial: ManipInitial,
    pub leader: ManipLeaderParams,
    /// Each follower's parameters; `team` is filled from the scenario (N, c_l).
    pub followers: Vec<ManipFollowerParams>,
    /// `[faults]`: only a two-robot [`ManipScenario`] carries them (leader, and the first follower).
    pub faults: Option<Faults>,
}

impl TeamScenario {
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&crate::input::read_text(path)?, &path.display().to_string())
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let raw: TeamToml = crate::input::parse_toml(text, origin)?;
        let n = raw.follower.len() + 1;
        if raw.follower.is_empty() || raw.follower.len() > MAX_FOLLOWERS {
            return Err(invalid(
                origin,
                "follower",
                format!("has {} entries; a team has 1 to {MAX_FOLLOWERS} followers", raw.follower.len()),
            ));
        }
        let followers_mass = raw.follower[0].impedance.object_mass_kg;
        let team = TeamParams { robots: n as u8, leader_load_share: raw.leader.impedance.load_share };
        let followers = raw
            .follower
            .iter()
            .map(|f| ManipFollowerParams { impedance: f.impedance, estimator: f.estimator.to_params(), team })
            .collect();
        let sc = TeamScenario {
            name: raw.name,
            description: raw.description,
            sim: raw.sim,
            plant: raw.plant,
            initial: raw.initial,
            leader: raw.leader.to_params(followers_mass),
            followers,
            faults: None,
        };
        sc.validate(origin)?;
        Ok(sc)
    }

    /// Everything a team file must satisfy, each refusal naming its key: the plant's per-robot
    /// arrays, every controller's own checks, and the assumptions of `docs/n-followers.md` (N.1)
    /// (shares summing to 1, internal forces to 0, one M_t, D and K) and §4 (identical estimators
    /// and one object mass).
    fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        self.sim.validate(origin)?;
        let n = self.robots();
        let p = &self.plant;
        for (k, v) in [("plant.robot_mass_kg", &p.robot_mass_kg), ("plant.grasp_offset_m", &p.grasp_offset_m)] {
            if v.len() != n {
                return Err(invalid(
                    origin,
                    k,
                    format!("has {} entries; the team has {n} robots (leader first)", v.len()),
                ));
            }
        }
        for (i, m) in p.robot_mass_kg.iter().enumerate() {
            if !(m.is_finite() && *m > 0.0) {
                return Err(invalid(origin, &format!("plant.robot_mass_kg[{i}]"), format!("is {m}; it must be > 0")));
            }
        }
        if let Some((i, l)) = p.grasp_offset_m.iter().enumerate().find(|(_, l)| !l.is_finite()) {
            return Err(invalid(origin, &format!("plant.grasp_offset_m[{i}]"), format!("is {l}; it must be finite")));
        }
        if !(p.object_mass_kg.is_finite() && p.object_mass_kg > 0.0) {
            return Err(invalid(origin, "plant.object_mass_kg", format!("is {}; it must be > 0", p.object_mass_kg)));
        }
        if !p.gravity_mps2.is_finite() {
            return Err(invalid(origin, "plant.gravity_mps2", "must be finite".into()));
        }
        crate::manip_1d::input::plausible_1d(origin, p.gravity_mps2, &p.grasp_offset_m, &self.initial, |k| {
            format!("plant.grasp_offset_m[{k}]")
        })?;
        self.configure_all(origin, |k| format!("follower[{k}]"))?;
        let li = &self.leader.impedance;
        let key = |k: usize, field: &str| format!("follower[{k}].impedance.{field}");
        let mut share = li.load_share as f64;
        let mut internal = li.internal_force_n as f64;
        let f0 = &self.followers[0];
        for (k, f) in self.followers.iter().enumerate() {
            let fi = &f.impedance;
            share += fi.load_share as f64;
            internal += fi.internal_force_n as f64;
            for (field, mine, leaders) in [
                ("target_inertia_kg", fi.target_inertia_kg, li.target_inertia_kg),
                ("damping_per_s", fi.damping_per_s, li.damping_per_s),
                ("stiffness_per_s2", fi.stiffness_per_s2, li.stiffness_per_s2),
                ("object_mass_kg", fi.object_mass_kg, li.object_mass_kg),
                ("gravity_mps2", fi.gravity_mps2, li.gravity_mps2),
            ] {
                if mine != leaders {
                    return Err(invalid(
                        origin,
                        &key(k, field),
                        format!("is {mine}, the leader's is {leaders}: every robot must use the same (docs/n-followers.md (N.1))"),
                    ));
                }
            }
            if f.estimator != f0.estimator {
                return Err(invalid(
                    origin,
                    &format!("follower[{k}].estimator"),
                    "differs from follower[0]'s: the N-robot result assumes identical estimators (docs/n-followers.md §4)"
                        .into(),
                ));
            }
        }
        if n >= 3 && matches!(f0.estimator, Estimator::Ppc { integration: Integration::Euler, .. }) {
            return Err(invalid(
                origin,
                "follower[0].estimator.integration",
                "is \"euler\": with N ≥ 3 robots the Euler step's mismatch with the fed-forward p̈_df grows like \
                 κ(κ − 1) and breaks the tracking bound (N.8) (docs/n-followers.md §5); use \"taylor2\""
                    .into(),
            ));
        }
        if (share - 1.0).abs() > 1e-6 {
            return Err(invalid(
                origin,
                &key(self.followers.len() - 1, "load_share"),
                format!("the leader's and the followers' load shares must sum to 1 (N.1); they sum to {share}"),
            ));
        }
        if internal.abs() > 1e-6 {
            return Err(invalid(
                origin,
                &key(self.followers.len() - 1, "internal_force_n"),
                format!(
                    "internal forces must sum to 0 (they lie in the null space of G, (3.9)); they sum to {internal}"
                ),
            ));
        }
        Ok(())
    }

    /// Configures a fresh controller per robot, mapping a refusal to `leader.<key>` or `<prefix(k)>.<key>`.
    fn configure_all(&self, origin: &str, prefix: impl Fn(usize) -> String) -> Result<(), ScenarioError> {
        let rate = self.sim.control_rate_hz as f32;
        let hold = self.sim.hold_ticks;
        let mut l = ManipLeader::new();
        tacit_controllers::Controller::configure(
            &mut l,
            &Configure { control_rate_hz: rate, hold_ticks: hold, params: self.leader },
        )
        .map_err(|e| invalid(origin, &leader_key(e.param, &prefix(0)), e.to_string()))?;
        for (k, fp) in self.followers.iter().enumerate() {
            let mut f = ManipFollower::new();
            tacit_controllers::Controller::configure(
                &mut f,
                &Configure { control_rate_hz: rate, hold_ticks: hold, params: *fp },
            )
            .map_err(|e| invalid(origin, &format!("{}.{}", prefix(k), e.param), e.to_string()))?;
        }
        Ok(())
    }

    /// N, the leader included.
    pub fn robots(&self) -> usize {
        self.followers.len() + 1
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// r = M̂_o/M_t as the followers configured it.
    fn ratio(&self) -> f64 {
        let i = &self.followers[0].impedance;
        i.object_mass_kg as f64 / i.target_inertia_kg as f64
    }

    /// κ = (N + r)/(1 + r c_l) (N.5), as the followers compute it.
    pub fn kappa(&self) -> f64 {
        let r = self.ratio();
        error_factor(self.robots() as f32, r as f32, self.leader.impedance.load_share) as f64
    }

    /// w_l = (1 + r c_l)/(N + r) (N.3): the leader's weight in where the object settles.
    pub fn leader_weight(&self) -> f64 {
        let r = self.ratio();
        (1.0 + r * self.leader.impedance.load_share as f64) / (self.robots() as f64 + r)
    }

    /// The ultimate bound of (N.8) on |p_o − p_dl|: (1 − w_l)ρ_∞ (PPC estimators only).
    pub fn track_bound(&self) -> Option<f64> {
        match self.followers[0].estimator {
            Estimator::Ppc { rho_inf_m, .. } => Some((1.0 - self.leader_weight()) * rho_inf_m as f64),
            Estimator::Baseline { .. } => None,
        }
    }

    /// The same team with every robot's object mass set to `m_hat` (the wrong mass they all start
    /// with, the leader's adaptation included).
    pub fn with_object_mass(mut self, m_hat: f32) -> Self {
        self.leader.impedance.object_mass_kg = m_hat;
        if let Some(a) = self.leader.mass_adaptation.as_mut() {
            a.followers_mass_kg = m_hat;
        }
        for f in &mut self.followers {
            f.impedance.object_mass_kg = m_hat;
        }
        self
    }

    /// The same robots with the leader's share `c_l` and the rest split equally among the followers
    /// (their grasps and bodies unchanged).
    pub fn with_leader_share(&self, c_l: f32) -> TeamScenario {
        let mut sc = self.clone();
        sc.leader.impedance.load_share = c_l;
        let c_f = (1.0 - c_l) / sc.followers.len().max(1) as f32;
        let robots = sc.robots() as u8;
        for f in &mut sc.followers {
            f.impedance.load_share = c_f;
            f.team = TeamParams { robots, leader_load_share: c_l };
        }
        sc
    }

    /// This team's leader and its first follower's estimator and impedance, made into a team of
    /// `robots` robots with the leader's share `c_l` and N − 1 equal follower shares, every robot of
    /// the first follower's inertia, grasps spread over [−0.5, 0.25] m (the teams of issue 17).
    pub fn with_equal_followers(&self, robots: usize, c_l: f32) -> TeamScenario {
        let nf = robots.clamp(2, MAX_FOLLOWERS + 1) - 1;
        let mut sc = self.clone();
        sc.leader.impedance.load_share = c_l;
        let c_f = (1.0 - c_l) / nf as f32;
        sc.followers = (0..nf)
            .map(|k| {
                let mut f = self.followers[0];
                f.impedance.load_share = c_f;
                f.impedance.grasp_offset_m = -0.5 + 0.75 * k as f32 / (nf.max(2) - 1) as f32;
                f.team = TeamParams { robots: (nf + 1) as u8, leader_load_share: c_l };
                f
            })
            .collect();
        let m_f = self.plant.robot_mass_kg.get(1).copied().unwrap_or(self.plant.robot_mass_kg[0]);
        sc.plant.robot_mass_kg = std::iter::once(self.plant.robot_mass_kg[0]).chain(vec![m_f; nf]).collect();
        sc.plant.grasp_offset_m = std::iter::once(self.plant.grasp_offset_m[0])
            .chain(sc.followers.iter().map(|f| f.impedance.grasp_offset_m as f64))
            .collect();
        sc.name = format!("{}-n{}-cl{c_l}", self.name, nf + 1);
        sc
    }

    /// ρ(t) of follower `k`'s PPC estimator, or `None` for the baseline.
    pub fn rho(&self, k: usize, t: f64) -> Option<f64> {
        rho_of(&self.followers[k].estimator, t)
    }
}

/// Where a refusal of the leader's parameter `param` points in the scenario file: the adaptation's own
/// keys under `leader.mass_adaptation`, M̂_F at the first follower's object mass, the rest under `leader`.
pub(crate) fn leader_key(param: &str, first_follower: &str) -> String {
    match param {
        "gain" | "min_kg" | "max_kg" => format!("leader.mass_adaptation.{param}"),
        "followers_mass_kg" => format!("{first_follower}.object_mass_kg"),
        _ => format!("leader.{param}"),
    }
}

/// ρ(t) of a PPC estimator in f64, or `None` for the baseline.
pub(crate) fn rho_of(e: &Estimator, t: f64) -> Option<f64> {
    match *e {
        Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, .. } => {
            Some((rho0_m as f64 - rho_inf_m as f64) * (-(decay_per_s as f64) * t).exp() + rho_inf_m as f64)
        }
        Estimator::Baseline { .. } => None,
    }
}

/// True for a file that declares `kind = "manipulator-1d-team"`.
pub fn is_team_file(path: &Path) -> bool {
    crate::arms::file_kind(path).is_some_and(|k| k == KIND)
}

/// One tick of an N-robot run: the object at the sample, and each robot's wrist force and command,
/// leader first.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct TeamRecord {
    pub tick: u64,
    pub t: f64,
    pub p_o: f64,
    pub v_o: f64,
    /// Acceleration held over the period that starts at this sample.
    pub a_o: f64,
    /// Grasp forces at the sample (under the previous command), as the wrists measured them.
    pub forces: Vec<f64>,
    pub commands: Vec<ManipCommand>,
    /// ρ(t) of the followers' estimator (the same on every follower, as `validate` requires), `None`
    /// for the baseline: computed once per tick for the metrics, the trace and the plots.
    pub rho: Option<f64>,
}

impl TeamRecord {
    /// The leader's desired position.
    pub fn p_dl(&self) -> f64 {
        self.commands[0].desired_m as f64
    }
    /// Follower `k`'s estimate p_df,k (k from 0).
    pub fn p_df(&self, k: usize) -> f64 {
        self.commands[k + 1].desired_m as f64
    }
}

/// The N-body closed chain, the clock and the N links.
pub struct TeamSim {
    sc: TeamScenario,
    leader: Box<dyn RobotLink<ManipLeader>>,
    followers: Vec<Box<dyn RobotLink<ManipFollower>>>,
    /// (Σ M_i) + M_o, summed leader first.
    total_mass: f64,
    p: f64,
    v: f64,
    /// What the wrists read at the next sample.
    forces: Vec<f64>,
    u: Vec<f64>,
    tick: u64,
    record: TeamRecord,
    fault_counts: Vec<Counts>,
}

impl TeamSim {
    pub fn new(sc: &TeamScenario, link: LinkKind) -> Result<Self, LinkError> {
        Self::with_kind(sc, link, &crate::link::qemu::QemuOptions::default())
    }

    /// Against the `manip-leader` and `manip-follower` firmware images in QEMU, one per robot.
    pub fn new_qemu(sc: &TeamScenario, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        Self::with_kind(sc, LinkKind::Qemu, opts)
    }

    fn with_kind(sc: &TeamScenario, link: LinkKind, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        if link == LinkKind::Qemu {
            crate::link::qemu::image_path(opts, "manip-leader")?;
            crate::link::qemu::image_path(opts, "manip-follower")?;
        }
        let counts: Vec<Counts> = (0..sc.robots()).map(|_| Counts::default()).collect();
        let (f, rate) = (sc.faults.as_ref(), sc.sim.control_rate_hz);
        let l = crate::link::faults::make_link(
            link,
            ManipLeader::new(),
            "leader",
            "manip-leader",
            f,
            rate,
            opts,
            &counts[0],
        )?;
        let mut fl = Vec::with_capacity(sc.followers.len());
        for k in 0..sc.followers.len() {
            // Faults (two-robot scenarios only) reach the first follower.
            let fk = if k == 0 { f } else { None };
            let name = FOLLOWER_NAMES[k.min(MAX_FOLLOWERS - 1)];
            // Followers share the `manip-follower` image; each gets its own log.
            let mut o = opts.clone();
            if k > 0 {
                o.log_name = Some(format!("manip-follower-{}", k + 1));
            }
            fl.push(crate::link::faults::make_link(
                link,
                ManipFollower::new(),
                name,
                "manip-follower",
                fk,
                rate,
                &o,
                &counts[k + 1],
            )?);
        }
        let mut sim = Self::with_links(sc, l, fl)?;
        sim.fault_counts = counts;
        Ok(sim)
    }

    /// What the faults did so far, leader first.
    pub fn fault_counts(&self) -> Vec<FaultCounts> {
        self.fault_counts.iter().map(|c| *c.borrow()).collect()
    }

    pub fn with_links(
        sc: &TeamScenario,
        mut leader: Box<dyn RobotLink<ManipLeader>>,
        mut followers: Vec<Box<dyn RobotLink<ManipFollower>>>,
    ) -> Result<Self, LinkError> {
        if followers.len() != sc.followers.len() {
            return Err(LinkError::Unsupported {
                robot: "follower",
                detail: format!("{} follower links for {} followers", followers.len(), sc.followers.len()),
            });
        }
        let rate = sc.sim.control_rate_hz as f32;
        let hold = sc.sim.hold_ticks;
        leader.configure(&Configure { control_rate_hz: rate, hold_ticks: hold, params: sc.leader })?;
        for (link, p) in followers.iter_mut().zip(&sc.followers) {
            link.configure(&Configure { control_rate_hz: rate, hold_ticks: hold, params: *p })?;
        }
        let m = &sc.plant.robot_mass_kg;
        let total_mass = m[1..].iter().fold(m[0], |acc, x| acc + x) + sc.plant.object_mass_kg;
        let n = sc.robots();
        Ok(TeamSim {
            sc: sc.clone(),
            leader,
            followers,
            total_mass,
            p: sc.initial.object_position_m,
            v: sc.initial.object_velocity_mps,
            // Before the first command nothing pushes: the grasps carry only what gravity asks of a
            // passive chain, which is no force between bodies falling together.
            forces: vec![0.0; n],
            u: vec![0.0; n],
            tick: 0,
            record: TeamRecord {
                forces: vec![0.0; n],
                commands: vec![ManipCommand::default(); n],
                ..Default::default()
            },
            fault_counts: Vec::new(),
        })
    }

    pub fn scenario(&self) -> &TeamScenario {
        &self.sc
    }

    pub fn steps(&self) -> u64 {
        self.sc.steps()
    }

    /// The last record (`None` before the first step).
    pub fn last_record(&self) -> Option<&TeamRecord> {
        (self.tick > 0).then_some(&self.record)
    }

    /// Solves the rigid closed chain for the common acceleration and the grasp forces, given the
    /// robots' task-space forces `u` (leader first): (Σ M_i + M_o) a = Σ U_i − (Σ M_i + M_o) g, and
    /// from (3.5) F_i = M_i (a + g) − U_i (the object's (3.8) then holds: M_o(a + g) = −Σ F_i).
    /// Writes the forces into `forces` and returns a.
    pub fn constrained_into(&self, u: &[f64], forces: &mut [f64]) -> f64 {
        let p = &self.sc.plant;
        let a = u[1..].iter().fold(u[0], |acc, x| acc + x) / self.total_mass - p.gravity_mps2;
        for ((f, m), ui) in forces.iter_mut().zip(&p.robot_mass_kg).zip(u) {
            *f = m * (a + p.gravity_mps2) - ui;
        }
        a
    }

    /// One tick; `None` at the end.
    pub fn step(&mut self) -> Result<Option<&TeamRecord>, LinkError> {
        if self.tick >= self.steps() {
            return Ok(None);
        }
        let t = self.tick as f64 / self.sc.sim.control_rate_hz;
        let offsets = &self.sc.plant.grasp_offset_m;
        let sensors = |i: usize| tacit_controllers::manip::one_d::ManipSensors {
            position_m: (self.p + offsets[i]) as f32,
            velocity_mps: self.v as f32,
            force_n: self.forces[i] as f32,
        };
        self.leader.send(&sensors(0))?;
        for (k, f) in self.followers.iter_mut().enumerate() {
            f.send(&sensors(k + 1))?;
        }
        let r = &mut self.record;
        r.commands[0] = self.leader.receive()?;
        for (k, f) in self.followers.iter_mut().enumerate() {
            r.commands[k + 1] = f.receive()?;
        }
        for (u, c) in self.u.iter_mut().zip(&r.commands) {
            *u = c.force_n as f64;
        }
        r.tick = self.tick;
        r.t = t;
        r.rho = self.sc.rho(0, t);
        r.p_o = self.p;
        r.v_o = self.v;
        r.forces.copy_from_slice(&self.forces);
        let mut next = std::mem::take(&mut self.forces);
        let a = self.constrained_into(&self.u, &mut next);
        self.forces = next;
        self.record.a_o = a;
        // Zero-order hold: a is constant over the period, so the substeps integrate it exactly.
        let h = 1.0 / self.sc.sim.control_rate_hz / self.sc.sim.substeps as f64;
        for _ in 0..self.sc.sim.substeps {
            self.p += self.v * h + 0.5 * a * h * h;
            self.v += a * h;
        }
        self.tick += 1;
        Ok(Some(&self.record))
    }
}

/// Per-follower metrics of an N-robot run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct FollowerMetrics {
    /// Samples where |e| ≥ ρ, e = κ(p_o − p_df) (PPC only), the first sample included.
    pub funnel_violations: u64,
    /// The same, after the first sample.
    pub funnel_violations_after_first: u64,
    pub max_abs_xi: f64,
    /// Over the last quarter: max |p_dl − p_df|.
    pub tail_max_abs_e_est_m: f64,
    /// Over the last quarter: max |p_o − p_df|, this follower's own impedance tracking error.
    pub tail_max_abs_e_track_m: f64,
    /// Over the last quarter: max |F − (F_int − c M_o (a + g))| (true M_o), as `load_share_residuals`.
    pub tail_max_abs_load_residual_n: f64,
    pub final_rho_m: Option<f64>,
}

/// The leader's object mass M̂_o over the run (constant without adaptation).
#[derive(Clone, Debug, Default, Serialize)]
pub struct MassMetrics {
    /// The plant's M_o (kg).
    pub true_kg: f64,
    pub initial_kg: f64,
    pub final_kg: f64,
    /// Over the last quarter: max |M̂_o − M_o| (kg).
    pub tail_max_abs_error_kg: f64,
    /// Ticks on which the leader reported `MASS_PROJECTED`.
    pub projection_ticks: u64,
    /// The first time after which |M̂_o − M_o| ≤ 1% of M_o for the rest of the run.
    pub within_1pct_from_s: Option<f64>,
}

/// Metrics of an N-robot run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TeamMetrics {
    pub steps: u64,
    pub robots: usize,
    /// κ of (N.5).
    pub kappa: f64,
    /// w_l of (N.3).
    pub leader_weight: f64,
    /// (1 − w_l)ρ_∞ of (N.8), PPC only.
    pub track_bound_m: Option<f64>,
    /// Samples in the last quarter of the run (0 when the run stopped before it: then every `tail_*`
    /// number here and in `followers` and `mass` measures nothing, and summary.json writes it as null).
    pub tail_samples: u64,
    /// Over the last quarter: max |p_o − p_dl|.
    pub tail_max_abs_e_track_m: f64,
    /// Over the last quarter: the leader's load-share residual (N).
    pub leader_tail_max_abs_load_residual_n: f64,
    pub max_abs_grasp_force_n: f64,
    /// Max over the run of |p_df,j − p_df,k| between any two followers (0 for one follower).
    pub max_follower_disagreement_m: f64,
    pub followers: Vec<FollowerMetrics>,
    pub mass: MassMetrics,
    /// The state left the physical range or went non-finite; the run was stopped there.
    pub diverged_at_s: Option<f64>,
    /// Ticks on which any robot reported a fault.
    pub fault_ticks: u64,
    pub first_fault_s: Option<f64>,
}

/// Runs an N-robot scenario to the end (or to divergence), handing each record to `sink`.
pub fn run(
    sc: &TeamScenario,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&TeamRecord),
) -> anyhow::Result<TeamMetrics> {
    run_checked(sc, link, qemu, |r| {
        sink(r);
        Ok(())
    })
}

/// [`run`], stopping at the first error of `sink` (a failed trace write) and returning it.
pub fn run_checked(
    sc: &TeamScenario,
    link: LinkKind,
    qemu: &crate::link::qemu::QemuOptions,
    mut sink: impl FnMut(&TeamRecord) -> anyhow::Result<()>,
) -> anyhow::Result<TeamMetrics> {
    let mut sim = match link {
        LinkKind::Qemu => TeamSim::new_qemu(sc, qemu)?,
        other => TeamSim::new(sc, other)?,
    };
    let steps = sim.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let nf = sc.followers.len();
    let (m_o, g) = (sc.plant.object_mass_kg, sc.plant.gravity_mps2);
    let m0 = sc.leader.impedance.object_mass_kg as f64;
    let mut m = TeamMetrics {
        robots: sc.robots(),
        kappa,
        leader_weight: sc.leader_weight(),
        track_bound_m: sc.track_bound(),
        followers: vec![FollowerMetrics::default(); nf],
        mass: MassMetrics { true_kg: m_o, initial_kg: m0, final_kg: m0, ..Default::default() },
        ..Default::default()
    };
    // What each robot should carry: c_i and F_int,i, leader first.
    let shares: Vec<(f64, f64)> = std::iter::once(&sc.leader.impedance)
        .chain(sc.followers.iter().map(|f| &f.impedance))
        .map(|i| (i.load_share as f64, i.internal_force_n as f64))
        .collect();
    let mut prev_a: Option<f64> = None;
    let mut mass_ok_since: Option<f64> = None;
    while let Some(r) = sim.step()? {
        m.steps += 1;
        sink(r)?;
        if !(r.p_o.is_finite()
            && r.p_o.abs() < crate::manip_1d::input::POSITION_LIMIT_M
            && r.forces.iter().all(|f| f.abs() < 1e6))
        {
            m.diverged_at_s = Some(r.t);
            break;
        }
        let tail = r.tick >= tail_from;
        m.tail_samples += u64::from(tail);
        for (k, fm) in m.followers.iter_mut().enumerate() {
            if let Some(rho) = r.rho {
                let xi = kappa * (r.p_o - r.p_df(k)) / rho;
                fm.max_abs_xi = fm.max_abs_xi.max(xi.abs());
                if xi.abs() >= 1.0 {
                    fm.funnel_violations += 1;
                    if r.tick > 0 {
                        fm.funnel_violations_after_first += 1;
                    }
                }
                fm.final_rho_m = Some(rho);
            }
            if tail {
                fm.tail_max_abs_e_est_m = fm.tail_max_abs_e_est_m.max((r.p_dl() - r.p_df(k)).abs());
                fm.tail_max_abs_e_track_m = fm.tail_max_abs_e_track_m.max((r.p_o - r.p_df(k)).abs());
            }
        }
        for j in 1..nf {
            m.max_follower_disagreement_m = m.max_follower_disagreement_m.max((r.p_df(j) - r.p_df(0)).abs());
        }
        for f in &r.forces {
            m.max_abs_grasp_force_n = m.max_abs_grasp_force_n.max(f.abs());
        }
        if r.commands.iter().any(|c| c.status.mode == Mode::Fault) {
            m.fault_ticks += 1;
            m.first_fault_s.get_or_insert(r.t);
        }
        let lc = &r.commands[0];
        if lc.status.flags & flags::MASS_PROJECTED != 0 {
            m.mass.projection_ticks += 1;
        }
        let m_hat = lc.object_mass_kg as f64;
        m.mass.final_kg = m_hat;
        if (m_hat - m_o).abs() <= 0.01 * m_o {
            mass_ok_since.get_or_insert(r.t);
        } else {
            mass_ok_since = None;
        }
        if tail {
            m.tail_max_abs_e_track_m = m.tail_max_abs_e_track_m.max((r.p_o - r.p_dl()).abs());
            m.mass.tail_max_abs_error_kg = m.mass.tail_max_abs_error_kg.max((m_hat - m_o).abs());
            if let Some(a) = prev_a {
                let load = m_o * (a + g);
                for (i, (f, (c, fint))) in r.forces.iter().zip(&shares).enumerate() {
                    let res = (f - (fint - c * load)).abs();
                    if i == 0 {
                        m.leader_tail_max_abs_load_residual_n = m.leader_tail_max_abs_load_residual_n.max(res);
                    } else {
                        let fm = &mut m.followers[i - 1];
                        fm.tail_max_abs_load_residual_n = fm.tail_max_abs_load_residual_n.max(res);
                    }
                }
            }
        }
        prev_a = Some(r.a_o);
    }
    m.mass.within_1pct_from_s = mass_ok_since;
    Ok(m)
}

/// Every claim the team kind makes (docs/n-followers.md, docs/adaptive-mass.md), judged on one run:
/// bounded to the end with no fault; with PPC estimators, every follower's funnel (Theorem 3.1 with κ
/// of (N.5)), the estimate within ρ_∞ (+5%) (N.7) and the tracking bound (1 − w_l)ρ_∞ (N.8) over the
/// last quarter (ρ there taken at the quarter's start, ρ_∞ for a long run); with N ≥ 3 the followers' agreement (§4); along gravity with the true mass, each
/// robot's load share; with the leader's adaptation, M̂_o within 1% of M_o. A claim over samples the
/// run never reached is not evaluated.
pub fn judge(sc: &TeamScenario, m: &TeamMetrics) -> Vec<(String, crate::output::claim::Verdict)> {
    use crate::output::claim::Verdict;
    let end = m.diverged_at_s.is_none() && m.steps == sc.steps();
    let every = |kept: bool| Verdict::every_sample(kept, end);
    let tail = |holds: bool| match (end && m.tail_samples > 0, holds) {
        (false, _) => Verdict::NotEvaluated,
        (true, true) => Verdict::Holds,
        (true, false) => Verdict::Fails,
    };
    let mut out = vec![
        ("the closed chain stays bounded to the end".to_string(), if end { Verdict::Holds } else { Verdict::Fails }),
        ("no controller fault".to_string(), every(m.fault_ticks == 0)),
    ];
    let nf = sc.followers.len();
    if let (Some(rho_tail), Some(_)) = (sc.rho(0, tail_start_s(sc)), m.track_bound_m) {
        // ρ is decreasing, so ρ at the last quarter's first sample bounds |e| over all of it (Theorem
        // 3.1); for a run of tens of seconds it is ρ_∞ to many digits.
        let bound = (1.0 - sc.leader_weight()) * rho_tail;
        let violations: u64 = m.followers.iter().map(|f| f.funnel_violations).sum();
        let max_xi = m.followers.iter().map(|f| f.max_abs_xi).fold(0.0, f64::max);
        let e_est = m.followers.iter().map(|f| f.tail_max_abs_e_est_m).fold(0.0, f64::max);
        out.push((
            format!(
                "every follower keeps |e| < ρ at every sample, e = κ(p_o − p_df), κ = {:.4} (Theorem 3.1, (N.5)): \
                 {violations} violations, max |ξ| = {max_xi:.3}",
                m.kappa
            ),
            every(violations == 0),
        ));
        out.push((
            format!("|p_dl − p_df| settles within ρ = {rho_tail:.4} m (+5%) over the last quarter (N.7): {e_est:.4} m"),
            tail(e_est < 1.05 * rho_tail),
        ));
        out.push((
            format!(
                "|p_o − p_dl| settles within (1 − w_l)ρ = {bound:.4} m over the last quarter (N.8): {:.4} m",
                m.tail_max_abs_e_track_m
            ),
            tail(m.tail_max_abs_e_track_m < bound),
        ));
    }
    if nf >= 2 {
        out.push((
            format!(
                "the followers hold one estimate, |p_df,j − p_df,k| < 10⁻⁶ m at every sample (§4): {:.1e} m",
                m.max_follower_disagreement_m
            ),
            every(m.max_follower_disagreement_m < 1e-6),
        ));
    }
    let p = &sc.plant;
    let true_mass = std::iter::once(&sc.leader.impedance)
        .chain(sc.followers.iter().map(|f| &f.impedance))
        .all(|i| i.object_mass_kg as f64 == p.object_mass_kg);
    let weight = p.object_mass_kg * p.gravity_mps2.abs();
    if sc.leader.mass_adaptation.is_none() && true_mass && weight > 0.0 {
        let worst = m
            .followers
            .iter()
            .map(|f| f.tail_max_abs_load_residual_n)
            .fold(m.leader_tail_max_abs_load_residual_n, f64::max);
        out.push((
            format!(
                "each robot carries its share c_i of the load, residual < 1% of the weight {weight:.3} N over the \
                 last quarter (3.12): {worst:.4} N"
            ),
            tail(worst < 0.01 * weight),
        ));
    }
    if sc.leader.mass_adaptation.is_some() {
        let ms = &m.mass;
        out.push((
            format!(
                "M̂_o settles within 1% of M_o = {} kg over the last quarter (docs/adaptive-mass.md): max |M̂_o − M_o| = {:.4} kg",
                ms.true_kg, ms.tail_max_abs_error_kg
            ),
            tail(ms.tail_max_abs_error_kg < 0.01 * ms.true_kg),
        ));
    }
    out
}

/// The time of the last quarter's first sample.
fn tail_start_s(sc: &TeamScenario) -> f64 {
    let steps = sc.steps();
    (steps - steps / 4) as f64 / sc.sim.control_rate_hz
}

/// The `trace.csv` header of an N-robot run with `followers` followers.
pub fn trace_columns(followers: usize) -> Vec<String> {
    let mut c: Vec<String> = ["t", "p_o", "v_o", "p_dl", "e_track", "m_hat"].iter().map(|s| s.to_string()).collect();
    for k in 1..=followers {
        c.extend([format!("p_df{k}"), format!("e_est{k}"), format!("rho{k}")]);
    }
    c.push("F_l".into());
    c.extend((1..=followers).map(|k| format!("F_f{k}")));
    c.push("U_l".into());
    c.extend((1..=followers).map(|k| format!("U_f{k}")));
    c.push("status_l".into());
    c.extend((1..=followers).map(|k| format!("status_f{k}")));
    c
}

/// Streams an N-robot `trace.csv` (columns of [`trace_columns`]).
pub struct TeamTrace<W: std::io::Write> {
    w: csv::Writer<W>,
    followers: usize,
}

impl<W: std::io::Write> TeamTrace<W> {
    pub fn new(out: W, sc: &TeamScenario) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        w.write_record(trace_columns(sc.followers.len()))?;
        Ok(TeamTrace { w, followers: sc.followers.len() })
    }

    pub fn write(&mut self, r: &TeamRecord) -> csv::Result<()> {
        let mut b = ryu::Buffer::new();
        let p_dl = r.p_dl();
        let head = [r.t, r.p_o, r.v_o, p_dl, r.p_o - p_dl, r.commands[0].object_mass_kg as f64];
        for v in head {
            self.w.write_field(b.format(v))?;
        }
        let rho = r.rho.unwrap_or(f64::NAN);
        for k in 0..self.followers {
            for v in [r.p_df(k), p_dl - r.p_df(k), rho] {
                self.w.write_field(b.format(v))?;
            }
        }
        for f in &r.forces {
            self.w.write_field(b.format(*f))?;
        }
        for c in &r.commands {
            self.w.write_field(b.format(c.force_n as f64))?;
        }
        let mut i = itoa::Buffer::new();
        for c in &r.commands {
            self.w.write_field(i.format(c.status().word()))?;
        }
        self.w.write_record(None::<&[u8]>)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}
