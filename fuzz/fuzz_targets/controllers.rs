//! Arbitrary configurations and sensor readings into every controller (Scenario A's, the tracking
//! leader's included, B1's, and B2's planar arm with its gains, shares, estimator and path from the
//! input).
//!
//! The input is read as f32s (and a few selector bytes): a `Configure` built from them must be
//! accepted or refused without panicking, and once accepted every `step` over arbitrary readings
//! (NaN, ±∞, huge values included) must return finite commands.
#![no_main]

use libfuzzer_sys::fuzz_target;
use nalgebra::SVector;
use tacit_controllers::manip::arms::{
    ArmCommand, ArmEstimator, ArmFollowerParams, ArmImpedance, ArmLeaderParams, ArmLink, ArmParams, ArmPath, ArmRanges,
    ArmSensors, ObjectModel, PlanarFollower, PlanarLeader, Posture, RobotModel, Waypoint,
};
use tacit_controllers::manip::chain::Joint;
use tacit_controllers::manip::one_d::{
    Estimator, ImpedanceParams, Integration, ManipFollower, ManipFollowerParams, ManipLeader, ManipLeaderParams,
    ManipSensors, MassAdaptation, SinusoidParams, TeamParams,
};
use tacit_controllers::{
    ClosedLoopParams, Configure, Controller, Follower, FollowerParams, FollowerSensors, Leader, LeaderParams,
    LeaderSensors, OpenLoopParams, Reply, ScriptedParams, Shaping, TrackingParams, Turn,
};

struct Input<'a> {
    data: &'a [u8],
    at: usize,
}

impl Input<'_> {
    fn byte(&mut self) -> u8 {
        let b = self.data.get(self.at).copied().unwrap_or(0);
        self.at += 1;
        b
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
    fn more(&self) -> bool {
        self.at < self.data.len()
    }
}

fn finite<R: Reply>(c: &R, values: &[f32]) {
    assert!(values.iter().all(|v| v.is_finite()), "{c:?}");
}

/// `None` or a fuzzed (A.2)-(A.4) set-up, half and half.
fn adaptation(i: &mut Input) -> Option<MassAdaptation> {
    if i.byte() % 2 == 0 {
        None
    } else {
        Some(MassAdaptation { gain: i.f32(), min_kg: i.f32(), max_kg: i.f32(), followers_mass_kg: i.f32() })
    }
}

fn impedance(i: &mut Input) -> ImpedanceParams {
    ImpedanceParams {
        robot_mass_kg: i.f32(),
        object_mass_kg: i.f32(),
        gravity_mps2: i.f32(),
        load_share: i.f32(),
        internal_force_n: i.f32(),
        damping_per_s: i.f32(),
        stiffness_per_s2: i.f32(),
        target_inertia_kg: i.f32(),
        grasp_offset_m: i.f32(),
        force_range_n: i.f32(),
        position_range_m: i.f32(),
        velocity_range_mps: i.f32(),
    }
}

/// B2's planar robot (a holonomic base and a 3-link arm), with gains and shares from the input.
fn planar_arm(i: &mut Input) -> ArmParams<3, 6> {
    let h = core::f32::consts::FRAC_PI_2;
    let link = |joint, dh: [f32; 4], mass_kg, com_m, inertia: f32| ArmLink {
        joint,
        dh,
        mass_kg,
        com_m,
        inertia_kgm2: [inertia; 3],
    };
    let links = [
        link(Joint::Prismatic, [0.0, -h, 0.0, -h], 8.0, [0.0; 3], 0.3),
        link(Joint::Prismatic, [0.0, h, 0.0, -h], 8.0, [0.0; 3], 0.3),
        link(Joint::Revolute, [0.0, 0.0, 0.3, 0.0], 15.0, [0.0, 0.0, -0.1], 0.8),
        link(Joint::Revolute, [0.4, 0.0, 0.0, 0.0], 2.0, [-0.2, 0.0, 0.0], 0.03),
        link(Joint::Revolute, [0.35, 0.0, 0.0, 0.0], 1.5, [-0.17, 0.0, 0.0], 0.02),
        link(Joint::Revolute, [0.1, 0.0, 0.0, 0.0], 0.5, [-0.05, 0.0, 0.0], 0.002),
    ];
    ArmParams {
        robot: RobotModel {
            base: [0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0],
            links: heapless::Vec::from_slice(&links).unwrap_or_default(),
            gravity_mps2: [0.0; 3],
        },
        object: ObjectModel {
            mass_kg: 4.0,
            inertia_kgm2: [0.01, 0.48, 0.48],
            grasp_m: [0.5, 0.0, 0.0],
            grasp_rpy_rad: [0.0, 0.0, core::f32::consts::PI],
            other_grasp_m: [-0.5, 0.0, 0.0],
        },
        impedance: ArmImpedance {
            damping_per_s: i.f32(),
            stiffness_per_s2: i.f32(),
            load_share: i.f32(),
            internal_wrench: SVector::from([i.f32(), i.f32(), i.f32()]),
            target_inertia_ratio: i.f32(),
            team: None,
        },
        posture: Posture { rest: SVector::from([i.f32(); 6]), stiffness: SVector::from([5.0; 6]), damping: 10.0 },
        ranges: ArmRanges { joint_position: 20.0, joint_velocity: 10.0, wrench: 2000.0 },
    }
}

