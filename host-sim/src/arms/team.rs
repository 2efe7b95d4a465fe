//! B6: three planar mobile manipulators (B2's robot), one leader and two followers, carrying one
//! object with no messages, on the n-robot closed chain of [`crate::arms::closed_chain`]
//! (`ClosedChain<3, 6, 3>`). Each robot knows its own grasp, the object model, its own share and
//! internal-wrench set point, and, off-line, n and the leader's share c_l (the followers' κ):
//! docs/n-followers.md §7.
//!
//! The claims: every follower's estimator funnel; the object's tracking; the realised load shares,
//! measured from the grasp wrenches; the internal wrench at its set point.

use super::scenario::{chain_f64, rpy, vector, EstimatorToml, ImpedanceToml, PathToml, PlantToml, RobotToml};
use super::*;
use tacit_controllers::manip::arms::{team_kappa, ArmTeam};

/// The `kind` of a B6 file.
pub const TEAM_KIND: &str = "manipulator-planar-team";
/// How many robots B6's plant holds: one leader and two followers.
pub const TEAM_ROBOTS: usize = 3;
const K: usize = TEAM_ROBOTS;

/// One robot of the team: where it holds the object, how it starts, its share and set point.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MemberToml {
    /// Its grasp point l_i in the object frame (m).
    grasp_m: [f32; 3],
    /// Its end effector's orientation in the object frame (rad).
    grasp_rpy_rad: [f32; 3],
    /// The joints' starting guess; the inverse kinematics puts the hand on the grasp.
    #[serde(deserialize_with = "vector")]
    posture: SVector<f64, 6>,
    /// c_i of (3.12).
    load_share: f32,
    /// F_set,i in object axes (fx, fy, mz); the set points must be internal (T.1).
    #[serde(deserialize_with = "vector")]
    internal_wrench: SVector<f32, 3>,
    #[serde(deserialize_with = "vector")]
    posture_stiffness: SVector<f32, 6>,
    null_damping: f32,
    /// The leader's on-board path; a follower has none.
    path: Option<PathToml<3>>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TeamObjectToml {
    mass_kg: f32,
    inertia_kgm2: [f32; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TeamInitialToml {
    #[serde(deserialize_with = "vector")]
    object_pose: SVector<f64, 3>,
}

/// `[claims]` of a B6 file.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TeamClaimsToml {
    /// Over the whole run, per coordinate: |p_o − p_dl| (m, m, rad).
    #[serde(deserialize_with = "vector")]
    pub max_tracking_error: SVector<f64, 3>,
    /// Over the last quarter, per coordinate: |p_o − p_dl| (m, m, rad).
    #[serde(deserialize_with = "vector")]
    pub tail_tracking_error: SVector<f64, 3>,
    /// Every grasp force's magnitude (N).
    pub max_grasp_force_n: f64,
    /// Every grasp moment's magnitude (N·m).
    pub max_grasp_moment_nm: f64,
    /// |ĉ_i − c_i| for every robot, ĉ_i the realised share of the object's load (T.9); absent: the
    /// shares are reported, not claimed (a load of inertia only, docs/n-followers.md (T.11)).
    pub load_share_tolerance: Option<f64>,
    /// |W_i − c_i L − W_int,i| at every sample, every robot (N and N·m, (T.10)).
    pub internal_wrench_tolerance_n: f64,
    /// The largest grasp constraint error the plant may show (m, rad).
    pub max_grasp_drift: f64,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TeamToml {
    #[allow(dead_code)]
    kind: String,
    name: String,
    description: String,
    sim: SimSection,
    robot: RobotToml,
    object: TeamObjectToml,
    plant: PlantToml,
    initial: TeamInitialToml,
    impedance: ImpedanceToml,
    ranges: ArmRanges,
    leader: MemberToml,
    follower: Vec<MemberToml>,
    /// Every follower's estimator: the same for all (docs/n-followers.md §4).
    estimator: EstimatorToml<3>,
    claims: TeamClaimsToml,
}

/// A validated B6 scenario.
#[derive(Clone, Debug)]
pub struct TeamArmScenario {
    pub name: String,
    pub description: String,
    pub sim: SimSection,
    pub plant: ClosedChain<3, 6, K>,
    pub initial: ChainState<6, K>,
    pub leader: ArmLeaderParams<3, 6>,
    pub followers: Vec<ArmFollowerParams<3, 6>>,
    pub claims: TeamClaimsToml,
}

/// W_int,i = −J_oiᵀ F_set,i for every robot, object axes: the internal wrench each applies at the
/// object's centre (T.1). Their sum is the set points' resultant, zero when they are internal.
fn set_point_wrenches(levers: &[Vector3<f64>; K], set: &[SVector<f64, 3>; K]) -> [SVector<f64, 3>; K] {
    std::array::from_fn(|i| -(crate::arms::closed_chain::object_jacobian::<3>(&levers[i]).transpose() * set[i]))
}

impl TeamArmScenario {
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&crate::input::read_text(path)?, &path.display().to_string())
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let raw: TeamToml = parse_toml(text, origin)?;
        if raw.kind != TEAM_KIND {
            return Err(invalid(origin, "kind", format!("is `{}`; this loader reads `{TEAM_KIND}`", raw.kind)));
        }
        raw.sim.validate(origin)?;
        if raw.follower.len() != K - 1 {
            return Err(invalid(
                origin,
                "follower",
                format!(
                    "has {} entries; B6's plant holds {K} robots: one leader and {} [[follower]] tables",
                    raw.follower.len(),
                    K - 1
                ),
            ));
        }
        if raw.robot.links.len() != 6 {
            return Err(invalid(
                origin,
                "robot.links",
                format!("has {} rows; the planar robot has 6 joints", raw.robot.links.len()),
            ));
        }
        let members: Vec<(&MemberToml, String)> = std::iter::once((&raw.leader, "leader".to_string()))
            .chain(raw.follower.iter().enumerate().map(|(k, f)| (f, format!("follower[{k}]"))))
            .collect();
        for (m, key) in &members[1..] {
            if m.path.is_some() {
                return Err(invalid(origin, &format!("{key}.path"), "only the leader has a path".into()));
            }
        }
        let Some(leader_path) = &raw.leader.path else {
            return Err(invalid(origin, "leader.path", "is missing: the leader needs its on-board path".into()));
        };
        let mut share_sum = 0.0f64;
        for (m, key) in &members {
            if !(m.load_share > 0.0 && m.load_share < 1.0) {
                return Err(invalid(
                    origin,
                    &format!("{key}.load_share"),
                    format!("is {}; a share must be in (0, 1)", m.load_share),
                ));
            }
            share_sum += m.load_share as f64;
        }
        if (share_sum - 1.0).abs() > 1e-6 {
            return Err(invalid(
                origin,
                "follower.load_share",
                format!("the shares must sum to 1 (docs/n-followers.md (N.1)); they sum to {share_sum}"),
            ));
        }
        let v3 = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        let levers: [Vector3<f64>; K] = std::array::from_fn(|i| v3(members[i].0.grasp_m));
        let set: [SVector<f64, 3>; K] = std::array::from_fn(|i| members[i].0.internal_wrench.map(|v| v as f64));
        let resultant: SVector<f64, 3> = set_point_wrenches(&levers, &set).iter().sum();
        if resultant.norm() > 1e-4 {
            return Err(invalid(
                origin,
                "leader.internal_wrench",
                format!(
                    "the set points are not internal: their resultant at the object's centre is \
                     ({:.4} N, {:.4} N, {:.4} N·m), it must be 0 (docs/n-followers.md (T.1))",
                    resultant[0], resultant[1], resultant[2]
                ),
            ));
        }
        let links = heapless::Vec::from_slice(&raw.robot.links)
            .map_err(|_| invalid(origin, "robot.links", "has more than 9 rows".into()))?;
        let model = RobotModel { base: raw.robot.base, links, gravity_mps2: raw.robot.gravity_mps2 };
        let chain = chain_f64::<6>(&model);
        let plant = ClosedChain::<3, 6, K> {
            robots: std::array::from_fn(|i| Holder {
                chain,
                grasp: levers[i],
                grasp_rot: rpy(members[i].0.grasp_rpy_rad),
            }),
            object_mass_kg: raw.object.mass_kg as f64,
            object_inertia_kgm2: v3(raw.object.inertia_kgm2),
            gravity: v3(raw.robot.gravity_mps2),
            baumgarte_per_s: raw.plant.baumgarte_per_s,
            solver: Default::default(),
            integrator: raw.plant.integrator,
        };
        if !(plant.baumgarte_per_s.is_finite() && plant.baumgarte_per_s > 0.0) {
            return Err(invalid(origin, "plant.baumgarte_per_s", "must be > 0".into()));
        }
        let x0 = crate::arms::closed_chain::expand(&raw.initial.object_pose);
        let p0 = Vector3::new(x0[0], x0[1], x0[2]);
        let rot0 = *Rotation3::new(Vector3::new(x0[3], x0[4], x0[5])).matrix();
        let mut q = [SVector::<f64, 6>::zeros(); K];
        for (i, (m, key)) in members.iter().enumerate() {
            let target = plant.grasp_pose(i, &p0, &rot0);
            q[i] = place::<3, 6>(&plant.robots[i].chain, &target, &m.posture).ok_or_else(|| {
                invalid(
                    origin,
                    &format!("{key}.posture"),
                    "cannot reach the grasp from this posture (the inverse kinematics did not converge)".into(),
                )
            })?;
        }
        let initial =
            ChainState { q, qd: [SVector::zeros(); K], p: p0, rot: rot0, v: Vector3::zeros(), w: Vector3::zeros() };
        let team = ArmTeam { robots: K as u8, leader_load_share: raw.leader.load_share };
        let arm = |i: usize| {
            let m = members[i].0;
            ArmParams {
                robot: model.clone(),
                object: ObjectModel {
                    mass_kg: raw.object.mass_kg,
                    inertia_kgm2: raw.object.inertia_kgm2,
                    grasp_m: m.grasp_m,
                    grasp_rpy_rad: m.grasp_rpy_rad,
                    // Unused in a team (its set points need no projection): its own grasp.
                    other_grasp_m: m.grasp_m,
                },
                impedance: ArmImpedance {
                    damping_per_s: raw.impedance.damping_per_s,
                    stiffness_per_s2: raw.impedance.stiffness_per_s2,
                    load_share: m.load_share,
                    internal_wrench: m.internal_wrench,
                    target_inertia_ratio: raw.impedance.target_inertia_ratio,
                    team: Some(team),
                },
                posture: Posture {
                    rest: q[i].map(|v| v as f32),
                    stiffness: m.posture_stiffness,
                    damping: m.null_damping,
                },
                ranges: raw.ranges,
            }
        };
        let estimator = raw.estimator.params();
        let sc = TeamArmScenario {
            name: raw.name.clone(),
            description: raw.description.clone(),
            sim: raw.sim.clone(),
            plant,
            initial,
            leader: ArmLeaderParams {
                arm: arm(0),
                path: leader_path.params(origin, "leader.path")?,
                mass_adaptation: None,
            },
            followers: (1..K).map(|i| ArmFollowerParams { arm: arm(i), estimator }).collect(),
            claims: raw.claims.clone(),
        };
        sc.validate(origin, &members.iter().map(|m| m.1.clone()).collect::<Vec<_>>())?;
        Ok(sc)
    }

    fn validate(&self, origin: &str, keys: &[String]) -> Result<(), ScenarioError> {
        let rate = self.sim.control_rate_hz as f32;
        let hold = self.sim.hold_ticks;
        let mut l = TransportLeader::<3, 6>::new();
        l.configure(&Configure { control_rate_hz: rate, hold_ticks: hold, params: self.leader.clone() })
            .map_err(|e| invalid(origin, &format!("leader.{}", e.param), crate::input::refusal_reason(&e)))?;
        for (k, p) in self.followers.iter().enumerate() {
            let mut f = TransportFollower::<3, 6>::new();
            f.configure(&Configure { control_rate_hz: rate, hold_ticks: hold, params: p.clone() }).map_err(|e| {
                invalid(origin, &format!("follower[{k}].{}", e.param), crate::input::refusal_reason(&e))
            })?;
        }
        let posture_keys: Vec<String> = keys.iter().map(|k| format!("{k}.posture")).collect();
        super::scenario::check_start(&self.plant, &self.initial, &self.leader, &posture_keys, origin)
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// Every robot's load share c_i, leader first.
    pub fn shares(&self) -> [f64; K] {
        std::array::from_fn(|i| self.arm(i).impedance.load_share as f64)
    }

    fn arm(&self, i: usize) -> &ArmParams<3, 6> {
        if i == 0 {
            &self.leader.arm
        } else {
            &self.followers[i - 1].arm
        }
    }

    /// κ = (n + r)/(1 + r c_l) (docs/n-followers.md (T.5)), in f64.
    pub fn kappa(&self) -> f64 {
        let i = &self.leader.arm.impedance;
        let r = 1.0 / i.target_inertia_ratio as f64;
        (K as f64 + r) / (1.0 + r * i.load_share as f64)
    }

    /// κ as the followers compute it (f32).
    pub fn kappa_f32(&self) -> f32 {
        let i = &self.leader.arm.impedance;
        team_kappa(K as u8, i.load_share, 1.0 / i.target_inertia_ratio)
    }

    /// The ultimate tracking bound (1 − w_l) ρ_∞ per coordinate (T.8), or `None` for the baseline.
    pub fn tracking_bound(&self) -> Option<SVector<f64, 3>> {
        match self.followers[0].estimator {
            ArmEstimator::Ppc { rho_inf, .. } => Some(rho_inf.map(|v| v as f64) * (1.0 - 1.0 / self.kappa())),
            ArmEstimator::Baseline { .. } => None,
        }
    }

    /// ρ_j(t) of the followers' PPC estimator, or `None` for the baseline.
    pub fn rho(&self, t: f64) -> Option<SVector<f64, 3>> {
        match self.followers[0].estimator {
            ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, .. } => Some(SVector::from_fn(|k, _| {
                (rho0[k] as f64 - rho_inf[k] as f64) * (-(decay_per_s as f64) * t).exp() + rho_inf[k] as f64
            })),
            ArmEstimator::Baseline { .. } => None,
        }
    }

    /// The object's load L = M_o ẍ + C_o ṗ + G_o (task rows) at `state` with acceleration `accel`.
    pub fn object_load(&self, state: &ChainState<6, K>, accel: &SVector<f64, 3>) -> SVector<f64, 3> {
        let pl = &self.plant;
        let i_w = state.rot * Matrix3::from_diagonal(&pl.object_inertia_kgm2) * state.rot.transpose();
        let mut mo6 = SMatrix::<f64, 6, 6>::identity() * pl.object_mass_kg;
        mo6.fixed_view_mut::<3, 3>(3, 3).copy_from(&i_w);
        let mo: SMatrix<f64, 3, 3> = tacit_controllers::manip::arms::select_square(&mo6);
        let g = -pl.gravity * pl.object_mass_kg;
        let gyro = state.w.cross(&(i_w * state.w));
        let bias: SVector<f64, 3> =
            tacit_controllers::manip::arms::select(&SVector::<f64, 6>::new(g.x, g.y, g.z, gyro.x, gyro.y, gyro.z));
        mo * accel + bias
    }

    /// Each robot's wrench on the object at its centre, W_i = −J_oiᵀ F_i (world axes), and its
    /// internal set point there, W_int,i = −J_oiᵀ R F_set,i (T.9).
    pub fn object_wrenches(
        &self,
        state: &ChainState<6, K>,
        wrench: &[SVector<f64, 3>; K],
    ) -> ([SVector<f64, 3>; K], [SVector<f64, 3>; K]) {
        let levers: [Vector3<f64>; K] = std::array::from_fn(|i| self.plant.lever(i, state));
        let c = state.rot[(0, 0)];
        let s = state.rot[(1, 0)];
        let rot = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
        let set: [SVector<f64, 3>; K] =
            std::array::from_fn(|i| rot * self.arm(i).impedance.internal_wrench.map(|v| v as f64));
        let w = std::array::from_fn(|i| {
            -(crate::arms::closed_chain::object_jacobian::<3>(&levers[i]).transpose() * wrench[i])
        });
        (w, set_point_wrenches(&levers, &set))
    }
}

