//! A follower in your own control loop: no simulator, no firmware, no frame codec.
//!
//! The loop configures a [`Follower`] with the `[follower]` table of
//! `scenarios/mobile/a1-follower-manoeuvres-1khz.toml`, then runs it at 1 kHz against a toy bar: a
//! spring F = K_F·(L₀ − L), T = K_T·sin φ_f, with L and φ_f moved by (2.16)–(2.17) while the leader
//! drives straight ahead at 0.25 m/s. It steps through a [`FramePolicy`], so that a missing reading
//! is held (flag `STALE`) and then reported as `LinkLost`, as on a robot. It feeds one NaN force
//! (mode `Fault`) and drops the readings for 30 ticks (mode `LinkLost`), and acts on every mode:
//! the actuators run only while the mode is `Running`.
//!
//! Run it with `cargo run -p tacit-controllers --example own_loop`.

use tacit_controllers::protocol::endpoint::FramePolicy;
use tacit_controllers::{Command, Configure, Controller, Follower, FollowerParams, FollowerSensors, Mode};

const RATE_HZ: f32 = 1000.0;
const HOLD_TICKS: u16 = 20;
// The toy contact; the controller never sees these numbers.
const K_F_N_PER_M: f32 = 500.0;
const K_T_NM: f32 = 40.0;
const L0_M: f32 = 1.0;
// The leader's speed (m/s), straight ahead (φ_l = 0).
const U_L_MPS: f32 = 0.25;

/// The bar between the robots: its length L and the follower's joint angle φ_f.
struct Bar {
    l_m: f32,
    phi_f_rad: f32,
}

impl Bar {
    fn reading(&self) -> FollowerSensors {
        let force_n = K_F_N_PER_M * (L0_M - self.l_m);
        FollowerSensors { force_n, torque_nm: K_T_NM * self.phi_f_rad.sin(), ..FollowerSensors::default() }
    }

    /// One period of (2.16)–(2.17) with φ_l = 0, under the follower's speed u_f and turn rate r_f.
    fn advance(&mut self, u_f: f32, r_f: f32, dt_s: f32) {
        let l_dot = -u_f * self.phi_f_rad.cos() + U_L_MPS;
        let phi_dot = -r_f + u_f * self.phi_f_rad.sin() / self.l_m;
        self.l_m += l_dot * dt_s;
        self.phi_f_rad += phi_dot * dt_s;
    }
}

fn show(t_s: f32, s: &FollowerSensors, c: &Command) {
    println!(
        "t = {t_s:5.3} s  F = {:6.2} N  T = {:5.2} N·m  u = {:6.3} m/s  r = {:6.3} rad/s  {:?} (flags {:#06x})",
        s.force_n, s.torque_nm, c.u_mps, c.r_radps, c.status.mode, c.status.flags
    );
}

fn main() {
    let params = FollowerParams {
        force_desired_n: 10.0,
        force_max_n: 50.0,
        torque_max_nm: 30.0,
        rho_f0_n: 50.0,
        rho_f_inf_n: 1.0,
        rho_f_decay_per_s: 0.5,
        rho_tau0_nm: 30.0,
        rho_tau_inf_nm: 0.5,
        rho_tau_decay_per_s: 0.5,
        k_f_mps: 0.2,
        k_tau_radps: 0.2,
        force_range_n: 200.0,
        torque_range_nm: 100.0,
        position_range_m: 1000.0,
    };
    let mut follower = Follower::new();
    let mut policy = FramePolicy::<FollowerSensors>::new();
    // F(0) = 40 N and T(0) = 8 N·m, as in the scenario.
    let mut bar = Bar { l_m: L0_M - 40.0 / K_F_N_PER_M, phi_f_rad: (8.0f32 / K_T_NM).asin() };
    let dt_s = 1.0 / RATE_HZ;

    let (_, c, _) = policy.tick(&mut follower);
    show(0.0, &bar.reading(), &c);
    let cfg = Configure { control_rate_hz: RATE_HZ, hold_ticks: HOLD_TICKS, params };
    if let Err(e) = follower.configure(&cfg) {
        eprintln!("configuration refused: {e}");
        std::process::exit(1);
    }
    policy.configured(cfg.hold_ticks);
    let (_, c, _) = policy.tick(&mut follower);
    show(0.0, &bar.reading(), &c);

    let mut last_mode = c.status.mode;
    for k in 0..5000u32 {
        let t_s = k as f32 * dt_s;
        let mut s = bar.reading();
        if k == 1000 {
            s.force_n = f32::NAN; // a glitch on the force sensor
        }
        // Readings lost from t = 2 s for 30 ticks: held for HOLD_TICKS ticks, then LinkLost.
        if !(2000..2030).contains(&k) {
            policy.received(k, s);
        }
        let (_, c, _) = policy.tick(&mut follower);
        let (u_f, r_f) = match c.status.mode {
            Mode::Running => (c.u_mps, c.r_radps),
            // Not started yet: actuators off.
            Mode::Unconfigured | Mode::Ready => (0.0, 0.0),
            // A follower never stops by itself; a leader reports it at its goal.
            Mode::Stopped => (0.0, 0.0),
            // Unusable reading this tick (see the flags): off for this tick, the next one may run.
            Mode::Fault => (0.0, 0.0),
            // No readings for more than HOLD_TICKS ticks: brake until they return.
            Mode::LinkLost => (0.0, 0.0),
        };
        // Mode changes, and once a second (at t = 2 s the held reading shows as flag STALE, 0x0100).
        if c.status.mode != last_mode || k % 1000 == 0 {
            show(t_s, &s, &c);
        }
        last_mode = c.status.mode;
        bar.advance(u_f, r_f, dt_s);
    }
    let s = bar.reading();
    println!("end: F = {:.2} N (F_d = 10 N), T = {:.3} N·m", s.force_n, s.torque_nm);
}
