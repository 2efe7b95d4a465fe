//! What the CLI's commands run: one scenario ([`run`]), and the studies over many runs: [`sweep`] (a
//! parameter grid) and [`robustness`] (fault intensity against the claims).

pub mod free_run;
pub mod load;
pub mod robustness;
pub mod run;
pub mod sweep;

use crate::exit::{BadInput, ClaimsFailed, NotStarted, BAD_INPUT, CLAIM_FAILED, RUN_FAILED};

/// The exit code for `e` (the table in [`crate::exit`]): a failed claim 1; bad input 2 (the file,
/// a key, a value, and a configuration a robot image refused, which names the key and the rule); a
/// link, emulator or I/O failure 3, and anything else.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    for c in e.chain() {
        if c.is::<ClaimsFailed>() {
            return CLAIM_FAILED;
        }
        if c.is::<BadInput>() || c.is::<crate::ScenarioError>() {
            return BAD_INPUT;
        }
        if let Some(n) = c.downcast_ref::<NotStarted>() {
            return exit_code(&n.0);
        }
        if let Some(l) = c.downcast_ref::<crate::link::LinkError>() {
            return if matches!(l, crate::link::LinkError::ConfigRejected { .. }) { BAD_INPUT } else { RUN_FAILED };
        }
    }
    RUN_FAILED
}