/// One tick of a B6 run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TeamArmRecord {
    pub tick: u64,
    pub t: f64,
    pub pose: SVector<f64, 3>,
    pub twist: SVector<f64, 3>,
    /// Grasp wrenches at the sample (under the previous command), as the wrists measured them.
    pub wrench: [SVector<f64, 3>; K],
    /// The object's acceleration under the previous command at the sample: the one the wrenches
    /// were measured with (Σ_i W_i = M_o ẍ + b_o exactly).
    pub accel_read: SVector<f64, 3>,
    pub grasp_error: f64,
    /// Leader, then the followers.
    pub cmd: [ArmCommand<3, 6>; K],
    pub rho: Option<SVector<f64, 3>>,
}

impl TeamArmRecord {
    pub fn p_dl(&self) -> SVector<f64, 3> {
        self.cmd[0].desired.map(|v| v as f64)
    }
    /// Follower k's (0-based) estimate.
    pub fn p_df(&self, k: usize) -> SVector<f64, 3> {
        self.cmd[k + 1].desired.map(|v| v as f64)
    }
}

/// The closed chain of three, the clock and the three links.
pub struct TeamArmSim {
    sc: TeamArmScenario,
    leader: Box<dyn RobotLink<TransportLeader<3, 6>>>,
    followers: Vec<Box<dyn RobotLink<TransportFollower<3, 6>>>>,
    state: ChainState<6, K>,
    wrench: [SVector<f64, 3>; K],
    accel_read: SVector<f64, 3>,
    periods: crate::arms::closed_chain::Periods<3, 6, K>,
    tick: u64,
    diverged_at: Option<f64>,
}