fuzz_target!(|data: &[u8]| {
    let mut i = Input { data, at: 0 };
    let rate = i.f32();
    let hold_ticks = 20;
    match i.byte() % 9 {
        k @ 6..=7 => {
            let arm = planar_arm(&mut i);
            let sensors = |i: &mut Input| ArmSensors::<3, 6> {
                q: SVector::from([i.f32(), i.f32(), i.f32(), i.f32(), i.f32(), i.f32()]),
                qd: SVector::from([i.f32(), i.f32(), i.f32(), i.f32(), i.f32(), i.f32()]),
                wrench: SVector::from([i.f32(), i.f32(), i.f32()]),
            };
            let ok = |c: &ArmCommand<3, 6>| {
                finite(c, c.torque.as_slice());
                finite(c, c.task_force.as_slice());
                finite(c, c.desired.as_slice());
            };
            if k == 6 {
                let w = |t_s, pose: [f32; 3]| Waypoint { t_s, pose: SVector::from(pose) };
                let path = ArmPath {
                    waypoints: heapless::Vec::from_slice(&[w(0.0, [0.0; 3]), w(i.f32(), [i.f32(), i.f32(), i.f32()])])
                        .unwrap_or_default(),
                    field: None,
                };
                let mass_adaptation = adaptation(&mut i);
                let mut c = PlanarLeader::new();
                let params = ArmLeaderParams { arm, path, mass_adaptation };
                if c.configure(&Configure { control_rate_hz: rate, hold_ticks, params }).is_ok() {
                    while i.more() {
                        let s = sensors(&mut i);
                        ok(&c.step(&s));
                    }
                }
            } else {
                let estimator = ArmEstimator::Ppc {
                    rho0: SVector::from([i.f32(); 3]),
                    rho_inf: SVector::from([i.f32(); 3]),
                    decay_per_s: i.f32(),
                    gain: SVector::from([i.f32(); 3]),
                };
                let mut c = PlanarFollower::new();
                let params = ArmFollowerParams { arm, estimator };
                if c.configure(&Configure { control_rate_hz: rate, hold_ticks, params }).is_ok() {
                    while i.more() {
                        let s = sensors(&mut i);
                        ok(&c.step(&s));
                    }
                }
            }
        }
        0 => {
            let p = FollowerParams {
                force_desired_n: i.f32(),
                force_max_n: i.f32(),
                torque_max_nm: i.f32(),
                rho_f0_n: i.f32(),
                rho_f_inf_n: i.f32(),
                rho_f_decay_per_s: i.f32(),
                rho_tau0_nm: i.f32(),
                rho_tau_inf_nm: i.f32(),
                rho_tau_decay_per_s: i.f32(),
                k_f_mps: i.f32(),
                k_tau_radps: i.f32(),
                force_range_n: i.f32(),
                torque_range_nm: i.f32(),
                position_range_m: i.f32(),
            };
            let mut c = Follower::new();
            if c.configure(&Configure { control_rate_hz: rate, hold_ticks, params: p }).is_ok() {
                while i.more() {
                    let s = FollowerSensors {
                        force_n: i.f32(),
                        torque_nm: i.f32(),
                        odom_x_m: i.f32(),
                        odom_y_m: i.f32(),
                        odom_theta_rad: i.f32(),
                    };
                    let cmd = c.step(&s);
                    finite(&cmd, &[cmd.u_mps, cmd.r_radps]);
                }
            }
        }
        k @ (1..=3 | 8) => {
            let params = match k {
                1 => LeaderParams::OpenLoop(OpenLoopParams {
                    k_per_s: i.f32(),
                    eigenvalues_per_s: [i.f32(), i.f32()],
                    stop_epsilon_mps: i.f32(),
                    position_range_m: i.f32(),
                    shaping: Shaping { max_accel_mps2: i.f32(), max_yaw_accel_radps2: i.f32() },
                }),
                2 => LeaderParams::ClosedLoop(ClosedLoopParams {
                    k_per_s: i.f32(),
                    eigenvalues_per_s: [i.f32(), i.f32(), i.f32()],
                    stop_bound_m: i.f32(),
                    bar_length_desired_m: i.f32(),
                    bar_length_natural_m: i.f32(),
                    position_range_m: i.f32(),
                    shaping: Shaping { max_accel_mps2: i.f32(), max_yaw_accel_radps2: i.f32() },
                }),
                3 => LeaderParams::Scripted(ScriptedParams {
                    speed_mps: i.f32(),
                    turns: [Turn { start_s: i.f32(), duration_s: i.f32(), angle_rad: i.f32() }; 4],
                    turn_count: i.byte(),
                    position_range_m: i.f32(),
                    shaping: Shaping { max_accel_mps2: i.f32(), max_yaw_accel_radps2: i.f32() },
                }),
                _ => LeaderParams::Tracking(TrackingParams {
                    k1_per_s: i.f32(),
                    eigenvalues_per_m: [i.f32(), i.f32(), i.f32()],
                    speed_x_mps: i.f32(),
                    reverse: i.byte() & 1 == 1,
                    start_x_m: i.f32(),
                    start_y_m: i.f32(),
                    amplitude_m: i.f32(),
                    wavelength_m: i.f32(),
                    bar_length_desired_m: i.f32(),
                    bar_length_natural_m: i.f32(),
                    position_range_m: i.f32(),
                    shaping: Shaping { max_accel_mps2: i.f32(), max_yaw_accel_radps2: i.f32() },
                }),
            };
            let mut c = Leader::new();
            if c.configure(&Configure { control_rate_hz: rate, hold_ticks, params }).is_ok() {
                while i.more() {
                    let s = LeaderSensors { x_m: i.f32(), y_m: i.f32(), theta_rad: i.f32(), phi_l_rad: i.f32() };
                    let cmd = c.step(&s);
                    finite(&cmd, &[cmd.u_mps, cmd.r_radps]);
                }
            }
        }
        4 => {
            let p = ManipLeaderParams {
                impedance: impedance(&mut i),
                trajectory: SinusoidParams {
                    offset_m: i.f32(),
                    velocity_mps: i.f32(),
                    amplitude_m: i.f32(),
                    frequency_hz: i.f32(),
                },
                mass_adaptation: adaptation(&mut i),
            };
            let mut c = ManipLeader::new();
            if c.configure(&Configure { control_rate_hz: rate, hold_ticks, params: p }).is_ok() {
                while i.more() {
                    let s = ManipSensors { position_m: i.f32(), velocity_mps: i.f32(), force_n: i.f32() };
                    let cmd = c.step(&s);
                    finite(&cmd, &[cmd.force_n, cmd.desired_m]);
                }
            }
        }
        _ => {
            let imp = impedance(&mut i);
            let selector = i.byte();
            let estimator = if selector % 2 == 0 {
                Estimator::Ppc {
                    rho0_m: i.f32(),
                    rho_inf_m: i.f32(),
                    decay_per_s: i.f32(),
                    gain_mps: i.f32(),
                    integration: match (selector >> 1) % 5 {
                        0 => Integration::Euler,
                        1 => Integration::Taylor2,
                        2 => Integration::EulerPrevious,
                        3 => Integration::EulerCompensated,
                        _ => Integration::Exponential,
                    },
                }
            } else {
                Estimator::Baseline { kp_per_s2: i.f32(), kv_per_s: i.f32() }
            };
            let team = TeamParams { robots: i.byte(), leader_load_share: i.f32() };
            let mut c = ManipFollower::new();
            let p = ManipFollowerParams { impedance: imp, estimator, team };
            if c.configure(&Configure { control_rate_hz: rate, hold_ticks, params: p }).is_ok() {
                while i.more() {
                    let s = ManipSensors { position_m: i.f32(), velocity_mps: i.f32(), force_n: i.f32() };
                    let cmd = c.step(&s);
                    finite(&cmd, &[cmd.force_n, cmd.desired_m]);
                }
            }
        }
    }
});
