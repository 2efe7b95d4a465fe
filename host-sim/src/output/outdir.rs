//! A run's output folder: one run at a time, and every file in it from one run.
//!
//! [`OutDir::claim`] takes the folder for a run:
//! - it creates the folder and takes its lock, `.tacit.lock` (created exclusively, holding the
//!   run's pid). A lock whose process is gone (a run killed outright) is stale and is taken over;
//!   a live one refuses the run, naming the folder and the pid;
//! - it removes the partial folder a killed run left, and nothing else: the previous run's outputs
//!   stay until this run has something to put in their place;
//! - the run then writes into `.tacit-partial-<pid>/` inside the folder ([`OutDir::path`]).
//!
//! [`OutDir::begin`], once everything that can refuse the run has been checked, removes what the
//! previous run left (the files its manifest `.tacit-outputs` lists, the fixed names a run writes,
//! a `FAILED` marker). [`OutDir::commit`] moves the run's files into the folder and writes the
//! manifest. [`OutDir::fail`] of a run that began drops the partial files and writes `FAILED` with
//! the error; of one refused before it began ([`crate::exit::nothing_ran`]) it leaves
//! the folder as it was. A signal (SIGINT,
//! SIGTERM, SIGHUP; the CLI calls [`interrupt_all`]) ends every claimed folder as a failed run. So
//! the folder holds either one complete run, or a `FAILED` file and no outputs, or the previous
//! run's outputs when this one never started. The QEMU logs are written straight into the folder
//! (they are what explains a failed run) and are not removed.

use anyhow::{bail, Context, Result};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The lock file of a folder in use.
pub const LOCK: &str = ".tacit.lock";
/// The names of the files the last complete run wrote, one a line.
pub const MANIFEST: &str = ".tacit-outputs";
/// Written in place of the outputs when a run fails: the error.
pub const FAILED: &str = "FAILED";
const PARTIAL: &str = ".tacit-partial-";

/// Every name a `tacit run` writes, of any scenario kind: cleared before a run even without a
/// manifest (a folder written before manifests existed).
const RUN_FILES: [&str; 15] = [
    "trace.csv",
    "trace.parquet",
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
    /// [`Self::begin`] has removed the previous run's outputs.
    begun: std::cell::Cell<bool>,
}

/// A folder claimed now, for [`interrupt_all`].
struct Claimed {
    dir: PathBuf,
    partial: PathBuf,
    lock: PathBuf,
    /// A file in the partial folder that holds what the run has finished so far, kept on a signal.
    keep: Option<PathBuf>,
}

static CLAIMED: Mutex<Vec<Claimed>> = Mutex::new(Vec::new());

fn claimed() -> std::sync::MutexGuard<'static, Vec<Claimed>> {
    CLAIMED.lock().unwrap_or_else(|e| e.into_inner())
}

