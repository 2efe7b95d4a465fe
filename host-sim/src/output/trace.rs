//! A run's `trace.csv` (or `trace.parquet`, or both; and `trace.mcap`) as it is written: every kept
//! tick handed to a thread of its own, so the run does not wait for the formatting, and the first
//! write error ends the run.

use crate::output::columns::Cell;
use crate::output::parquet::{self, ParquetTrace};
pub use crate::output::stopping::Stopping;
use crate::output::{columns, mcap};
use anyhow::{Context, Result};
use std::path::{Path, PathBuf};

/// Creates `dir/trace.csv` (and `dir`), noting it in `files`.
fn trace_file(dir: &Path, files: &mut Vec<PathBuf>) -> Result<std::io::BufWriter<Stopping>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let p = dir.join("trace.csv");
    let file = std::fs::File::create(&p).with_context(|| format!("cannot create {}", p.display()))?;
    files.push(p);
    Ok(std::io::BufWriter::with_capacity(1 << 20, Stopping::new(file)))
}

/// Which files a run's trace goes to (`tacit run --trace-format`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TraceFormat {
    /// `trace.csv` only.
    #[default]
    Csv,
    /// `trace.parquet` only.
    Parquet,
    /// Both.
    Both,
}

impl TraceFormat {
    pub fn csv(self) -> bool {
        self != TraceFormat::Parquet
    }

    pub fn parquet(self) -> bool {
        self != TraceFormat::Csv
    }

    /// The name `--trace-format` and `tacit.run(trace_format=...)` take.
    pub fn name(self) -> &'static str {
        match self {
            TraceFormat::Csv => "csv",
            TraceFormat::Parquet => "parquet",
            TraceFormat::Both => "both",
        }
    }

    /// The format named `s` (`csv`, `parquet` or `both`).
    pub fn parse(s: &str) -> Result<Self> {
        [TraceFormat::Csv, TraceFormat::Parquet, TraceFormat::Both]
            .into_iter()
            .find(|f| f.name() == s)
            .with_context(|| format!("unknown trace format {s:?}: expected csv, parquet or both"))
    }
}

/// A run's `trace.csv` and/or `trace.parquet` (and, with `--mcap`, `trace.mcap`) before its
/// writing starts: the files made, nothing written yet ([`Setup::start`] starts it).
pub struct Setup<T, M> {
    writer: Option<T>,
    table: Option<ParquetTrace>,
    log: Option<M>,
    every: u64,
    steps: u64,
}

/// How one kind of run writes a record into its trace and its MCAP log, and finishes both; `cells`
/// is its row of the trace (as `write` writes it), for `trace.parquet`.
pub struct Ops<Rec, T, M> {
    pub write: fn(&mut T, &Rec) -> csv::Result<()>,
    pub cells: fn(&Rec, &mut Vec<Cell>),
    pub log: fn(&mut M, &Rec) -> Result<()>,
    pub flush: fn(T) -> std::io::Result<()>,
    pub close: fn(M) -> Result<()>,
}

/// Records handed to the writing thread at a time, and batches in flight at most (so a slow disk
/// holds the run back instead of filling memory).
const BATCH: usize = 256;
const IN_FLIGHT: usize = 8;

/// A run's `trace.csv` (and, with `--mcap`, `trace.mcap`) as it is written: every `every`-th tick
/// and the last one, formatted and written on a thread of its own, so the run does not wait for
/// the CSV formatting. The first write error (a full disk) ends the run: the thread stops, and the
/// next [`Sampled::offer`] (or [`Sampled::finish`]) returns its error, saying which tick's write
/// failed and where the run stopped.
pub struct Sampled<Rec: Send + 'static> {
    every: u64,
    steps: u64,
    batch: Batch<Rec>,
    worker: Option<Worker<Rec>>,
}

/// The writing thread: where batches go, and its result once the channel is closed.
pub type Worker<Rec> = (std::sync::mpsc::SyncSender<Batch<Rec>>, std::thread::JoinHandle<Result<()>>);

/// Kept records with their tick and time, as handed to the writing thread.
pub type Batch<Rec> = Vec<(u64, f64, Rec)>;

impl<T, M> Setup<T, M> {
    /// Every `every`-th of `steps` ticks into `dir/trace.csv`, through the writer `make` puts
    /// around the file, and/or `dir/trace.parquet` (as `format` says; the files noted in `files`), with `dir/trace.columns.json` for a `kind` trace with `header`
    /// beside them; nothing without `dir`. `scenario` is the scenario's name, for trace.parquet.
    pub fn create(
        dir: Option<&Path>,
        files: &mut Vec<PathBuf>,
        (every, format): (u64, TraceFormat),
        steps: u64,
        (kind, header, scenario): (columns::TraceKind, &[String], &str),
        make: impl FnOnce(std::io::BufWriter<Stopping>) -> Result<T>,
    ) -> Result<Self> {
        let (mut writer, mut table) = (None, None);
        if let Some(dir) = dir {
            files.push(columns::write_sidecar(dir, kind, header)?);
            if format.csv() {
                writer = Some(make(trace_file(dir, files)?)?);
            }
            if format.parquet() {
                table = Some(ParquetTrace::create(dir, files, (kind, header), scenario)?);
            }
        }
        Ok(Setup { writer, table, log: None, every: every.max(1), steps })
    }

