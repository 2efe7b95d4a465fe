//! Arbitrary configurations and sensor readings into every controller.
//!
//! The input is read as f32s (and a few selector bytes): a `Configure` built from them must be
//! accepted or refused without panicking, and once accepted every `step` over arbitrary readings
//! (NaN, ±∞, huge values included) must return finite commands.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tacit_controllers::manip::{
    Estimator, ImpedanceParams, ManipFollower, ManipFollowerParams, ManipLeader, ManipLeaderParams, ManipSensors,
    SinusoidParams,
};
use tacit_controllers::{
    ClosedLoopParams, Configure, Controller, Follower, FollowerParams, FollowerSensors, Leader, LeaderParams,
    LeaderSensors, OpenLoopParams, Reply, ScriptedParams, Turn,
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

fuzz_target!(|data: &[u8]| {
    let mut i = Input { data, at: 0 };
    let rate = i.f32();
    let hold_ticks = 20;
    match i.byte() % 6 {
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
        k @ 1..=3 => {
            let params = match k {
                1 => LeaderParams::OpenLoop(OpenLoopParams {
                    k_per_s: i.f32(),
                    eigenvalues_per_s: [i.f32(), i.f32()],
                    stop_epsilon_mps: i.f32(),
                    position_range_m: i.f32(),
                }),
                2 => LeaderParams::ClosedLoop(ClosedLoopParams {
                    k_per_s: i.f32(),
                    eigenvalues_per_s: [i.f32(), i.f32(), i.f32()],
                    stop_bound_m: i.f32(),
                    bar_length_desired_m: i.f32(),
                    bar_length_natural_m: i.f32(),
                    position_range_m: i.f32(),
                }),
                _ => LeaderParams::Scripted(ScriptedParams {
                    speed_mps: i.f32(),
                    turns: [Turn { start_s: i.f32(), duration_s: i.f32(), angle_rad: i.f32() }; 4],
                    turn_count: i.byte(),
                    position_range_m: i.f32(),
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
            let estimator = if i.byte() % 2 == 0 {
                Estimator::Ppc { rho0_m: i.f32(), rho_inf_m: i.f32(), decay_per_s: i.f32(), gain_mps: i.f32() }
            } else {
                Estimator::Baseline { kp_per_s2: i.f32(), kv_per_s: i.f32() }
            };
            let mut c = ManipFollower::new();
            let p = ManipFollowerParams { impedance: imp, estimator };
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