/// The joint torques that hold the initial state at rest with each grasp at its set point:
/// τ_i = G_i − J_iᵀ F_set,i (world axes; the load is zero at rest without gravity along the plane).
pub fn team_holding_torques(sc: &TeamArmScenario) -> [SVector<f64, 6>; K] {
    let s = &sc.initial;
    let c = s.rot[(0, 0)];
    let sn = s.rot[(1, 0)];
    let rot = Matrix3::new(c, -sn, 0.0, sn, c, 0.0, 0.0, 0.0, 1.0);
    let load = sc.object_load(s, &SVector::zeros());
    std::array::from_fn(|i| {
        let ch = &sc.plant.robots[i].chain;
        let j = crate::arms::closed_chain::task_jacobian::<3, 6>(&ch.jacobian(&s.q[i]));
        let joi = crate::arms::closed_chain::object_jacobian::<3>(&sc.plant.lever(i, s));
        let share = sc.arm(i).impedance.load_share as f64;
        let f_d = rot * sc.arm(i).impedance.internal_wrench.map(|v| v as f64)
            - joi.try_inverse().unwrap_or_else(SMatrix::zeros).transpose() * (load * share);
        ch.gravity_torque(&s.q[i]) - j.transpose() * f_d
    })
}

impl TeamArmSim {
    /// On `link` (in-process or bytes; B6 has no firmware image).
    pub fn new(sc: &TeamArmScenario, link: LinkKind) -> Result<Self, LinkError> {
        if link == LinkKind::Qemu {
            return Err(LinkError::Unsupported {
                robot: "leader",
                detail: "B6 (three arms) has no firmware image run: use --link inproc or --link bytes".into(),
            });
        }
        let opts = crate::link::qemu::QemuOptions::default();
        let rate = sc.sim.control_rate_hz;
        let counts = crate::link::faults::Counts::default();
        let mut leader =
            crate::link::make_link(link, TransportLeader::new(), "leader", "arm-leader", None, rate, &opts, &counts)?;
        let hold = sc.sim.hold_ticks;
        leader.configure(&Configure { control_rate_hz: rate as f32, hold_ticks: hold, params: sc.leader.clone() })?;
        let mut followers = Vec::new();
        for p in &sc.followers {
            let mut f = crate::link::make_link(
                link,
                TransportFollower::new(),
                "follower",
                "arm-follower",
                None,
                rate,
                &opts,
                &counts,
            )?;
            f.configure(&Configure { control_rate_hz: rate as f32, hold_ticks: hold, params: p.clone() })?;
            followers.push(f);
        }
        let periods = crate::arms::closed_chain::Periods::new(&sc.plant, &sc.initial);
        let read = periods.at_sample(&sc.plant, &sc.initial, &team_holding_torques(sc));
        let (wrench, accel_read) = read.map_or(([SVector::zeros(); K], SVector::zeros()), |s| (s.wrench, s.xdd));
        Ok(TeamArmSim {
            sc: sc.clone(),
            leader,
            followers,
            state: sc.initial,
            wrench,
            accel_read,
            periods,
            tick: 0,
            diverged_at: None,
        })
    }