    /// With `on` (and an output folder), also writes the kept ticks into the MCAP log `open` creates.
    pub fn with_mcap(
        mut self,
        on: bool,
        dir: Option<&Path>,
        files: &mut Vec<PathBuf>,
        open: impl FnOnce(&Path, &mut Vec<PathBuf>) -> Result<M>,
    ) -> Result<Self> {
        if let (true, Some(dir)) = (on, dir) {
            self.log = Some(open(dir, files)?);
        }
        Ok(self)
    }

    /// Starts the writing thread (none without an output folder), which writes and finishes with `ops`.
    pub fn start<Rec: Send + 'static>(self, ops: Ops<Rec, T, M>) -> Result<Sampled<Rec>>
    where
        T: Send + 'static,
        M: Send + 'static,
    {
        let (every, steps) = (self.every, self.steps);
        if self.writer.is_none() && self.table.is_none() {
            return Ok(Sampled { every, steps, batch: Vec::new(), worker: None });
        }
        let (mut writer, mut table, mut log) = (self.writer, self.table, self.log);
        let (tx, rx) = std::sync::mpsc::sync_channel::<Batch<Rec>>(IN_FLIGHT);
        let failed = move |e: &dyn std::fmt::Display, file: &str, tick: u64, t: f64| {
            anyhow::anyhow!("writing {file}: {e}; the write of tick {tick} of {steps} (t = {t} s) failed")
        };
        let thread = std::thread::Builder::new()
            .name("trace".into())
            .spawn(move || -> Result<()> {
                for batch in rx {
                    for (tick, t, r) in &batch {
                        if let Some(w) = writer.as_mut() {
                            (ops.write)(w, r).map_err(|e| failed(&e, "trace.csv", *tick, *t))?;
                        }
                        if let Some(p) = table.as_mut() {
                            (ops.cells)(r, &mut p.row);
                            p.push_row().map_err(|e| failed(&format!("{e:#}"), parquet::FILE, *tick, *t))?;
                        }
                        if let Some(m) = log.as_mut() {
                            (ops.log)(m, r).map_err(|e| failed(&format!("{e:#}"), mcap::FILE, *tick, *t))?;
                        }
                    }
                }
                if let Some(w) = writer {
                    (ops.flush)(w).context("writing trace.csv")?;
                }
                if let Some(p) = table {
                    p.finish().context("writing trace.parquet")?;
                }
                if let Some(m) = log {
                    (ops.close)(m).context("writing trace.mcap")?;
                }
                Ok(())
            })
            .context("cannot start the thread that writes the trace")?;
        Ok(Sampled { every, steps, batch: Vec::with_capacity(BATCH), worker: Some((tx, thread)) })
    }
}

impl<Rec: Send + 'static> Sampled<Rec> {
    /// Keeps `r`, the record of `tick` (at time `t`), when it is one to write. An error if the
    /// writing thread has stopped on a write error (nothing more is written then).
    pub fn offer(&mut self, tick: u64, t: f64, r: &Rec) -> Result<()>
    where
        Rec: Clone,
    {
        if self.worker.is_none() || !(tick % self.every == 0 || tick + 1 == self.steps) {
            return Ok(());
        }
        self.batch.push((tick, t, r.clone()));
        if self.batch.len() < BATCH {
            return Ok(());
        }
        let batch = std::mem::replace(&mut self.batch, Vec::with_capacity(BATCH));
        let sent = self.worker.as_ref().is_some_and(|(tx, _)| tx.send(batch).is_ok());
        if sent {
            return Ok(());
        }
        // The thread ended early: only a write error ends it.
        let e = self.join().err().unwrap_or_else(|| anyhow::anyhow!("the thread writing the trace ended early"));
        Err(e.context(format!("the run stopped at tick {tick} of {}", self.steps)))
    }

    /// Writes what is left and finishes the files.
    pub fn finish(mut self) -> Result<()> {
        if let Some((tx, _)) = self.worker.as_ref() {
            let batch = std::mem::take(&mut self.batch);
            // A send fails only when the thread has stopped on an error, which `join` returns.
            let _ = tx.send(batch);
        }
        self.join()
    }

    /// Closes the channel and waits for the thread: its result.
    fn join(&mut self) -> Result<()> {
        match self.worker.take() {
            Some((tx, thread)) => {
                drop(tx);
                thread.join().map_err(|_| anyhow::anyhow!("the thread writing the trace panicked"))?
            }
            None => Ok(()),
        }
    }
}

impl<Rec: Send + 'static> Drop for Sampled<Rec> {
    /// A run that ends on another error still waits for its files to be closed before the output
    /// folder is cleaned up.
    fn drop(&mut self) {
        let _ = self.join();
    }
}
