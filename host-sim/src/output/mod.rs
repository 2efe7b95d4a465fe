//! What a run leaves behind: its [`metrics`] with `trace.csv` and `summary.json`, the [`claim`]s
//! judged on it, its [`plot`]s, its [`animation`] and the report's [`figure`] renderer, and the [`outdir`] it writes
//! into atomically.

pub mod animation;
pub mod canvas;
pub mod claim;
pub mod columns;
pub mod figure;
pub mod judged;
pub mod mcap_log;
pub mod metrics;
pub mod outdir;
pub mod plot;
