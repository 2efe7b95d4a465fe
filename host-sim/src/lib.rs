//! tacit-sim: the software-in-the-loop simulator for the tacit controllers.
//!
//! The data flows one way: sensor models → frame bytes → controller → command bytes → zero-order
//! hold → plant integration → trace and report. The modules, bottom up (each uses only those
//! before it, a rule `cargo xtask layout` checks):
//! - [`input`] and [`exit`]: what every scenario loader shares (the typed refusal, the `[sim]`
//!   table) and the exit-code classes;
//! - [`link`]: the links between a plant and its controllers (in-process, bytes, QEMU), the fault
//!   injection on them, and the replay of a recorded byte stream;
//! - [`output`]: the family-independent writers (the output folder, `trace.csv` and its columns,
//!   `trace.mcap`, claims, plots, figures, the animation player);
//! - [`overrides`]: `KEY=VALUE` overrides of a scenario's TOML (`--set`, Python's overrides);
//! - [`family`]: the [`family::Family`] trait each scenario family implements once;
//! - the scenario families, each with its loader, plant, lockstep runner, metrics, claims, trace
//!   columns and figures: [`mobile`] (Scenario A), [`one_d`] (Scenario B in one coordinate: B1
//!   and the N-robot team), [`arms`] (B2, B3, B6);
//! - [`dispatch`]: the one dispatcher over every family ([`dispatch::AnyScenario`]);
//! - [`report`]: `tacit report` (the thesis figures, the gallery, the studies);
//! - [`commands`]: the CLI's studies (`tacit sweep`, `tacit robustness`, `tacit free-run`).

pub mod arms;
pub mod commands;
pub mod dispatch;
pub mod exit;
pub mod family;
pub mod input;
pub mod link;
pub mod mobile;
pub mod one_d;
pub mod output;
pub mod overrides;
pub mod report;

pub use input::ScenarioError;
pub use link::LinkKind;
pub use mobile::scenario::Scenario;
pub use mobile::sim::{Record, Simulation};

pub use arms::{run_arm_scenario, run_team_arm_scenario, ArmRunOutput, TeamArmRunOutput};
pub use input::{checkout_dir, default_scenario_dir, resolve_scenario, scenario_files, shipped_scenarios};
pub use mobile::run::{run_scenario, RunOutput};
pub use one_d::pair::{manip_points, run_manip_scenario, ManipRunOutput};
pub use one_d::team::{run_team_scenario, TeamRunOutput};
pub use output::run::{progress_bar, RunOptions};
