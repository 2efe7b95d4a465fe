//! The study commands over many runs: [`sweep`] (a parameter grid) and [`robustness`] (fault
//! intensity against the claims).

pub mod robustness;
pub mod sweep;
