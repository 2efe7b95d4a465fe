//! tacit-sim: the software-in-the-loop simulator for the tacit controllers.
//!
//! The data flows one way: sensor models → frame bytes → controller → command bytes → zero-order
//! hold → plant integration → trace and report. The modules, bottom up (each uses only those
//! before it):
//! - [`input`]: what every scenario loader shares (the typed refusal, the `[sim]` table);
//! - [`link`]: the links between a plant and its controllers (in-process, bytes, QEMU), the fault
//!   injection on them, and the replay of a recorded byte stream;
//! - the scenario families, each with its loader, plant and lockstep runner: [`mobile`] (Scenario A),
//!   [`manip_1d`] (Scenario B in one coordinate: B1 and the N-robot team), [`arms`] (B2, B3);
//! - [`output`]: metrics, the trace, claims, plots and figures, the output folder;
//! - [`report`]: `tacit report` (the thesis figures, the gallery, the studies);
//! - [`commands`]: what the CLI's commands run: `tacit run` ([`commands::run`]), `tacit sweep`
//!   and `tacit robustness`.

pub mod arms;
pub mod commands;
pub mod exit;
pub mod input;
pub mod link;
pub mod manip_1d;
pub mod mobile;
pub mod output;
pub mod report;

pub use input::ScenarioError;
pub use link::LinkKind;
pub use mobile::scenario::Scenario;
pub use mobile::sim::{Record, Simulation};

pub use commands::run::{
    manip_points, progress_bar, run_arm_scenario, run_manip_scenario, run_scenario, run_team_arm_scenario,
    run_team_scenario, ArmRunOutput, ManipRunOutput, RunOptions, RunOutput, TeamArmRunOutput, TeamRunOutput,
};
pub use input::{checkout_dir, default_scenario_dir, resolve_scenario, scenario_files, shipped_scenarios};