    pub fn state(&self) -> &ChainState<6, K> {
        &self.state
    }

    pub fn diverged_at(&self) -> Option<f64> {
        self.diverged_at
    }

    fn sample(&self, i: usize) -> ArmSensors<3, 6> {
        ArmSensors {
            q: self.state.q[i].map(|v| v as f32),
            qd: self.state.qd[i].map(|v| v as f32),
            wrench: self.wrench[i].map(|v| v as f32),
        }
    }

    /// One tick; `None` at the end or after the plant diverged.
    pub fn step(&mut self) -> Result<Option<TeamArmRecord>, LinkError> {
        if self.tick >= self.sc.steps() || self.diverged_at.is_some() {
            return Ok(None);
        }
        let t = self.tick as f64 / self.sc.sim.control_rate_hz;
        self.leader.send(&self.sample(0))?;
        for k in 0..self.followers.len() {
            let s = self.sample(k + 1);
            self.followers[k].send(&s)?;
        }
        let mut cmd = [self.leader.receive()?; K];
        for (k, f) in self.followers.iter_mut().enumerate() {
            cmd[k + 1] = f.receive()?;
        }
        let tau: [SVector<f64, 6>; K] = std::array::from_fn(|i| cmd[i].torque.map(|v| v as f64));
        let plant = &self.sc.plant;
        let grasp_error = self.periods.grasp_error(plant, &self.state);
        let rec = TeamArmRecord {
            tick: self.tick,
            t,
            pose: plant.object_pose(&self.state),
            twist: plant.object_twist(&self.state),
            wrench: self.wrench,
            accel_read: self.accel_read,
            grasp_error,
            cmd,
            rho: self.sc.rho(t),
        };
        let h = 1.0 / self.sc.sim.control_rate_hz / self.sc.sim.substeps as f64;
        let start = self.periods.at_sample(plant, &self.state, &tau);
        let read = start.and_then(|d| self.periods.advance(plant, &self.state, &tau, (h, self.sc.sim.substeps), &d));
        match read {
            Some((s, d)) if s.q.iter().all(|q| q.iter().all(|v| v.abs() < 1e6)) => {
                self.state = s;
                self.wrench = d.wrench;
                self.accel_read = d.xdd;
            }
            _ => self.diverged_at = Some(t),
        }
        self.tick += 1;
        Ok(Some(rec))
    }
}

