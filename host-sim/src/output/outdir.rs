//! A run's output folder: one run at a time, and every file in it from one run.
//!
//! [`OutDir::claim`] takes the folder for a run:
//! - it creates the folder and takes its lock, `.tacit.lock` (created exclusively, holding the
//!   run's pid). A lock whose process is gone (a run killed outright) is stale and is taken over;
//!   a live one refuses the run, naming the folder and the pid;
//! - it removes what the previous run left: the files its manifest `.tacit-outputs` lists, the
//!   fixed names a run writes (`trace.csv`, `summary.json`, the figures), a `FAILED` marker and
//!   any partial folder of a killed run;
//! - the run then writes into `.tacit-partial-<pid>/` inside the folder ([`OutDir::path`]).
//!
//! [`OutDir::commit`] moves the run's files into the folder and writes the manifest;
//! [`OutDir::fail`] removes them and writes `FAILED` with the error. So the folder holds either one
//! complete run, or a `FAILED` file and no outputs, or (after a kill) no outputs at all. The QEMU
//! logs are written straight into the folder (they are what explains a failed run) and are not
//! removed.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};

/// The lock file of a folder in use.
pub const LOCK: &str = ".tacit.lock";
/// The names of the files the last complete run wrote, one a line.
pub const MANIFEST: &str = ".tacit-outputs";
/// Written in place of the outputs when a run fails: the error.
pub const FAILED: &str = "FAILED";
const PARTIAL: &str = ".tacit-partial-";

/// Every name a `tacit run` writes, of any scenario kind: cleared before a run even without a
/// manifest (a folder written before manifests existed).
const RUN_FILES: [&str; 14] = [
    "trace.csv",
    "trace.columns.json",
    "trace.mcap",
    "summary.json",
    "trajectories.png",
    "funnels.png",
    "phi_l.png",
    "inputs.png",
    "errors.png",
    "forces.png",
    "path.png",
    "tracking.png",
    crate::output::animation::HTML,
    crate::output::animation::GIF,
];

/// A claimed output folder (see the module docs). Dropping it unclaimed removes the partial
/// folder and the lock.
#[derive(Debug)]
pub struct OutDir {
    dir: PathBuf,
    partial: PathBuf,
    lock: PathBuf,
}