/// Ends every folder claimed now as a failed run (the process is about to exit on `why`, a signal):
/// each loses its partial files and the previous run's outputs, gets `FAILED` with `why`, and is
/// unlocked. Called from the CLI's signal thread.
pub fn interrupt_all(why: &str) {
    let all = std::mem::take(&mut *claimed());
    for Claimed { dir, partial, lock, keep } in all {
        let _ = clear_previous(&dir);
        let kept = keep.and_then(|k| {
            let to = dir.join(k.file_name()?);
            std::fs::rename(&k, &to).ok().map(|()| to)
        });
        // The run's own threads may still be writing into the partial folder: try a few times.
        for _ in 0..5 {
            if std::fs::remove_dir_all(&partial).is_ok() || !partial.exists() {
                break;
            }
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        let text = match &kept {
            Some(k) => format!(
                "This folder holds an incomplete run: it was stopped part-way; {} holds what it had finished.\n\
                 error: {why}\n",
                k.display()
            ),
            None => failed_text(why),
        };
        let _ = std::fs::write(dir.join(FAILED), text);
        if let Some(k) = kept.as_ref().and_then(|k| k.file_name()) {
            let _ = std::fs::write(dir.join(MANIFEST), format!("{}\n", k.to_string_lossy()));
        }
        let _ = std::fs::remove_file(&lock);
    }
}

fn failed_text(why: &str) -> String {
    format!("This folder holds no complete run: the last run into it failed.\nerror: {why}\n")
}

impl OutDir {
    /// Takes `dir` for one run: creates it, locks it, removes a killed run's partial folder and
    /// makes the partial folder the run writes into. The previous run's outputs stay until
    /// [`Self::commit`] or [`Self::fail`] of a run that started.
    pub fn claim(dir: &Path) -> Result<OutDir> {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let lock = dir.join(LOCK);
        take_lock(&lock, dir)?;
        let out = OutDir {
            dir: dir.to_path_buf(),
            partial: dir.join(format!("{PARTIAL}{}", std::process::id())),
            lock,
            begun: std::cell::Cell::new(false),
        };
        remove_partials(dir);
        std::fs::create_dir(&out.partial).with_context(|| format!("cannot create {}", out.partial.display()))?;
        claimed().push(Claimed {
            dir: out.dir.clone(),
            partial: out.partial.clone(),
            lock: out.lock.clone(),
            keep: None,
        });
        Ok(out)
    }

    /// Names `file` (in [`Self::path`]) as what the run has finished so far: a signal moves it
    /// into the folder beside `FAILED` instead of removing it.
    pub fn keep_on_interrupt(&self, file: &Path) {
        if let Some(c) = claimed().iter_mut().find(|c| c.partial == self.partial) {
            c.keep = Some(file.to_path_buf());
        }
    }

    /// The run starts: the previous run's outputs are removed now (once), so that a run killed
    /// outright from here on (SIGKILL, which nothing can catch) leaves no earlier run's files
    /// looking like its own. Everything that can refuse the run is checked before this.
    pub fn begin(&self) -> Result<()> {
        if !self.begun.replace(true) {
            clear_previous(&self.dir)?;
        }
        Ok(())
    }

    /// [`Self::commit`] of `r`'s files, or [`Self::fail`] with its error (returned).
    pub fn finish(self, r: Result<Vec<PathBuf>>) -> Result<Vec<PathBuf>> {
        match r {
            Ok(files) => self.commit(&files),
            Err(e) => {
                self.fail(&e);
                Err(e)
            }
        }
    }

    /// Commits `files` (what a run that stopped part-way had finished) and writes `FAILED` with
    /// `err` beside them, saying the outputs are incomplete.
    pub fn commit_incomplete(self, files: &[PathBuf], err: &anyhow::Error) -> Result<Vec<PathBuf>> {
        let dir = self.dir.clone();
        let moved = self.commit(files)?;
        let p = dir.join(FAILED);
        std::fs::write(
            &p,
            format!(
                "This folder holds an incomplete run: it stopped part-way, and the files beside this one hold \
                 what it had finished.\nerror: {err:#}\n"
            ),
        )
        .with_context(|| format!("cannot write {}", p.display()))?;
        Ok(moved)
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
        if let Err(e) = self.begin() {
            self.fail(&e);
            return Err(e);
        }
        let mut moved = Vec::with_capacity(files.len());
        let mut names = String::new();
        for f in files {
            let Some(name) = f.file_name() else { continue };
            let to = self.dir.join(name);
            if f.starts_with(&self.partial) && f.is_dir() && to.is_dir() && !to.is_symlink() {
                // A folder of outputs (the report's figures/) replaces the one of the same name.
                let _ = std::fs::remove_dir_all(&to);
            }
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

    /// Ends a failed run: one refused before it started
    /// ([`crate::exit::nothing_ran`]) leaves the folder as it was; any other removes the
    /// previous run's outputs and its own partial files and writes `FAILED` with `err`. Either way
    /// the folder is released.
    pub fn fail(self, err: &anyhow::Error) {
        let _ = std::fs::remove_dir_all(&self.partial);
        if !self.begun.get() && crate::exit::nothing_ran(err) {
            return;
        }
        let _ = self.begin();
        let _ = std::fs::write(self.dir.join(FAILED), failed_text(&format!("{err:#}")));
    }
}

/// Removes what an earlier run left in `dir` (locked, so no other run is writing here): the files
/// and folders its manifest lists, the fixed names a run writes, `FAILED` and the manifest.
fn clear_previous(dir: &Path) -> Result<()> {
    let fixed = RUN_FILES.iter().map(|s| s.to_string()).chain([FAILED.to_string(), MANIFEST.to_string()]);
    let mut listed = Vec::new();
    if let Ok(text) = std::fs::read_to_string(dir.join(MANIFEST)) {
        // Plain names only: a manifest never points outside the folder.
        listed.extend(
            text.lines()
                .filter(|l| !l.is_empty() && !l.contains(['/', '\\']) && *l != ".." && *l != ".")
                .map(String::from),
        );
    }
    for n in fixed.chain(listed) {
        let p = dir.join(&n);
        let removed = if p.is_dir() && !p.is_symlink() {
            std::fs::remove_dir_all(&p)
        } else if p.symlink_metadata().is_ok() {
            std::fs::remove_file(&p)
        } else {
            continue;
        };
        removed.with_context(|| format!("cannot remove {} of an earlier run", p.display()))?;
    }
    Ok(())
}

/// Removes the partial folders that killed runs left in `dir`.
fn remove_partials(dir: &Path) {
    if let Ok(rd) = std::fs::read_dir(dir) {
        for e in rd.flatten() {
            if e.file_name().to_string_lossy().starts_with(PARTIAL) && e.path().is_dir() {
                let _ = std::fs::remove_dir_all(e.path());
            }
        }
    }
}

impl Drop for OutDir {
    fn drop(&mut self) {
        claimed().retain(|c| c.partial != self.partial);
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