/// One follower's numbers.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TeamFollowerMetrics {
    /// Samples where some |e_j| ≥ ρ_j, e = κ(p_o − p_df).
    pub funnel_violations: u64,
    pub max_abs_xi: f64,
    /// Over the last quarter: max |p_dl − p_df| per coordinate.
    pub tail_max_abs_e_est: Vec<f64>,
}

/// Metrics of a B6 run.
#[derive(Clone, Debug, Default, Serialize)]
pub struct TeamArmMetrics {
    pub steps: u64,
    pub tail_samples: u64,
    pub kappa: f64,
    /// w_l = 1/κ, the leader's weight in the object's motion (T.4).
    pub leader_weight: f64,
    pub followers: Vec<TeamFollowerMetrics>,
    /// Per coordinate, over the whole run and over the last quarter.
    pub max_abs_e_track: Vec<f64>,
    pub tail_max_abs_e_track: Vec<f64>,
    /// (1 − w_l) ρ_∞ per coordinate (T.8), if the estimator is PPC.
    pub tracking_bound: Option<Vec<f64>>,
    /// The most the two followers' estimates differ (m, rad).
    pub max_follower_disagreement: f64,
    pub max_grasp_force_n: f64,
    pub max_grasp_moment_nm: f64,
    pub max_grasp_constraint_error: f64,
    /// The set load shares c_i and the realised ones ĉ_i = Σ⟨W_i − W_int,i, L⟩ / Σ|L|² (T.9), leader first.
    pub load_shares: Vec<f64>,
    pub realised_load_shares: Vec<f64>,
    /// max_i |ĉ_i − c_i|.
    pub max_load_share_error: f64,
    /// Per robot: max over the run of |W_i − c_i L − W_int,i| (T.10), N and N·m.
    pub max_internal_wrench_error_n: Vec<f64>,
    /// The same over the last quarter.
    pub tail_max_internal_wrench_error_n: Vec<f64>,
    /// The largest |W_int,i|, the set points' size at the object, for scale.
    pub internal_wrench_set_point_n: f64,
    /// The largest |L| over the run, for scale.
    pub max_load_n: f64,
    pub diverged_at_s: Option<f64>,
    pub fault_ticks: u64,
    pub first_fault_s: Option<f64>,
}

