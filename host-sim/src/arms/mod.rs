//! Scenarios B2 (planar) and B3 (spatial): two mobile manipulators carrying one rigid object on the
//! closed-chain plant of [`crate::arms::closed_chain`].
//!
//! Each robot's sensor frame is built from that robot's own joints and its own wrist only
//! ([`ArmSim::sample`]); the object pose and velocity it needs it computes from its kinematics.
//! The wrists report the grasp wrench as a real sensor would: at the sample instant, under the
//! command held over the last period.

pub mod closed_chain;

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

/// The `kind` of a planar (B2) scenario file.
pub const PLANAR_KIND: &str = "manipulator-planar";
/// The `kind` of a spatial (B3) scenario file.
pub const SPATIAL_KIND: &str = "manipulator-spatial";

/// A fixed-length vector from a TOML array, refusing a wrong length with a message that says
/// what the length must be.
fn vector<'de, D, T, const K: usize>(d: D) -> Result<SVector<T, K>, D::Error>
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
struct RobotToml {
    base: [f32; 12],
    gravity_mps2: [f32; 3],
    links: Vec<ArmLink>,
}

/// `[object]`: the object and both grasps.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectToml {
    pub mass_kg: f32,
    pub inertia_kgm2: [f32; 3],
    pub leader_grasp_m: [f32; 3],
    pub leader_grasp_rpy_rad: [f32; 3],
    pub follower_grasp_m: [f32; 3],
    pub follower_grasp_rpy_rad: [f32; 3],
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlantToml {
    baumgarte_per_s: f64,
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
struct ImpedanceToml {
    damping_per_s: f32,
    stiffness_per_s2: f32,
    target_inertia_ratio: f32,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct PathToml<const R: usize> {
    waypoints: Vec<WaypointToml<R>>,
    field: Option<FieldToml>,
}

#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WaypointToml<const R: usize> {
    t_s: f32,
    #[serde(deserialize_with = "vector")]
    pose: SVector<f32, R>,
}

#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FieldToml {
    goal_m: [f32; 2],
    /// (x, y, radius) per obstacle (m).
    obstacles: Vec<[f32; 3]>,
    k_attract: f32,
    k_repulse: f32,
    influence_m: f32,
    max_speed_mps: f32,
    max_accel_mps2: f32,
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
}

#[derive(Clone, Debug, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum EstimatorToml<const R: usize> {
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

fn rpy(r: [f32; 3]) -> Matrix3<f64> {
    *Rotation3::from_euler_angles(r[0] as f64, r[1] as f64, r[2] as f64).matrix()
}

