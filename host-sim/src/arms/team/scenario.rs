//! B6's scenario: the file's tables, the loader that validates them and builds the three-robot
//! closed chain and the controllers' parameters, and the model numbers the run and claims read.

use super::*;
use crate::arms::scenario::{chain_f64, rpy, vector, EstimatorToml, ImpedanceToml, PathToml, RobotToml};
use crate::arms::PlantToml;
use tacit_controllers::manip::arms::{team_kappa, ArmTeam};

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
            compliance: raw.plant.compliance(origin)?,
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
        check_grasp_substeps(&plant, &initial, &raw.sim, origin)?;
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
        crate::arms::scenario::check_start(&self.plant, &self.initial, &self.leader, &posture_keys, origin)
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// Every robot's load share c_i, leader first.
    pub fn shares(&self) -> [f64; K] {
        std::array::from_fn(|i| self.arm(i).impedance.load_share as f64)
    }

    pub(super) fn arm(&self, i: usize) -> &ArmParams<3, 6> {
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