/// Runs a B6 scenario to the end, handing each record and the state it was sampled at to `sink`.
pub fn run_team_arms(
    sc: &TeamArmScenario,
    link: LinkKind,
    mut sink: impl FnMut(&TeamArmRecord, &ChainState<6, K>) -> anyhow::Result<()>,
) -> anyhow::Result<TeamArmMetrics> {
    let mut sim = TeamArmSim::new(sc, link)?;
    let steps = sc.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let shares = sc.shares();
    let nf = sc.followers.len();
    let mut m = TeamArmMetrics {
        kappa,
        leader_weight: 1.0 / kappa,
        followers: vec![TeamFollowerMetrics { tail_max_abs_e_est: vec![0.0; 3], ..Default::default() }; nf],
        max_abs_e_track: vec![0.0; 3],
        tail_max_abs_e_track: vec![0.0; 3],
        tracking_bound: sc.tracking_bound().map(|b| b.as_slice().to_vec()),
        load_shares: shares.to_vec(),
        max_internal_wrench_error_n: vec![0.0; K],
        tail_max_internal_wrench_error_n: vec![0.0; K],
        ..Default::default()
    };
    let mut share_num = [0.0f64; K];
    let mut share_den = 0.0f64;
    loop {
        let state = *sim.state();
        let Some(r) = sim.step()? else { break };
        m.steps += 1;
        sink(&r, &state)?;
        let pdl = r.p_dl();
        let e_track = r.pose - pdl;
        let tail = r.tick >= tail_from;
        if tail {
            m.tail_samples += 1;
        }
        for k in 0..3 {
            m.max_abs_e_track[k] = m.max_abs_e_track[k].max(e_track[k].abs());
            if tail {
                m.tail_max_abs_e_track[k] = m.tail_max_abs_e_track[k].max(e_track[k].abs());
            }
        }
        for (j, f) in m.followers.iter_mut().enumerate() {
            if let Some(rho) = r.rho {
                let xi = (r.pose - r.p_df(j)).component_div(&rho) * kappa;
                let worst = xi.abs().max();
                f.max_abs_xi = f.max_abs_xi.max(worst);
                if worst >= 1.0 {
                    f.funnel_violations += 1;
                }
            }
            if tail {
                let e = pdl - r.p_df(j);
                for k in 0..3 {
                    f.tail_max_abs_e_est[k] = f.tail_max_abs_e_est[k].max(e[k].abs());
                }
            }
        }
        for j in 1..nf {
            m.max_follower_disagreement = m.max_follower_disagreement.max((r.p_df(j) - r.p_df(0)).abs().max());
        }
        for w in &r.wrench {
            m.max_grasp_force_n = m.max_grasp_force_n.max(w.rows(0, 2).norm());
            m.max_grasp_moment_nm = m.max_grasp_moment_nm.max(w[2].abs());
        }
        m.max_grasp_constraint_error = m.max_grasp_constraint_error.max(r.grasp_error);
        if r.cmd.iter().any(|c| c.status().mode == Mode::Fault) {
            m.fault_ticks += 1;
            m.first_fault_s.get_or_insert(r.t);
        }
        // The wrenches at this sample were measured at `state` under the last command, with the
        // object accelerating at `accel_read`: Σ W_i = L exactly (3.8).
        let load = sc.object_load(&state, &r.accel_read);
        let (w, w_int) = sc.object_wrenches(&state, &r.wrench);
        m.max_load_n = m.max_load_n.max(load.norm());
        share_den += load.norm_squared();
        for i in 0..K {
            m.internal_wrench_set_point_n = m.internal_wrench_set_point_n.max(w_int[i].norm());
            share_num[i] += (w[i] - w_int[i]).dot(&load);
            let err = (w[i] - load * shares[i] - w_int[i]).norm();
            m.max_internal_wrench_error_n[i] = m.max_internal_wrench_error_n[i].max(err);
            if tail {
                m.tail_max_internal_wrench_error_n[i] = m.tail_max_internal_wrench_error_n[i].max(err);
            }
        }
    }
    m.realised_load_shares = share_num.iter().map(|n| if share_den > 0.0 { n / share_den } else { f64::NAN }).collect();
    m.max_load_share_error = m.realised_load_shares.iter().zip(&shares).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    m.diverged_at_s = sim.diverged_at();
    Ok(m)
}

