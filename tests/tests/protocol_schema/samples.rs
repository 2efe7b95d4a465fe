//! One image's sample messages each: configurations covering every parameter variant, sensor
//! frames, a refused configuration and a NaN reading, for the schema texts and the vectors.

use super::*;
use tacit_tests::manip_path as manip;

pub(super) fn mobile_follower() -> Subject<Follower> {
    let sc = tacit_tests::load("a1-follower-manoeuvres-1khz");
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower };
    let mut bad = cfg;
    bad.params.k_f_mps = 0.0;
    let sensors = (0..5)
        .map(|i| FollowerSensors { force_n: 40.0 - i as f32, torque_nm: 8.0 - 0.5 * i as f32, ..Default::default() })
        .collect::<Vec<_>>();
    let nan = FollowerSensors { force_n: f32::NAN, ..sensors[0] };
    Subject { ctrl: Follower::new, cfgs: vec![cfg], bad, sensors, nan, extra: vec![] }
}

pub(super) fn mobile_leader() -> Subject<Leader> {
    let cfg = |n: &str| Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: tacit_tests::load(n).leader };
    let cfgs = [
        "a5-closed-loop-backward-pos-1khz",
        "a1-follower-manoeuvres",
        "a2-open-loop-forward",
        "a8-closed-loop-tracking",
    ]
    .map(cfg)
    .to_vec();
    let mut bad = cfgs[0];
    if let LeaderParams::ClosedLoop(p) = &mut bad.params {
        p.k_per_s = 0.0;
    }
    let sensors = (0..5)
        .map(|i| LeaderSensors { x_m: 4.0 - 0.01 * i as f32, y_m: 1.0, theta_rad: 0.3, phi_l_rad: 0.001 * i as f32 })
        .collect::<Vec<_>>();
    let nan = LeaderSensors { theta_rad: f32::INFINITY, ..sensors[0] };
    Subject { ctrl: Leader::new, cfgs, bad, sensors, nan, extra: vec![] }
}

fn coordinate_sensors() -> (Vec<one_d::ManipSensors>, one_d::ManipSensors) {
    let s = (0..5)
        .map(|i| one_d::ManipSensors { position_m: 0.01 * i as f32, velocity_mps: 0.1, force_n: 2.0 + i as f32 })
        .collect::<Vec<_>>();
    let nan = one_d::ManipSensors { force_n: f32::NAN, ..s[0] };
    (s, nan)
}

pub(super) fn coordinate_leader() -> Subject<ManipLeader> {
    let load = |n: &str| tacit_sim::one_d::pair::ManipScenario::load(&manip(n)).unwrap_or_else(|e| panic!("{e}"));
    let b1 = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: load("b1-sinusoid-1d").leader };
    let b5 = tacit_sim::one_d::team::TeamScenario::load(&manip("b5-unknown-mass-1d")).unwrap_or_else(|e| panic!("{e}"));
    let adaptive = Configure { params: b5.leader, ..b1 };
    let mut bad = b1;
    bad.params.impedance.damping_per_s = -1.0;
    let (sensors, nan) = coordinate_sensors();
    Subject { ctrl: ManipLeader::new, cfgs: vec![adaptive, b1], bad, sensors, nan, extra: vec![] }
}

pub(super) fn coordinate_follower() -> Subject<ManipFollower> {
    let load = |n: &str| tacit_sim::one_d::pair::ManipScenario::load(&manip(n)).unwrap_or_else(|e| panic!("{e}"));
    let ppc = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: load("b1-sinusoid-1d").follower };
    let baseline = Configure { params: load("b1-sinusoid-1d-baseline").follower, ..ppc };
    // Every discrete form of the estimator, each a layout of its own (B1 ships the default, Taylor2).
    let forms =
        [Integration::Euler, Integration::EulerPrevious, Integration::EulerCompensated, Integration::Exponential];
    let mut cfgs = vec![ppc, baseline];
    for form in forms {
        let mut c = ppc;
        if let Estimator::Ppc { integration, .. } = &mut c.params.estimator {
            *integration = form;
        }
        cfgs.push(c);
    }
    let mut bad = ppc;
    bad.params.impedance.damping_per_s = -1.0;
    let (sensors, nan) = coordinate_sensors();
    Subject { ctrl: ManipFollower::new, cfgs, bad, sensors, nan, extra: vec![] }
}

