//! tacit-controllers: the leader and follower controllers of two robots that carry one object
//! together without ever exchanging a message, and the frame codec that feeds them sensor readings.
//!
//! `no_std`, no allocation, f32 throughout, all transcendental math through `libm` (or the
//! polynomial [`math::sincos`]), so host and Cortex-M4F produce the same bits.
//!
//! The modules, bottom up (each depends only on those above it):
//! - [`math`], [`config`] (the typed refusal of a `Configure`), [`ppc`] (the prescribed-performance
//!   funnel and its guarded transform);
//! - [`protocol`]: what goes over the wire and the robot side of a link ([`protocol::identity`],
//!   [`protocol::status`], [`protocol::controller`], [`protocol::wire`], [`protocol::endpoint`]);
//! - [`mobile`]: Scenario A, the unicycles carrying a bar;
//! - [`manip`]: Scenario B, the mobile manipulators carrying a rigid object.
//!
//! Laws, by thesis equation:
//! - prescribed performance, the guarded transform: [`ppc`];
//! - chained form, Astolfi's law (2.51), gains for (2.46)/(2.52): [`mobile::chained`];
//! - follower (2.25)–(2.26): [`mobile::follower`];
//! - leader, open loop (2.53)–(2.55), closed loop (2.59)–(2.66) and (2.72), trajectory tracking through
//!   (2.59)–(2.66) (De Luca, Oriolo, Samson 1998), scripted: [`mobile::leader`];
//! - Scenario B in one coordinate: impedance (3.10)–(3.14), estimator (3.18)–(3.19), N robots
//!   (`docs/n-followers.md` (N.1)–(N.8)), adaptive object mass (`docs/adaptive-mass.md` (A.1)–(A.4)):
//!   [`manip::one_d`];
//! - Scenario B in 3 or 6 coordinates, with the arm models (3.1)–(3.9) and the null space (3.6):
//!   [`manip::arms`], on the chain dynamics of [`manip::chain`] and the grasp maps of [`manip::grasp`];
//!   the leader's paths: [`manip::trajectory`].
//!
//! # Getting started
//!
//! Every controller is a [`Controller`]: configure it once, then call `step` once per control period
//! from your own loop. No simulator, firmware or frame codec is needed for that.
//!
//! 1. Build a [`Configure`] `{ control_rate_hz, hold_ticks, params }`. `control_rate_hz` (1 Hz to
//!    1 MHz) fixes the period Δt = 1/rate that every `step` stands for; `params` is the controller's
//!    [`Controller::Params`] ([`FollowerParams`], [`LeaderParams`], …), whose field names are the keys
//!    of a scenario file's `[follower]` or `[leader]` table. `hold_ticks` is read only by the link layer
//!    ([`protocol::endpoint::FramePolicy`], [`protocol::endpoint::Endpoint`]); a bare controller
//!    ignores it.
//! 2. Call `configure(&cfg)`. A refusal is a [`ConfigError`]: `param` names the first offending key,
//!    `reason` says why, and its `Display` reads as a sentence. The controller keeps its previous
//!    state (unconfigured, the first time), so do not start the loop on an `Err`.
//! 3. Each period, call `step(&sensors)` with the newest readings and act on the returned command's
//!    `status.mode` ([`Mode`]). The controller's clock is its count of `step` calls (the funnels ρ(t)
//!    and the leader's references advance one period per call), so call it exactly once per period,
//!    with the last readings again if new ones are late.
//!
//! What each mode asks of the loop:
//! - `Running`: the law ran and the command is finite. Apply `u_mps`, `r_radps` (Scenario B: the
//!   force or torques).
//! - `Unconfigured` (flag `NOT_CONFIGURED`): no configuration accepted yet; zero command. Outputs
//!   off; configure first.
//! - `Stopped`, the Scenario A leader's point-stabilisation laws only: goal reached (the ε stop of the
//!   open-loop law, the b₁ stop (2.72) of the closed-loop law); zero command. Outputs off. Not
//!   latched: the stop condition is evaluated again at every step.
//! - `Fault`: this tick's readings or law were unusable, the flags say why (`SENSOR_FAULT`: a NaN,
//!   infinite or out-of-range reading; `SINGULAR`; `NON_FINITE`); zero command. Outputs off for this
//!   tick. Not latched: the next step with valid readings runs the law again; your own policy decides
//!   when repeated faults end the run.
//! - `Ready`, link layer only: configured, no sensor frame yet; zero command. Outputs off.
//! - `LinkLost`, link layer only (flag `LINK_LOST`): no sensor frame for more than `hold_ticks`
//!   ticks; zero command. Outputs off (brake) until readings return.
//!
//! The rule is: actuators on only while `Running`. `step` itself never returns `Ready` or
//! `LinkLost`; a loop whose readings can go missing gets them (and the `STALE` hold of the last
//! readings) by stepping through a [`protocol::endpoint::FramePolicy`] instead, as
//! `examples/own_loop.rs` does. `Running` can also carry event flags ([`flags`]), such as
//! `FUNNEL_EXIT_FORCE` or `FUNNEL_EXIT_TORQUE` (an error left its funnel, |ξ| ≥ 1) and `SATURATED` (a
//! transform input was clipped): the command is still finite and the run goes on; the follower's
//! `status.funnel_margin` is ≤ 0 outside its funnels.
//!
//! A follower, with the `[follower]` table of `scenarios/mobile/a1-follower-manoeuvres-1khz.toml`:
//!
//! ```rust
//! use tacit_controllers::{flags, Configure, Controller, Follower, FollowerParams, FollowerSensors, Mode};
//!
//! let params = FollowerParams {
//!     force_desired_n: 10.0,
//!     force_max_n: 50.0,
//!     torque_max_nm: 30.0,
//!     rho_f0_n: 50.0,
//!     rho_f_inf_n: 1.0,
//!     rho_f_decay_per_s: 0.5,
//!     rho_tau0_nm: 30.0,
//!     rho_tau_inf_nm: 0.5,
//!     rho_tau_decay_per_s: 0.5,
//!     k_f_mps: 0.2,
//!     k_tau_radps: 0.2,
//!     force_range_n: 200.0,
//!     torque_range_nm: 100.0,
//!     position_range_m: 1000.0,
//! };
//! let mut follower = Follower::new();
//! // Before `configure`: zero command.
//! assert_eq!(follower.step(&FollowerSensors::default()).status.mode, Mode::Unconfigured);
//!
//! // A refused configuration names its key; the follower stays as it was.
//! let bad = FollowerParams { force_max_n: 5.0, ..params };
//! let bad = Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: bad };
//! let refused = follower.configure(&bad).map_err(|e| (e.param, e.to_string()));
//! assert_eq!(refused, Err(("force_max_n", "`force_max_n` must be > `force_desired_n`".to_string())));
//!
//! let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 20, params };
//! if let Err(e) = follower.configure(&cfg) {
//!     eprintln!("refused: {e}"); // your loop: report it, keep the outputs off, do not start
//!     return;
//! }
//!
//! // F = 40 N, T = 8 N·m: too much compression, so the follower backs off (u < 0) and turns (r > 0).
//! let reading = FollowerSensors { force_n: 40.0, torque_nm: 8.0, ..FollowerSensors::default() };
//! for _ in 0..3 {
//!     let cmd = follower.step(&reading);
//!     assert_eq!(cmd.status.mode, Mode::Running);
//!     assert!(cmd.u_mps < 0.0 && cmd.r_radps > 0.0);
//! }
//!
//! // A NaN reading: Fault, SENSOR_FAULT, zero command.
//! let cmd = follower.step(&FollowerSensors { force_n: f32::NAN, ..reading });
//! assert_eq!(cmd.status.mode, Mode::Fault);
//! assert_ne!(cmd.status.flags & flags::SENSOR_FAULT, 0);
//! assert_eq!((cmd.u_mps, cmd.r_radps), (0.0, 0.0));
//!
//! // Not latched: the next valid reading runs the law again.
//! assert_eq!(follower.step(&reading).status.mode, Mode::Running);
//! assert_eq!(follower.tick(), 5);
//! ```
//!
//! A leader, with the closed-loop law and the `[leader]` table of
//! `scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml`:
//!
//! ```rust
//! use tacit_controllers::{flags, ClosedLoopParams, Configure, Controller, Leader, LeaderParams, LeaderSensors, Mode};
//!
//! let params = LeaderParams::ClosedLoop(ClosedLoopParams {
//!     k_per_s: 0.2,
//!     eigenvalues_per_s: [-0.5, -0.5, -0.5],
//!     stop_bound_m: 0.01,
//!     bar_length_desired_m: 0.98,
//!     bar_length_natural_m: 1.0,
//!     position_range_m: 1000.0,
//!     shaping: Default::default(),
//! });
//! let mut leader = Leader::new();
//! assert!(leader.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params }).is_ok());
//!
//! // Its own pose and free joint: (x_l, y_l) = (4, 1) m, θ_l = 0.3 rad, φ_l = 0.
//! let cmd = leader.step(&LeaderSensors { x_m: 4.0, y_m: 1.0, theta_rad: 0.3, phi_l_rad: 0.0 });
//! assert_eq!(cmd.status.mode, Mode::Running);
//! assert!(cmd.u_mps < 0.0); // it drives the formation back towards z₁ = 0
//!
//! // The estimated rear point on x = 0, within b₁: Stopped, zero command.
//! let cmd = leader.step(&LeaderSensors { x_m: 0.98, y_m: 0.0, theta_rad: 0.0, phi_l_rad: 0.0 });
//! assert_eq!(cmd.status.mode, Mode::Stopped);
//! assert_eq!((cmd.u_mps, cmd.r_radps), (0.0, 0.0));
//!
//! // A jack-knifed joint, φ_l = π/2: the car chart (2.59) is singular.
//! let jack_knifed = LeaderSensors { x_m: 4.0, y_m: 1.0, theta_rad: 0.3, phi_l_rad: core::f32::consts::FRAC_PI_2 };
//! let cmd = leader.step(&jack_knifed);
//! assert_eq!(cmd.status.mode, Mode::Fault);
//! assert_ne!(cmd.status.flags & flags::SINGULAR, 0);
//! ```
#![no_std]
#![forbid(unsafe_code)]
#![warn(missing_debug_implementations)]
#![warn(missing_docs)]

pub mod config;
pub mod manip;
pub mod math;
pub mod mobile;
pub mod ppc;
pub mod protocol;

pub use config::ConfigError;
pub use mobile::follower::{Follower, FollowerParams, FollowerSensors};
pub use mobile::leader::{
    ClosedLoopParams, Leader, LeaderParams, LeaderSensors, OpenLoopParams, ScriptedParams, Shaping, TrackingParams,
    Turn,
};
pub use protocol::controller::{Configure, Controller, Reply};
pub use protocol::status::{flags, Command, Mode, Status};