impl OutDir {
    /// Takes `dir` for one run: creates it, locks it, clears the previous run's outputs and makes
    /// the partial folder the run writes into.
    pub fn claim(dir: &Path) -> Result<OutDir> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let lock = dir.join(LOCK);
        take_lock(&lock, dir)?;
        let out =
            OutDir { dir: dir.to_path_buf(), partial: dir.join(format!("{PARTIAL}{}", std::process::id())), lock };
        out.clear_previous()?;
        std::fs::create_dir(&out.partial).with_context(|| format!("cannot create {}", out.partial.display()))?;
        Ok(out)
    }

    /// Where the run writes its files until [`Self::commit`].
    pub fn path(&self) -> &Path {
        &self.partial
    }

    /// The folder the outputs end up in.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Moves `files` (written into [`Self::path`]) into the folder, writes the manifest, and
    /// releases the folder; returns the files' final paths.
    pub fn commit(self, files: &[PathBuf]) -> Result<Vec<PathBuf>> {
        let mut moved = Vec::with_capacity(files.len());
        let mut names = String::new();
        for f in files {
            let Some(name) = f.file_name() else { continue };
            let to = self.dir.join(name);
            if f.starts_with(&self.partial) {
                if let Err(e) =
                    std::fs::rename(f, &to).with_context(|| format!("cannot move {} to {}", f.display(), to.display()))
                {
                    self.fail(&e);
                    return Err(e);
                }
            }
            names.push_str(&name.to_string_lossy());
            names.push('\n');
            moved.push(to);
        }
        let manifest = self.dir.join(MANIFEST);
        if let Err(e) = std::fs::write(&manifest, names).with_context(|| format!("cannot write {}", manifest.display()))
        {
            self.fail(&e);
            return Err(e);
        }
        Ok(moved)
    }

    /// Removes the run's partial files, writes `FAILED` with `err`, and releases the folder.
    pub fn fail(self, err: &anyhow::Error) {
        let _ = std::fs::remove_dir_all(&self.partial);
        let _ = std::fs::write(
            self.dir.join(FAILED),
            format!("This folder holds no complete run: the last run into it failed.\nerror: {err:#}\n"),
        );
    }

    /// Removes what an earlier run left (the folder is locked, so no other run is writing here).
    fn clear_previous(&self) -> Result<()> {
        let mut names: Vec<String> = RUN_FILES.iter().map(|s| s.to_string()).chain([FAILED.to_string()]).collect();
        if let Ok(text) = std::fs::read_to_string(self.dir.join(MANIFEST)) {
            // Plain names only: a manifest never points outside the folder.
            names.extend(
                text.lines().filter(|l| !l.is_empty() && !l.contains(['/', '\\']) && *l != "..").map(String::from),
            );
        }
        names.push(MANIFEST.to_string());
        for n in names {
            let p = self.dir.join(&n);
            if p.is_file() {
                std::fs::remove_file(&p).with_context(|| format!("cannot remove {} of an earlier run", p.display()))?;
            }
        }
        if let Ok(rd) = std::fs::read_dir(&self.dir) {
            for e in rd.flatten() {
                if e.file_name().to_string_lossy().starts_with(PARTIAL) && e.path().is_dir() {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        Ok(())
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.partial);
        let _ = std::fs::remove_file(&self.lock);
    }
}

/// Whether process `pid` exists (on Linux, its /proc entry). Without /proc every lock counts as live.
fn alive(pid: u32) -> bool {
    let proc = Path::new("/proc");
    !proc.join("self").exists() || proc.join(pid.to_string()).exists()
}

/// Creates `lock` exclusively with this process's pid, taking over a stale one once.
fn take_lock(lock: &Path, dir: &Path) -> Result<()> {
    use std::io::Write;
    for _ in 0..2 {
        match std::fs::OpenOptions::new().write(true).create_new(true).open(lock) {
            Ok(mut f) => {
                writeln!(f, "{}", std::process::id()).with_context(|| format!("cannot write {}", lock.display()))?;
                return Ok(());
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                let text = std::fs::read_to_string(lock).unwrap_or_default();
                let busy = |who: &str| {
                    anyhow::anyhow!(
                        "the output folder {} is in use by another tacit run ({who}); wait for it to finish or \
                         give another --out (if no run is using it, remove {})",
                        dir.display(),
                        lock.display()
                    )
                };
                match text.trim().parse::<u32>() {
                    Ok(pid) if alive(pid) => return Err(busy(&format!("pid {pid}"))),
                    Ok(_) => {}
                    // Being written this instant by a run that has just created it.
                    Err(_) if fresh(lock) => return Err(busy("its lock is being taken")),
                    Err(_) => {}
                }
                // Stale: its run is gone.
                std::fs::remove_file(lock)
                    .or_else(|e| if e.kind() == std::io::ErrorKind::NotFound { Ok(()) } else { Err(e) })
                    .with_context(|| format!("cannot remove the stale lock {}", lock.display()))?;
            }
            Err(e) => return Err(e).with_context(|| format!("cannot create {}", lock.display())),
        }
    }
    bail!(
        "the output folder {} is in use by another tacit run (its lock {} keeps coming back)",
        dir.display(),
        lock.display()
    )
}

/// Whether `p` was modified within the last 5 s.
fn fresh(p: &Path) -> bool {
    std::fs::metadata(p)
        .and_then(|m| m.modified())
        .ok()
        .and_then(|t| t.elapsed().ok())
        .is_none_or(|age| age.as_secs() < 5)
}