/// The claims of a B6 file, each judged on this run, with what was measured (a claim over what the
/// run did not reach is not evaluated, and says why).
pub fn judge_team(sc: &TeamArmScenario, m: &TeamArmMetrics) -> Vec<Judged> {
    use crate::output::claim::sig;
    let c = &sc.claims;
    let reach = Reach::of(m.diverged_at_s, m.steps, sc.steps());
    let list = |v: &[f64]| format!("[{}]", v.iter().map(|x| sig(*x, 2)).collect::<Vec<_>>().join(", "));
    let within = |v: &[f64], b: &SVector<f64, 3>| v.iter().zip(b.iter()).all(|(v, b)| v <= b);
    let mut out = Vec::new();
    if matches!(sc.followers[0].estimator, ArmEstimator::Ppc { .. }) {
        for (j, f) in m.followers.iter().enumerate() {
            out.push(reach.every(
                format!(
                    "follower {}: estimation error κ(p_o − p_df) inside ρ at every sample (κ = {})",
                    j + 1,
                    sig(m.kappa, 4)
                ),
                f.funnel_violations == 0,
                format!(
                    "{} violations in {} samples, max |ξ| = {}",
                    f.funnel_violations,
                    m.steps,
                    sig(f.max_abs_xi, 3)
                ),
            ));
        }
    }
    out.push(reach.every(
        format!("tracking |p_o − p_dl| within {:?} at every sample", c.max_tracking_error.as_slice()),
        within(&m.max_abs_e_track, &c.max_tracking_error),
        format!("max |p_o − p_dl| = {} (m, m, rad)", list(&m.max_abs_e_track)),
    ));
    let bound =
        m.tracking_bound.as_ref().map_or(String::new(), |b| format!("; (T.8) bound (1 − w_l)ρ_∞ = {}", list(b)));
    let quarter = Window::last_quarter(m.tail_samples, (sc.steps() - sc.steps() / 4) as f64 / sc.sim.control_rate_hz);
    out.push(reach.over(
        &quarter,
        format!("last quarter: tracking |p_o − p_dl| within {:?}", c.tail_tracking_error.as_slice()),
        within(&m.tail_max_abs_e_track, &c.tail_tracking_error),
        format!("max {}{bound}", list(&m.tail_max_abs_e_track)),
    ));
    if let Some(tol) = c.load_share_tolerance {
        // A least-squares fit over the whole run: judged only on a run that reached its end.
        out.push(reach.over(
            &Window::reached(),
            format!("realised load shares within ±{tol} of c = {}", list(&m.load_shares)),
            m.max_load_share_error <= tol,
            format!(
                "ĉ = {} (least squares over the run, |L| up to {} N)",
                list(&m.realised_load_shares),
                sig(m.max_load_n, 3)
            ),
        ));
    }
    let worst = m.max_internal_wrench_error_n.iter().copied().fold(0.0, f64::max);
    out.push(reach.every(
        format!("internal wrench at its set point within {} N at every sample", c.internal_wrench_tolerance_n),
        worst <= c.internal_wrench_tolerance_n,
        format!(
            "max |W_i − c_i L − W_int,i| = {} N per robot (set points up to {} N)",
            list(&m.max_internal_wrench_error_n),
            sig(m.internal_wrench_set_point_n, 3)
        ),
    ));
    out.push(reach.every(
        format!("grasp forces ≤ {} N, moments ≤ {} N·m", c.max_grasp_force_n, c.max_grasp_moment_nm),
        m.max_grasp_force_n <= c.max_grasp_force_n && m.max_grasp_moment_nm <= c.max_grasp_moment_nm,
        format!("max {} N, {} N·m", sig(m.max_grasp_force_n, 3), sig(m.max_grasp_moment_nm, 3)),
    ));
    out.push(reach.every(
        format!("grasp constraint drift ≤ {}", c.max_grasp_drift),
        m.max_grasp_constraint_error <= c.max_grasp_drift,
        format!("max {}", sig(m.max_grasp_constraint_error, 2)),
    ));
    out.push(reach.every(
        "no controller fault",
        m.fault_ticks == 0,
        match m.first_fault_s {
            Some(t) => format!("{} fault ticks, the first at t = {} s", m.fault_ticks, sig(t, 3)),
            None => "0 fault ticks".into(),
        },
    ));
    out.push(reach.to_end("the closed chain of three stays bounded to the end", format!("ran all {} ticks", m.steps)));
    out
}