fn arm_sensors<const R: usize, const N: usize>() -> (Vec<arms::ArmSensors<R, N>>, arms::ArmSensors<R, N>) {
    let s = (0..5)
        .map(|i| arms::ArmSensors::<R, N> {
            q: nalgebra::SVector::from_fn(|k, _| 0.1 * k as f32 + 0.001 * i as f32),
            qd: nalgebra::SVector::zeros(),
            wrench: nalgebra::SVector::from_fn(|k, _| k as f32 - 1.0),
        })
        .collect::<Vec<_>>();
    let mut nan = s[0];
    nan.wrench[0] = f32::NAN;
    (s, nan)
}

/// The arm images' lists hold one shape per element; their variants and capacities are listed here.
fn arm_extra() -> Vec<String> {
    use tacit_controllers::manip::chain::{Joint, MAX_JOINTS};
    use tacit_controllers::manip::trajectory::{MAX_OBSTACLES, MAX_WAYPOINTS};
    vec![
        format!("Joint = {}", [Joint::Revolute, Joint::Prismatic].map(|j| shape(&j)).join(" | ")),
        format!(
            "capacity: RobotModel.links <= {MAX_JOINTS}, ArmPath.waypoints <= {MAX_WAYPOINTS}, \
             FieldParams.obstacles <= {MAX_OBSTACLES}"
        ),
    ]
}

type ArmSc<const R: usize, const N: usize> = tacit_sim::arms::ArmScenario<R, N>;

pub(super) fn arm_leader<const R: usize, const N: usize>(
    file: &str,
    ctrl: fn() -> arms::TransportLeader<R, N>,
) -> Subject<arms::TransportLeader<R, N>> {
    let sc = ArmSc::<R, N>::load(&manip(file)).unwrap_or_else(|e| panic!("{e}"));
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.leader.clone() };
    let mut bad = cfg.clone();
    bad.params.arm.ranges.wrench = -1.0;
    // A potential field for the schema, when the shipped file has none (B2).
    let mut with_field = cfg.clone();
    with_field.params.path.field.get_or_insert(arms::FieldParams {
        goal_m: [1.0, 0.5],
        obstacles: heapless::Vec::from_slice(&[[0.5, 0.2, 0.1]]).unwrap(),
        k_attract: 1.0,
        k_repulse: 0.1,
        influence_m: 0.3,
        max_speed_mps: 0.2,
        max_accel_mps2: 0.5,
    });
    // One of a team (B6's n and c_l), for the schema's `team` field.
    with_field.params.arm.impedance.team = Some(arms::ArmTeam { robots: 3, leader_load_share: 0.4 });
    // The adaptive object mass (docs/adaptive-mass.md §5), for the schema's `mass_adaptation` field.
    let m = with_field.params.arm.object.mass_kg;
    with_field.params.mass_adaptation =
        Some(arms::MassAdaptation { gain: 0.05, min_kg: 0.5 * m, max_kg: 2.0 * m, followers_mass_kg: m });
    let (sensors, nan) = arm_sensors::<R, N>();
    Subject { ctrl, cfgs: vec![cfg, with_field], bad, sensors, nan, extra: arm_extra() }
}

pub(super) fn arm_follower<const R: usize, const N: usize>(
    file: &str,
    ctrl: fn() -> arms::TransportFollower<R, N>,
) -> Subject<arms::TransportFollower<R, N>> {
    let sc = ArmSc::<R, N>::load(&manip(file)).unwrap_or_else(|e| panic!("{e}"));
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: sc.follower.clone() };
    // One of a team, for the schema's `team` field: the PPC estimator's line and the baseline's (a
    // sample with `team` absent shows no layout for it, and is left out of the schema).
    let team = Some(arms::ArmTeam { robots: 3, leader_load_share: 0.4 });
    let mut ppc_team = cfg.clone();
    ppc_team.params.arm.impedance.team = team;
    let mut baseline = cfg.clone();
    baseline.params.estimator = ArmEstimator::Baseline { kp_per_s2: 1.0, kv_per_s: 2.0 };
    baseline.params.arm.impedance.team = team;
    let mut bad = cfg.clone();
    bad.params.arm.ranges.wrench = -1.0;
    let (sensors, nan) = arm_sensors::<R, N>();
    Subject { ctrl, cfgs: vec![cfg, ppc_team, baseline], bad, sensors, nan, extra: arm_extra() }
}
