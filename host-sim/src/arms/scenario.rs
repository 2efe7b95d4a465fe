//! B2/B3 scenario files: the TOML tables, their validation, and the [`ArmScenario`] they give.

use super::*;

/// The `kind` of a planar (B2) scenario file.
pub const PLANAR_KIND: &str = "manipulator-planar";
/// The `kind` of a spatial (B3) scenario file.
pub const SPATIAL_KIND: &str = "manipulator-spatial";

/// A fixed-length vector from a TOML array, refusing a wrong length with a message that says
/// what the length must be.
pub(crate) fn vector<'de, D, T, const K: usize>(d: D) -> Result<SVector<T, K>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: nalgebra::Scalar + Deserialize<'de>,
{
    let v: Vec<T> = Vec::deserialize(d)?;
    if v.len() != K {
        let what = match K {
            3 => "one per planar task coordinate x, y, rz",
            6 => "one per coordinate x, y, z, rx, ry, rz (or one per joint of a 6-joint robot)",
            _ => "one per joint",
        };
        return Err(serde::de::Error::custom(format!("expected {K} values ({what}), got {}", v.len())));
    }
    Ok(SVector::from_iterator(v))
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct RobotToml {
    pub(crate) base: [f32; 12],
    pub(crate) gravity_mps2: [f32; 3],
    pub(crate) links: Vec<ArmLink>,
}

/// `[object]`: the object and both grasps.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectToml {
    /// The plant's object mass M_o (kg).
    pub mass_kg: f32,
    /// The object mass every controller is configured with (kg): M̂_o(0) of an adaptive leader and
    /// the followers' M̂_F; `mass_kg` when absent (the thesis: the mass is known, Remark 3.4).
    #[serde(default)]
    pub assumed_mass_kg: Option<f32>,
    pub inertia_kgm2: [f32; 3],
    pub leader_grasp_m: [f32; 3],
    pub leader_grasp_rpy_rad: [f32; 3],
    pub follower_grasp_m: [f32; 3],
    pub follower_grasp_rpy_rad: [f32; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialToml<const R: usize, const N: usize> {
    /// Planar (x, y, yaw); spatial (x, y, z, rotation vector).
    #[serde(deserialize_with = "vector")]
    object_pose: SVector<f64, R>,
    /// Starting guesses for the joints; the base joints are then solved to put each hand on its grasp.
    #[serde(deserialize_with = "vector")]
    leader_posture: SVector<f64, N>,
    #[serde(deserialize_with = "vector")]
    follower_posture: SVector<f64, N>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct ImpedanceToml {
    pub(crate) damping_per_s: f32,
    pub(crate) stiffness_per_s2: f32,
    pub(crate) target_inertia_ratio: f32,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct PathToml<const R: usize> {
    pub(crate) waypoints: Vec<WaypointToml<R>>,
    pub(crate) field: Option<FieldToml>,
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct WaypointToml<const R: usize> {
    pub(crate) t_s: f32,
    #[serde(deserialize_with = "vector")]
    pub(crate) pose: SVector<f32, R>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct FieldToml {
    pub(crate) goal_m: [f32; 2],
    /// (x, y, radius) per obstacle (m).
    pub(crate) obstacles: Vec<[f32; 3]>,
    pub(crate) k_attract: f32,
    pub(crate) k_repulse: f32,
    pub(crate) influence_m: f32,
    pub(crate) max_speed_mps: f32,
    pub(crate) max_accel_mps2: f32,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct LeaderToml<const R: usize, const N: usize> {
    load_share: f32,
    /// The leader's internal-wrench set point in object axes; the follower's is its negative.
    #[serde(deserialize_with = "vector")]
    internal_wrench: SVector<f32, R>,
    #[serde(deserialize_with = "vector")]
    posture_stiffness: SVector<f32, N>,
    null_damping: f32,
    path: PathToml<R>,
    /// `[leader.mass_adaptation]`: the leader adapts M̂_o (docs/adaptive-mass.md §5).
    #[serde(default)]
    mass_adaptation: Option<crate::one_d::input::MassAdaptationToml>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub(crate) enum EstimatorToml<const R: usize> {
    Ppc {
        #[serde(deserialize_with = "vector")]
        rho0: SVector<f32, R>,
        #[serde(deserialize_with = "vector")]
        rho_inf: SVector<f32, R>,
        decay_per_s: f32,
        #[serde(deserialize_with = "vector")]
        gain: SVector<f32, R>,
    },
    Baseline {
        kp_per_s2: f32,
        kv_per_s: f32,
    },
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FollowerToml<const R: usize, const N: usize> {
    load_share: f32,
    #[serde(deserialize_with = "vector")]
    posture_stiffness: SVector<f32, N>,
    null_damping: f32,
    estimator: EstimatorToml<R>,
}

impl<const R: usize> PathToml<R> {
    /// The leader's on-board path, or an error naming `key` (the table's place in the file).
    pub(crate) fn params(&self, origin: &str, key: &str) -> Result<ArmPath<R>, ScenarioError> {
        let field = match &self.field {
            None => None,
            Some(f) => Some(FieldParams {
                goal_m: f.goal_m,
                obstacles: heapless::Vec::from_slice(&f.obstacles)
                    .map_err(|_| invalid(origin, &format!("{key}.field.obstacles"), "holds at most 4".into()))?,
                k_attract: f.k_attract,
                k_repulse: f.k_repulse,
                influence_m: f.influence_m,
                max_speed_mps: f.max_speed_mps,
                max_accel_mps2: f.max_accel_mps2,
            }),
        };
        let points: Vec<Waypoint<R>> = self.waypoints.iter().map(|w| Waypoint { t_s: w.t_s, pose: w.pose }).collect();
        Ok(ArmPath {
            waypoints: heapless::Vec::from_slice(&points)
                .map_err(|_| invalid(origin, &format!("{key}.waypoints"), "holds at most 8".into()))?,
            field,
        })
    }
}

impl<const R: usize> EstimatorToml<R> {
    /// The follower's estimator parameters.
    pub(crate) fn params(&self) -> ArmEstimator<R> {
        match *self {
            EstimatorToml::Ppc { rho0, rho_inf, decay_per_s, gain } => {
                ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, gain }
            }
            EstimatorToml::Baseline { kp_per_s2, kv_per_s } => ArmEstimator::Baseline { kp_per_s2, kv_per_s },
        }
    }
}

/// `[claims]`: the bounds the scenario states, checked by the tests and reported by `tacit run`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ClaimsToml<const R: usize> {
    /// Over the whole run, per coordinate: |p_o − p_dl| (m, rad).
    #[serde(deserialize_with = "vector")]
    pub max_tracking_error: SVector<f64, R>,
    /// Every grasp force's magnitude (N).
    pub max_grasp_force_n: f64,
    /// Every grasp moment's magnitude (N·m).
    pub max_grasp_moment_nm: f64,
    /// The least clearance between the grasp segment and any obstacle (m); 0 without obstacles.
    pub min_obstacle_clearance_m: f64,
    /// Over the last quarter, per coordinate: |p_o − p_dl| (m, rad); for a run whose transient the
    /// whole-run bound cannot hold to (an adaptive leader that starts from a wrong mass).
    #[serde(default, deserialize_with = "optional_vector", skip_serializing_if = "Option::is_none")]
    pub tail_max_tracking_error: Option<SVector<f64, R>>,
}

/// [`vector`] for an optional key (absent: `None`; needs `#[serde(default)]`).
fn optional_vector<'de, D, T, const K: usize>(d: D) -> Result<Option<SVector<T, K>>, D::Error>
where
    D: serde::Deserializer<'de>,
    T: nalgebra::Scalar + Deserialize<'de>,
{
    vector(d).map(Some)
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ArmToml<const R: usize, const N: usize> {
    #[allow(dead_code)]
    kind: String,
    name: String,
    description: String,
    sim: SimSection,
    robot: RobotToml,
    object: ObjectToml,
    plant: PlantToml,
    initial: InitialToml<R, N>,
    impedance: ImpedanceToml,
    ranges: ArmRanges,
    leader: LeaderToml<R, N>,
    follower: FollowerToml<R, N>,
    claims: ClaimsToml<R>,
    faults: Option<crate::link::faults::Faults>,
}

/// A validated B2/B3 scenario: the plant and both robots' configurations.
#[derive(Clone, Debug)]
pub struct ArmScenario<const R: usize, const N: usize> {
    pub name: String,
    pub description: String,
    pub sim: SimSection,
    pub plant: ClosedChain<R, N>,
    pub initial: ChainState<N>,
    pub leader: ArmLeaderParams<R, N>,
    pub follower: ArmFollowerParams<R, N>,
    pub claims: ClaimsToml<R>,
    /// `[faults]` (none if absent).
    pub faults: Option<crate::link::faults::Faults>,
}

/// B2.
pub type PlanarScenario = ArmScenario<3, 6>;
/// B3.
pub type SpatialScenario = ArmScenario<6, 9>;

pub(crate) fn rpy(r: [f32; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(r[0] as f64, r[1] as f64, r[2] as f64).matrix()
}

pub(crate) fn chain_f64<const N: usize>(m: &RobotModel) -> Chain<f64, N> {
    let links: [Link<f64>; N] = std::array::from_fn(|k| {
        let l = &m.links[k];
        let v3 = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        Link::from_dh(
            l.joint,
            l.dh.map(|v| v as f64),
            l.mass_kg as f64,
            v3(l.com_m),
            Matrix3::from_diagonal(&v3(l.inertia_kgm2)),
        )
    });
    let g = m.gravity_mps2;
    Chain { base: base_transform(&m.base), links, gravity: Vector3::new(g[0] as f64, g[1] as f64, g[2] as f64) }
}

impl<const R: usize, const N: usize> ArmScenario<R, N> {
    /// The `kind` this shape's files declare.
    pub const KIND: &'static str = if R == 3 { PLANAR_KIND } else { SPATIAL_KIND };

    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        Self::parse(&crate::input::read_text(path)?, &path.display().to_string())
    }

    pub fn parse(text: &str, origin: &str) -> Result<Self, ScenarioError> {
        let raw: ArmToml<R, N> = parse_toml(text, origin)?;
        if raw.kind != Self::KIND {
            return Err(invalid(origin, "kind", format!("is `{}`; this loader reads `{}`", raw.kind, Self::KIND)));
        }
        raw.sim.validate(origin)?;
        if raw.robot.links.len() != N {
            return Err(invalid(
                origin,
                "robot.links",
                format!("has {} rows; a {} robot has {N} joints", raw.robot.links.len(), Self::KIND),
            ));
        }
        let links = heapless::Vec::from_slice(&raw.robot.links)
            .map_err(|_| invalid(origin, "robot.links", "has more than 9 rows".into()))?;
        let model = RobotModel { base: raw.robot.base, links, gravity_mps2: raw.robot.gravity_mps2 };
        let o = &raw.object;
        let assumed = o.assumed_mass_kg.unwrap_or(o.mass_kg);
        let object = |leader: bool| ObjectModel {
            mass_kg: assumed,
            inertia_kgm2: o.inertia_kgm2,
            grasp_m: if leader { o.leader_grasp_m } else { o.follower_grasp_m },
            grasp_rpy_rad: if leader { o.leader_grasp_rpy_rad } else { o.follower_grasp_rpy_rad },
            other_grasp_m: if leader { o.follower_grasp_m } else { o.leader_grasp_m },
        };
        let imp = |c: f32, w: SVector<f32, R>| ArmImpedance {
            damping_per_s: raw.impedance.damping_per_s,
            stiffness_per_s2: raw.impedance.stiffness_per_s2,
            load_share: c,
            internal_wrench: w,
            target_inertia_ratio: raw.impedance.target_inertia_ratio,
            team: None,
        };
        // The plant: the same make of robot, in f64, holding the object where each controller thinks.
        let chain = chain_f64::<N>(&model);
        let v3 = |a: [f32; 3]| Vector3::new(a[0] as f64, a[1] as f64, a[2] as f64);
        let g = v3(raw.robot.gravity_mps2);
        let plant = ClosedChain::<R, N> {
            robots: [
                Holder { chain, grasp: v3(o.leader_grasp_m), grasp_rot: rpy(o.leader_grasp_rpy_rad) },
                Holder { chain, grasp: v3(o.follower_grasp_m), grasp_rot: rpy(o.follower_grasp_rpy_rad) },
            ],
            object_mass_kg: o.mass_kg as f64,
            object_inertia_kgm2: v3(o.inertia_kgm2),
            gravity: g,
            baumgarte_per_s: raw.plant.baumgarte_per_s,
            compliance: raw.plant.compliance(origin)?,
            solver: Default::default(),
            integrator: raw.plant.integrator,
        };
        if !(plant.baumgarte_per_s.is_finite() && plant.baumgarte_per_s > 0.0) {
            return Err(invalid(origin, "plant.baumgarte_per_s", "must be > 0".into()));
        }
        // The initial object pose, and each robot's joints solved onto its grasp.
        let x0 = crate::arms::closed_chain::expand(&raw.initial.object_pose);
        let p0 = Vector3::new(x0[0], x0[1], x0[2]);
        let rot0 = *Rotation3::new(Vector3::new(x0[3], x0[4], x0[5])).matrix();
        let mut q = [SVector::<f64, N>::zeros(); 2];
        for (i, guess) in [raw.initial.leader_posture, raw.initial.follower_posture].iter().enumerate() {
            let target = plant.grasp_pose(i, &p0, &rot0);
            q[i] = place::<R, N>(&plant.robots[i].chain, &target, guess).ok_or_else(|| {
                invalid(
                    origin,
                    if i == 0 { "initial.leader_posture" } else { "initial.follower_posture" },
                    "cannot reach the grasp from this posture (the inverse kinematics did not converge)".into(),
                )
            })?;
        }
        let initial =
            ChainState { q, qd: [SVector::zeros(); 2], p: p0, rot: rot0, v: Vector3::zeros(), w: Vector3::zeros() };
        check_grasp_substeps(&plant, &initial, &raw.sim, origin)?;
        let posture =
            |i: usize, k: SVector<f32, N>, d: f32| Posture { rest: q[i].map(|v| v as f32), stiffness: k, damping: d };
        let arm = |i: usize, c: f32, w: SVector<f32, R>, k: SVector<f32, N>, d: f32| ArmParams {
            robot: model.clone(),
            object: object(i == 0),
            impedance: imp(c, w),
            posture: posture(i, k, d),
            ranges: raw.ranges,
        };
        let (lt, ft) = (&raw.leader, &raw.follower);
        let path = lt.path.params(origin, "leader.path")?;
        let estimator = ft.estimator.params();
        let sc = ArmScenario {
            name: raw.name,
            description: raw.description,
            sim: raw.sim,
            plant,
            initial,
            leader: ArmLeaderParams {
                arm: arm(0, lt.load_share, lt.internal_wrench, lt.posture_stiffness, lt.null_damping),
                path,
                mass_adaptation: lt.mass_adaptation.as_ref().map(|a| a.params(assumed)),
            },
            follower: ArmFollowerParams {
                arm: arm(1, ft.load_share, -lt.internal_wrench, ft.posture_stiffness, ft.null_damping),
                estimator,
            },
            claims: raw.claims,
            faults: raw.faults,
        };
        if let Some(f) = &sc.faults {
            f.validate::<ArmSensors<R, N>, ArmSensors<R, N>>(origin, sc.sim.control_rate_hz)?;
            f.validate_times(origin, sc.sim.duration_s)?;
        }
        sc.validate(origin)?;
        Ok(sc)
    }

    fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let rate = self.sim.control_rate_hz as f32;
        let mut l = TransportLeader::<R, N>::new();
        l.configure(&Configure { control_rate_hz: rate, hold_ticks: self.sim.hold_ticks, params: self.leader.clone() })
            .map_err(|e| invalid(origin, &leader_key(e.param), crate::input::refusal_reason(&e)))?;
        let mut f = TransportFollower::<R, N>::new();
        f.configure(&Configure {
            control_rate_hz: rate,
            hold_ticks: self.sim.hold_ticks,
            params: self.follower.clone(),
        })
        .map_err(|e| invalid(origin, &format!("follower.{}", e.param), crate::input::refusal_reason(&e)))?;
        let (cl, cf) = (self.leader.arm.impedance.load_share, self.follower.arm.impedance.load_share);
        if ((cl + cf) - 1.0).abs() > 1e-6 {
            return Err(invalid(
                origin,
                "follower.load_share",
                format!("c_l + c_f must be 1 (3.13); they are {cl} + {cf}"),
            ));
        }
        check_start(
            &self.plant,
            &self.initial,
            &self.leader,
            &["initial.leader_posture".to_string(), "initial.follower_posture".to_string()],
            origin,
        )
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
    }

    /// The same scenario with both robots configured with object mass `m_hat` (kg): the adaptive
    /// leader's M̂_o(0) and the follower's M̂_F, as `object.assumed_mass_kg` sets them.
    pub fn with_assumed_mass(mut self, m_hat: f32) -> Self {
        self.leader.arm.object.mass_kg = m_hat;
        self.follower.arm.object.mass_kg = m_hat;
        if let Some(a) = self.leader.mass_adaptation.as_mut() {
            a.followers_mass_kg = m_hat;
        }
        self
    }

    /// The leader's obstacles as (x, y, radius), empty without a potential field.
    pub fn obstacles(&self) -> Vec<[f64; 3]> {
        let field = self.leader.path.field.as_ref();
        field.map(|f| f.obstacles.iter().map(|o| o.map(|v| v as f64)).collect()).unwrap_or_default()
    }

    /// κ: the follower's error is e = κ(p_o − p_df).
    pub fn kappa(&self) -> f64 {
        let i = &self.follower.arm.impedance;
        let r = 1.0 / i.target_inertia_ratio as f64;
        (2.0 + r) / (1.0 + r * (1.0 - i.load_share as f64))
    }

    /// ρ_j(t) of the PPC estimator, or `None` for the baseline.
    pub fn rho(&self, t: f64) -> Option<SVector<f64, R>> {
        match self.follower.estimator {
            ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, .. } => Some(SVector::from_fn(|k, _| {
                (rho0[k] as f64 - rho_inf[k] as f64) * (-(decay_per_s as f64) * t).exp() + rho_inf[k] as f64
            })),
            ArmEstimator::Baseline { .. } => None,
        }
    }
}

/// Where a refusal of the leader's parameter `param` points in a B2/B3 file: the adaptation's keys
/// under `leader.mass_adaptation`, its starting mass at `object.assumed_mass_kg`, the rest under `leader`.
fn leader_key(param: &str) -> String {
    match param {
        "gain" | "min_kg" | "max_kg" => format!("leader.mass_adaptation.{param}"),
        "object_mass_kg" | "followers_mass_kg" => "object.assumed_mass_kg".into(),
        _ => format!("leader.{param}"),
    }
}

/// Each robot's initial posture (keyed by `keys`, leader first) inside the joint range it
/// senses, and the leader's path starting at the object's initial pose.
pub(crate) fn check_start<const R: usize, const N: usize, const K: usize>(
    plant: &ClosedChain<R, N, K>,
    initial: &ChainState<N, K>,
    leader: &ArmLeaderParams<R, N>,
    keys: &[String],
    origin: &str,
) -> Result<(), ScenarioError> {
    let range = leader.arm.ranges.joint_position as f64;
    for (q, key) in initial.q.iter().zip(keys) {
        if q.abs().max() > range {
            return Err(invalid(
                origin,
                key,
                format!("puts a joint at {:.3} on its grasp, outside ranges.joint_position = {range}", q.abs().max()),
            ));
        }
    }
    let first = leader.path.waypoints.first().map(|w| w.pose.map(|v| v as f64));
    let pose0 = plant.object_pose(initial);
    if first.is_none_or(|p| (p - pose0).abs().max() > 1e-3) {
        return Err(invalid(
            origin,
            "leader.path.waypoints",
            format!("must start at the object's initial pose {:?}", pose0.as_slice()),
        ));
    }
    Ok(())
}
