//! The family-independent machinery every run writes with: the [`run`]'s options and its output
//! folder ([`outdir`], all or nothing), the [`trace`] writer and its [`columns`] (`trace.csv`,
//! `trace.columns.json`), the [`parquet`] trace, the [`mcap`] log, the [`claim`]s judged on a run, [`plot`]s, the
//! [`animation`] player and the report's [`figure`] renderer. Nothing here knows a scenario family:
//! each family gives its own columns, records and figures' samples to these writers.

pub mod animation;
pub mod canvas;
pub mod claim;
pub mod columns;
pub mod figure;

pub mod mcap;
pub mod outdir;
pub mod parquet;
pub mod plot;
pub mod run;
pub mod stopping;
pub mod trace;
