//! What an error means for the exit code, the same in every command:
//!
//! | code | meaning |
//! | --- | --- |
//! | 0 | every claim holds |
//! | 1 | a claim failed (or was not evaluated) |
//! | 2 | bad input or usage: the file, a key, a value, a missing path (clap's usage errors too), a configuration a robot image refused |
//! | 3 | a link, emulator, port or I/O failure during the run |
//!
//! A command marks its errors with [`ClaimsFailed`] and [`BadInput`]; scenario refusals
//! ([`crate::ScenarioError`]) are bad input; anything else (a link error, an I/O error, a write that
//! failed) is a failure during the run.
//!
//! It sits below the commands, the links and the outputs (it knows only the scenario loader's
//! error), so that each of them can mark its errors without importing the others; the one function
//! that reads an error for its code, `commands::exit_code`, sits above them all.

/// A run that ended but whose claims did not all hold (exit 1).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct ClaimsFailed(pub String);

/// Bad input or usage (exit 2): a value the command cannot take, a missing path.
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct BadInput(pub String);

/// A run that failed before it started (its link or emulator could not be opened): its output
/// folder keeps the previous run's files, untouched. The exit code is the inner error's.
#[derive(Debug, thiserror::Error)]
#[error("{0:#}")]
pub struct NotStarted(pub anyhow::Error);

impl NotStarted {
    /// `r` with its error marked as not started.
    pub fn mark<T, E: Into<anyhow::Error>>(r: Result<T, E>) -> anyhow::Result<T> {
        r.map_err(|e| NotStarted(e.into()).into())
    }
}

/// Every claim held.
pub const OK: u8 = 0;
/// A claim failed or was not evaluated.
pub const CLAIM_FAILED: u8 = 1;
/// Bad input or usage.
pub const BAD_INPUT: u8 = 2;
/// A link, emulator, port or I/O failure during the run.
pub const RUN_FAILED: u8 = 3;

/// The help text's table of exit codes (`tacit --help`).
pub const HELP: &str = "Exit codes (the same in every command):
  0  every claim holds
  1  a claim failed, or was not evaluated (the run was too short to judge it)
  2  bad input or usage: the file, a key, a value, a missing path, a configuration
     a robot image refused (its reason is printed)
  3  a link, emulator, port or I/O failure during the run";

/// Whether `e` is a run refused before it started (see [`NotStarted`]) or bad input: either way
/// nothing ran, and an output folder keeps what it held.
pub fn nothing_ran(e: &anyhow::Error) -> bool {
    e.chain().any(|c| c.is::<NotStarted>() || c.is::<BadInput>() || c.is::<crate::ScenarioError>())
}