/// The `trace.csv` header of a B6 run.
pub fn team_trace_columns() -> Vec<String> {
    let mut cols = vec!["t".to_string()];
    let mut group = |base: &str| {
        for s in suffixes::<3>() {
            cols.push(format!("{base}{s}"));
        }
    };
    for base in ["p_o", "v_o", "p_dl"] {
        group(base);
    }
    for j in 1..K {
        group(&format!("p_df{j}"));
    }
    group("e_track");
    for j in 1..K {
        group(&format!("e_est{j}"));
    }
    group("rho");
    group("F_l");
    for j in 1..K {
        group(&format!("F_f{j}"));
    }
    group("U_l");
    for j in 1..K {
        group(&format!("U_f{j}"));
    }
    cols.push("status_l".into());
    for j in 1..K {
        cols.push(format!("status_f{j}"));
    }
    cols
}

/// One B6 `trace.csv` row, in [`team_trace_columns`] order, into `out` (cleared first).
pub fn team_trace_cells(r: &TeamArmRecord, out: &mut Vec<Cell>) {
    let pdl = r.p_dl();
    let mut groups = vec![r.pose, r.twist, pdl];
    groups.extend((0..K - 1).map(|j| r.p_df(j)));
    groups.push(r.pose - pdl);
    groups.extend((0..K - 1).map(|j| pdl - r.p_df(j)));
    groups.push(r.rho.unwrap_or_else(|| SVector::repeat(f64::NAN)));
    groups.extend(r.wrench.iter().copied());
    groups.extend(r.cmd.iter().map(|c| c.task_force.map(|v| v as f64)));
    out.clear();
    out.push(Cell::F64(r.t));
    for g in groups {
        out.extend(g.iter().map(|v| Cell::F64(*v)));
    }
    out.extend(r.cmd.iter().map(|c| Cell::Word(c.status().word())));
}

/// Streams a B6 `trace.csv`.
pub struct TeamArmTrace<W: std::io::Write> {
    w: csv::Writer<W>,
    row: Vec<Cell>,
}

impl<W: std::io::Write> TeamArmTrace<W> {
    pub fn new(out: W) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        let cols = team_trace_columns();
        w.write_record(&cols)?;
        Ok(TeamArmTrace { w, row: Vec::with_capacity(cols.len()) })
    }

    pub fn write(&mut self, r: &TeamArmRecord) -> csv::Result<()> {
        team_trace_cells(r, &mut self.row);
        crate::output::columns::write_row(&mut self.w, &self.row)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}