fn chain_f64<const N: usize>(m: &RobotModel) -> Chain<f64, N> {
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
        let object = |leader: bool| ObjectModel {
            mass_kg: o.mass_kg,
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
        let field = match &lt.path.field {
            None => None,
            Some(f) => Some(FieldParams {
                goal_m: f.goal_m,
                obstacles: heapless::Vec::from_slice(&f.obstacles)
                    .map_err(|_| invalid(origin, "leader.path.field.obstacles", "holds at most 4".into()))?,
                k_attract: f.k_attract,
                k_repulse: f.k_repulse,
                influence_m: f.influence_m,
                max_speed_mps: f.max_speed_mps,
                max_accel_mps2: f.max_accel_mps2,
            }),
        };
        let points: Vec<Waypoint<R>> =
            lt.path.waypoints.iter().map(|w| Waypoint { t_s: w.t_s, pose: w.pose }).collect();
        let path = ArmPath {
            waypoints: heapless::Vec::from_slice(&points)
                .map_err(|_| invalid(origin, "leader.path.waypoints", "holds at most 8".into()))?,
            field,
        };
        let estimator = match ft.estimator {
            EstimatorToml::Ppc { rho0, rho_inf, decay_per_s, gain } => {
                ArmEstimator::Ppc { rho0, rho_inf, decay_per_s, gain }
            }
            EstimatorToml::Baseline { kp_per_s2, kv_per_s } => ArmEstimator::Baseline { kp_per_s2, kv_per_s },
        };
        let sc = ArmScenario {
            name: raw.name,
            description: raw.description,
            sim: raw.sim,
            plant,
            initial,
            leader: ArmLeaderParams {
                arm: arm(0, lt.load_share, lt.internal_wrench, lt.posture_stiffness, lt.null_damping),
                path,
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
            .map_err(|e| invalid(origin, &format!("leader.{}", e.param), e.to_string()))?;
        let mut f = TransportFollower::<R, N>::new();
        f.configure(&Configure {
            control_rate_hz: rate,
            hold_ticks: self.sim.hold_ticks,
            params: self.follower.clone(),
        })
        .map_err(|e| invalid(origin, &format!("follower.{}", e.param), e.to_string()))?;
        let (cl, cf) = (self.leader.arm.impedance.load_share, self.follower.arm.impedance.load_share);
        if ((cl + cf) - 1.0).abs() > 1e-6 {
            return Err(invalid(
                origin,
                "follower.load_share",
                format!("c_l + c_f must be 1 (3.13); they are {cl} + {cf}"),
            ));
        }
        let range = self.leader.arm.ranges.joint_position as f64;
        for (i, key) in ["initial.leader_posture", "initial.follower_posture"].iter().enumerate() {
            if self.initial.q[i].abs().max() > range {
                return Err(invalid(
                    origin,
                    key,
                    format!(
                        "puts a joint at {:.3} on its grasp, outside ranges.joint_position = {range}",
                        self.initial.q[i].abs().max()
                    ),
                ));
            }
        }
        let first = self.leader.path.waypoints.first().map(|w| w.pose.map(|v| v as f64));
        let pose0 = self.plant.object_pose(&self.initial);
        if first.is_none_or(|p| (p - pose0).abs().max() > 1e-3) {
            return Err(invalid(
                origin,
                "leader.path.waypoints",
                format!("must start at the object's initial pose {:?}", pose0.as_slice()),
            ));
        }
        Ok(())
    }

    pub fn steps(&self) -> u64 {
        (self.sim.duration_s * self.sim.control_rate_hz).round() as u64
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

/// The `kind` a scenario file declares, if it is readable (within the size cap) and parses as TOML.
pub fn file_kind(path: &Path) -> Option<String> {
    let t = crate::input::read_text(path).ok()?.parse::<toml::Table>().ok()?;
    t.get("kind").and_then(|k| k.as_str().map(str::to_string))
}

/// One tick of a B2/B3 run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ArmRecord<const R: usize, const N: usize> {
    pub tick: u64,
    pub t: f64,
    /// Object pose and twist (task rows) at the sample.
    pub pose: SVector<f64, R>,
    pub twist: SVector<f64, R>,
    /// The object's acceleration at the start of the period, under the new command.
    pub accel: SVector<f64, R>,
    /// Grasp wrenches at the sample (under the previous command), as the wrists measured them.
    pub wrench: [SVector<f64, R>; 2],
    /// Where the grasp segment is, in world x-y (for clearance).
    pub grasp_xy: [[f64; 2]; 2],
    /// The largest grasp constraint error at the sample.
    pub grasp_error: f64,
    pub cmd_l: ArmCommand<R, N>,
    pub cmd_f: ArmCommand<R, N>,
    pub rho: Option<SVector<f64, R>>,
}

impl<const R: usize, const N: usize> ArmRecord<R, N> {
    pub fn p_dl(&self) -> SVector<f64, R> {
        self.cmd_l.desired.map(|v| v as f64)
    }
    pub fn p_df(&self) -> SVector<f64, R> {
        self.cmd_f.desired.map(|v| v as f64)
    }
}

type LeaderLink<const R: usize, const N: usize> = Box<dyn RobotLink<TransportLeader<R, N>>>;
type FollowerLink<const R: usize, const N: usize> = Box<dyn RobotLink<TransportFollower<R, N>>>;

/// The closed-chain plant, the clock and the two links.
pub struct ArmSim<const R: usize, const N: usize> {
    sc: ArmScenario<R, N>,
    leader: LeaderLink<R, N>,
    follower: FollowerLink<R, N>,
    state: ChainState<N>,
    wrench: [SVector<f64, R>; 2],
    tick: u64,
    record: Option<ArmRecord<R, N>>,
    diverged_at: Option<f64>,
    /// What the `[faults]` did, leader then follower.
    fault_counts: [crate::link::faults::Counts; 2],
}

/// The firmware image names for a shape.
pub fn image_names<const R: usize>() -> (&'static str, &'static str) {
    if R == 3 {
        ("arm-leader", "arm-follower")
    } else {
        ("arm6-leader", "arm6-follower")
    }
}

impl<const R: usize, const N: usize> ArmSim<R, N> {
    pub fn new(sc: &ArmScenario<R, N>, link: LinkKind) -> Result<Self, LinkError> {
        Self::with_kind(sc, link, &crate::link::qemu::QemuOptions::default())
    }

    /// Against the arm firmware images in QEMU.
    pub fn new_qemu(sc: &ArmScenario<R, N>, opts: &crate::link::qemu::QemuOptions) -> Result<Self, LinkError> {
        Self::with_kind(sc, LinkKind::Qemu, opts)
    }

    fn with_kind(
        sc: &ArmScenario<R, N>,
        link: LinkKind,
        opts: &crate::link::qemu::QemuOptions,
    ) -> Result<Self, LinkError> {
        let (li, fi) = image_names::<R>();
        if link == LinkKind::Qemu {
            if R != 3 {
                return Err(LinkError::Unsupported {
                    robot: "leader",
                    detail: "B3 (spatial, 9 joints) has no firmware image: the arm images (arm-leader, \
                             arm-follower) run B2's planar arm only. Run B3 with --link inproc or --link bytes"
                        .into(),
                });
            }
            crate::link::qemu::image_path(opts, li)?;
            crate::link::qemu::image_path(opts, fi)?;
        }
        let counts = [crate::link::faults::Counts::default(), crate::link::faults::Counts::default()];
        let (f, rate) = (sc.faults.as_ref(), sc.sim.control_rate_hz);
        let l = crate::link::faults::make_link(link, TransportLeader::new(), "leader", li, f, rate, opts, &counts[0])?;
        let fl =
            crate::link::faults::make_link(link, TransportFollower::new(), "follower", fi, f, rate, opts, &counts[1])?;
        let mut sim = Self::with_links(sc, l, fl)?;
        sim.fault_counts = counts;
        Ok(sim)
    }

    /// What the faults did so far, leader then follower.
    pub fn fault_counts(&self) -> [crate::link::faults::FaultCounts; 2] {
        [*self.fault_counts[0].borrow(), *self.fault_counts[1].borrow()]
    }

    pub fn with_links(
        sc: &ArmScenario<R, N>,
        mut leader: LeaderLink<R, N>,
        mut follower: FollowerLink<R, N>,
    ) -> Result<Self, LinkError> {
        let rate = sc.sim.control_rate_hz as f32;
        leader.configure(&Configure {
            control_rate_hz: rate,
            hold_ticks: sc.sim.hold_ticks,
            params: sc.leader.clone(),
        })?;
        follower.configure(&Configure {
            control_rate_hz: rate,
            hold_ticks: sc.sim.hold_ticks,
            params: sc.follower.clone(),
        })?;
        // The run starts with the object held at rest: before t = 0 each robot held its share of the
        // object's weight and its internal wrench (3.12) against gravity, τ_i = G_i − J_iᵀ F_d,i,
        // and that is what the wrists read at the first sample.
        let wrench =
            sc.plant.solve(&sc.initial, &holding_torques(sc)).map(|s| s.wrench).unwrap_or([SVector::zeros(); 2]);
        Ok(ArmSim {
            sc: sc.clone(),
            leader,
            follower,
            state: sc.initial,
            wrench,
            tick: 0,
            record: None,
            diverged_at: None,
            fault_counts: Default::default(),
        })
    }

    pub fn steps(&self) -> u64 {
        self.sc.steps()
    }

    pub fn state(&self) -> &ChainState<N> {
        &self.state
    }

    /// Robot `i`'s sensor frame: its own joints and its own wrist, nothing else.
    pub fn sample(state: &ChainState<N>, wrench: &[SVector<f64, R>; 2], i: usize) -> ArmSensors<R, N> {
        ArmSensors {
            q: state.q[i].map(|v| v as f32),
            qd: state.qd[i].map(|v| v as f32),
            wrench: wrench[i].map(|v| v as f32),
        }
    }

    /// When the closed chain blew up (its constrained dynamics had no finite solution), if it did.
    pub fn diverged_at(&self) -> Option<f64> {
        self.diverged_at
    }

    /// One tick; `None` at the end, or after the plant diverged (see [`Self::diverged_at`]).
    pub fn step(&mut self) -> Result<Option<&ArmRecord<R, N>>, LinkError> {
        if self.tick >= self.steps() || self.diverged_at.is_some() {
            return Ok(None);
        }
        let t = self.tick as f64 / self.sc.sim.control_rate_hz;
        self.leader.send(&Self::sample(&self.state, &self.wrench, 0))?;
        self.follower.send(&Self::sample(&self.state, &self.wrench, 1))?;
        let cl = self.leader.receive()?;
        let cf = self.follower.receive()?;
        let tau = [cl.torque.map(|v| v as f64), cf.torque.map(|v| v as f64)];
        let plant = &self.sc.plant;
        let start = plant.solve(&self.state, &tau);
        let accel = start.map(|s| s.xdd).unwrap_or_else(|| SVector::repeat(f64::NAN));
        let lever = |i: usize| self.state.p + plant.lever(i, &self.state);
        let (g0, g1) = (lever(0), lever(1));
        let rec = ArmRecord {
            tick: self.tick,
            t,
            pose: plant.object_pose(&self.state),
            twist: plant.object_twist(&self.state),
            accel,
            wrench: self.wrench,
            grasp_xy: [[g0.x, g0.y], [g1.x, g1.y]],
            grasp_error: plant
                .grasp_error(&self.state, 0)
                .abs()
                .max()
                .max(plant.grasp_error(&self.state, 1).abs().max()),
            cmd_l: cl,
            cmd_f: cf,
            rho: self.sc.rho(t),
        };
        let h = 1.0 / self.sc.sim.control_rate_hz / self.sc.sim.substeps as f64;
        // The first substep reuses the solution at the sample, already solved for `accel`.
        let mut next = start.and_then(|d| plant.step_from(&self.state, &tau, h, &d));
        for _ in 1..self.sc.sim.substeps {
            next = next.and_then(|s| plant.step(&s, &tau, h));
        }
        // What the wrists will read at the next sample: the wrench under the command just held.
        match next.and_then(|s| plant.solve(&s, &tau).map(|d| (s, d.wrench))) {
            Some((s, w)) if s.q.iter().all(|q| q.iter().all(|v| v.abs() < 1e6)) => {
                self.state = s;
                self.wrench = w;
            }
            _ => self.diverged_at = Some(t),
        }
        self.tick += 1;
        Ok(Some(self.record.insert(rec)))
    }
}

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
    let mut sim = match link {
        LinkKind::Qemu => ArmSim::new_qemu(sc, qemu)?,
        other => ArmSim::new(sc, other)?,
    };
    let steps = sim.steps();
    let tail_from = steps - steps / 4;
    let kappa = sc.kappa();
    let obstacles = sc.obstacles();
    let mut m = ArmMetrics {
        kappa,
        max_abs_e_track: vec![0.0; R],
        tail_max_abs_e_track: vec![0.0; R],
        tail_max_abs_e_est: vec![0.0; R],
        ..Default::default()
    };
    // The previous sample's state and acceleration: a wrench at a sample was measured under them.
    let mut prev: Option<(ChainState<N>, SVector<f64, R>)> = None;
    loop {
        let state = *sim.state();
        let Some(r) = sim.step()? else { break };
        m.steps += 1;
        sink(r)?;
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

/// A claim judged on one run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    Holds,
    Fails,
    /// The claim is over samples the run never reached (it stopped early), and what it did reach
    /// does not break it: neither held nor failed.
    #[serde(rename = "not evaluated")]
    NotEvaluated,
}

impl Verdict {
    /// A claim over every sample of the run: broken by any sample that breaks it, kept only if the
    /// run reached its end.
    pub fn every_sample(kept_so_far: bool, reached_end: bool) -> Verdict {
        match (kept_so_far, reached_end) {
            (false, _) => Verdict::Fails,
            (true, true) => Verdict::Holds,
            (true, false) => Verdict::NotEvaluated,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "FAILS",
            Verdict::NotEvaluated => "not evaluated",
        }
    }
}

/// The claims of the scenario's `[claims]` table, each judged on this run. Every claim is over the
/// whole run, so a run that stopped early (diverged) holds none of them: each is failed by what the
/// run reached, or not evaluated.
pub fn judge<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, m: &ArmMetrics) -> Vec<(String, Verdict)> {
    let c = &sc.claims;
    let end = m.diverged_at_s.is_none() && m.steps == sc.steps();
    let every = |kept: bool| Verdict::every_sample(kept, end);
    let mut out = vec![
        (
            format!("tracking |p_o − p_dl| within {:?} at every sample", c.max_tracking_error.as_slice()),
            every(m.max_abs_e_track.iter().zip(c.max_tracking_error.iter()).all(|(v, b)| v <= b)),
        ),
        (format!("grasp forces ≤ {} N", c.max_grasp_force_n), every(m.max_grasp_force_n <= c.max_grasp_force_n)),
        (
            format!("grasp moments ≤ {} N·m", c.max_grasp_moment_nm),
            every(m.max_grasp_moment_nm <= c.max_grasp_moment_nm),
        ),
        ("no controller fault".into(), every(m.fault_ticks == 0)),
        ("the closed chain stays bounded to the end".into(), if end { Verdict::Holds } else { Verdict::Fails }),
    ];
    if let Some(cl) = m.min_obstacle_clearance_m {
        out.push((
            format!("obstacle clearance ≥ {} m", c.min_obstacle_clearance_m),
            every(cl >= c.min_obstacle_clearance_m),
        ));
    }
    if matches!(sc.follower.estimator, ArmEstimator::Ppc { .. }) {
        out.push(("estimation error inside ρ at every sample".into(), every(m.funnel_violations == 0)));
    }
    out
}

/// The claims of [`judge`], each with whether this run kept it (a claim not evaluated is not kept).
pub fn claims<const R: usize, const N: usize>(sc: &ArmScenario<R, N>, m: &ArmMetrics) -> Vec<(String, bool)> {
    judge(sc, m).into_iter().map(|(c, v)| (c, v == Verdict::Holds)).collect()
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
    cols.push("status_l".into());
    cols.push("status_f".into());
    cols
}

/// Streams a B2/B3 `trace.csv`.
pub struct ArmTrace<W: std::io::Write> {
    w: csv::Writer<W>,
}

impl<W: std::io::Write> ArmTrace<W> {
    pub fn new<const R: usize>(out: W) -> csv::Result<Self> {
        let mut w = csv::WriterBuilder::new().buffer_capacity(1 << 16).from_writer(out);
        w.write_record(trace_columns::<R>())?;
        Ok(ArmTrace { w })
    }

    pub fn write<const R: usize, const N: usize>(&mut self, r: &ArmRecord<R, N>) -> csv::Result<()> {
        let mut b = ryu::Buffer::new();
        self.w.write_field(b.format(r.t))?;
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
        for g in groups {
            for v in g.iter() {
                self.w.write_field(b.format(*v))?;
            }
        }
        let mut i = itoa::Buffer::new();
        self.w.write_field(i.format(r.cmd_l.status().word()))?;
        self.w.write_field(i.format(r.cmd_f.status().word()))?;
        self.w.write_record(None::<&[u8]>)
    }

    pub fn finish(mut self) -> std::io::Result<()> {
        self.w.flush()
    }
}
