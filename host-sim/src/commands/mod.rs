//! What the CLI's commands run: one scenario ([`run`]), and the studies over many runs: [`sweep`] (a
//! parameter grid) and [`robustness`] (fault intensity against the claims).

pub mod free_run;
pub mod load;
pub mod robustness;
pub mod run;
pub mod sweep;
