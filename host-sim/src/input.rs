//! What every scenario loader shares, below all of them: the typed refusal [`ScenarioError`] (the
//! key and the reason), reading a file within its size limit, number formatting and range checks,
//! and the `[sim]` table.

use serde::Deserialize;
use std::io::Read;
use std::path::{Path, PathBuf};

/// A refused scenario: the key and the reason.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    /// The file could not be read (the OS error is part of the message, not a separate cause, so
    /// that it is printed once).
    #[error("cannot read {path}: {err}")]
    Io { path: String, err: std::io::Error },
    #[error("{path}: larger than {} MiB; a scenario file is a few kilobytes of TOML", MAX_SCENARIO_BYTES >> 20)]
    TooLarge { path: String },
    #[error("{path}: {message}")]
    Parse { path: String, message: String },
    #[error("{path}: `{key}` {reason}")]
    Invalid { path: String, key: String, reason: String },
    /// TOML's own refusal of one key (an unknown field, a value of the wrong type), worded as TOML
    /// words it, with the dotted key it was found at.
    #[error("{path}: {message}")]
    Key { path: String, key: String, message: String },
}

impl ScenarioError {
    /// The offending key, when the error is about one.
    pub fn key(&self) -> Option<&str> {
        match self {
            ScenarioError::Invalid { key, .. } | ScenarioError::Key { key, .. } => Some(key),
            _ => None,
        }
    }
}

/// The largest scenario file a loader reads (1 MiB); the shipped ones are a few kilobytes.
pub const MAX_SCENARIO_BYTES: u64 = 1 << 20;

/// Reads a scenario file as text, refusing one larger than [`MAX_SCENARIO_BYTES`] (`/dev/zero`, a
/// trace given by mistake) before it fills memory.
pub fn read_text(path: &Path) -> Result<String, ScenarioError> {
    let p = path.display().to_string();
    let io = |err| ScenarioError::Io { path: p.clone(), err };
    let mut bytes = Vec::new();
    std::fs::File::open(path).map_err(io)?.take(MAX_SCENARIO_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 > MAX_SCENARIO_BYTES {
        return Err(ScenarioError::TooLarge { path: p });
    }
    String::from_utf8(bytes).map_err(|e| ScenarioError::Parse {
        path: p.clone(),
        message: format!("not UTF-8 text (invalid byte at offset {})", e.utf8_error().valid_up_to()),
    })
}

/// A controller's refusal as the loader words it after the file's own key: the rule alone, without
/// the controller's key (`must be > 0`), since the loader names the key with its table path.
pub fn refusal_reason(e: &tacit_controllers::ConfigError) -> String {
    let full = e.to_string();
    let prefix = format!("`{}` ", e.param);
    full.strip_prefix(&prefix).unwrap_or(&full).to_string()
}

/// A number for a message: plain when it is of an everyday size, else in exponent form, so that
/// 1e-320 does not print as hundreds of digits.
pub fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-4..1e9).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

/// Refuses `v` at `key` unless it is finite and lies in [lo, hi] (`unit` after the numbers).
pub(crate) fn in_range(origin: &str, key: &str, v: f64, lo: f64, hi: f64, unit: &str) -> Result<(), ScenarioError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        return Ok(());
    }
    let u = if unit.is_empty() { String::new() } else { format!(" {unit}") };
    Err(invalid(origin, key, format!("is {}{u}; it must lie in [{}, {}]{u}", num(v), num(lo), num(hi))))
}

/// `[sim]`: how the simulator runs.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimSection {
    /// Control rate of both controllers (Hz); the plant is sampled and commanded at this rate.
    pub control_rate_hz: f64,
    /// Simulated time (s).
    pub duration_s: f64,
    /// RK4 substeps per control period.
    pub substeps: u32,
    /// Ticks a robot reuses its last sensor frame when none arrives, before it brakes to zero and
    /// reports `LinkLost` (sent in each `Configure` frame).
    #[serde(default = "default_hold_ticks")]
    pub hold_ticks: u16,
}

fn default_hold_ticks() -> u16 {
    20
}

impl SimSection {
    /// Refuses a rate outside [1, 1e6] Hz, a duration shorter than one control period (a run with
    /// no tick), more than 2³² ticks, or substeps outside [1, 1000], naming the key.
    pub fn validate(&self, origin: &str) -> Result<(), ScenarioError> {
        let bad = |key: &str, reason: String| Err(invalid(origin, key, reason));
        if !(self.control_rate_hz.is_finite() && (1.0..=1.0e6).contains(&self.control_rate_hz)) {
            return bad("sim.control_rate_hz", format!("is {}; it must lie in [1, 1e6] Hz", self.control_rate_hz));
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return bad("sim.duration_s", format!("is {}; it must be > 0", num(self.duration_s)));
        }
        if self.duration_s * self.control_rate_hz < 1.0 {
            return bad(
                "sim.duration_s",
                format!(
                    "is {} s, shorter than one control period (1/{} Hz = {} s): the run would have no tick",
                    num(self.duration_s),
                    self.control_rate_hz,
                    num(1.0 / self.control_rate_hz)
                ),
            );
        }
        if (self.duration_s * self.control_rate_hz).round() > u32::MAX as f64 {
            return bad("sim.duration_s", "gives more than 2^32 control ticks".into());
        }
        if !(1..=1000).contains(&self.substeps) {
            return bad("sim.substeps", format!("is {}; it must lie in [1, 1000]", self.substeps));
        }
        Ok(())
    }
}

/// Parses TOML into `T`; the error carries toml's own message, which names the key.
/// A refusal about one key (an unknown field, a wrong type) names it in [`ScenarioError::Key`].
pub(crate) fn parse_toml<T: serde::de::DeserializeOwned>(text: &str, origin: &str) -> Result<T, ScenarioError> {
    let parse = |e: toml::de::Error| ScenarioError::Parse {
        path: origin.to_string(),
        message: e.to_string().trim_end().to_string(),
    };
    let de = toml::Deserializer::parse(text).map_err(parse)?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let key = e.path().to_string();
        let message = e.inner().to_string().trim_end().to_string();
        let top = key == "." || key.is_empty();
        // An unknown field's path may stop at its table: the field's own key is the one to name.
        let key = match unknown_field_key(text, &message) {
            Some(k) if top || k.starts_with(&format!("{key}.")) => k,
            _ if top => return ScenarioError::Parse { path: origin.to_string(), message },
            _ => key,
        };
        ScenarioError::Key { path: origin.to_string(), key, message }
    })
}

/// The dotted key of toml's "unknown field `x`" when serde's path was lost (a table read through a
/// visitor of its own, as Scenario A's `[leader]`): the one key of the document named `x`.
fn unknown_field_key(text: &str, message: &str) -> Option<String> {
    let (_, rest) = message.split_once("unknown field `")?;
    let (field, _) = rest.split_once('`')?;
    fn find(prefix: &str, t: &toml::Table, field: &str, out: &mut Vec<String>) {
        for (k, v) in t {
            let here = if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") };
            if k == field {
                out.push(here.clone());
            }
            if let toml::Value::Table(inner) = v {
                find(&here, inner, field, out);
            }
        }
    }
    let table: toml::Table = text.parse().ok()?;
    let mut found = Vec::new();
    find("", &table, field, &mut found);
    (found.len() == 1).then(|| found.remove(0))
}

/// A refusal naming `key`.
pub(crate) fn invalid(origin: &str, key: &str, reason: String) -> ScenarioError {
    ScenarioError::Invalid { path: origin.to_string(), key: key.to_string(), reason }
}

mod shipped {
    include!(concat!(env!("OUT_DIR"), "/shipped.rs"));
}

/// The shipped scenario files, built into the binary: (path under `scenarios/`, text).
pub fn shipped_scenarios() -> &'static [(&'static str, &'static str)] {
    shipped::SHIPPED
}

/// The source checkout this binary was built from, while it is still there (and not
/// `TACIT_IGNORE_CHECKOUT=1`, which makes a binary behave as an installed one whose checkout is gone).
pub fn checkout_dir() -> Option<PathBuf> {
    if std::env::var_os("TACIT_IGNORE_CHECKOUT").is_some_and(|v| v == "1") {
        return None;
    }
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    p.join("scenarios").is_dir().then_some(p)
}

/// Where the shipped scenarios are read from: `$TACIT_SCENARIO_DIR`; else the checkout's
/// `scenarios/`; else (an installed binary, its checkout gone) the built-in copy, unpacked into
/// `$XDG_DATA_HOME/tacit-<version>/scenarios` (by default `~/.local/share/…`) by [`scenario_dir`].
/// When that cannot be done, the folder it would be (which then holds no scenario: nothing else is
/// ever run in its place) after a warning; [`scenario_dir`] gives the error instead.
pub fn default_scenario_dir() -> PathBuf {
    match scenario_dir() {
        Ok(d) => d,
        Err(e) => {
            eprintln!("warning: {e}");
            data_dir().unwrap_or_else(|_| PathBuf::from("tacit-scenarios-unavailable"))
        }
    }
}

/// Why the built-in scenarios could not be unpacked: the path and the OS error.
#[derive(Debug, thiserror::Error)]
#[error(
    "cannot unpack the built-in scenarios: {path}: {err} (set XDG_DATA_HOME, or TACIT_SCENARIO_DIR, to a writable \
     folder)"
)]
pub struct UnpackError {
    pub path: PathBuf,
    pub err: std::io::Error,
}

/// [`default_scenario_dir`], or the error that kept it from unpacking the built-in scenarios.
pub fn scenario_dir() -> Result<PathBuf, UnpackError> {
    if let Some(d) = std::env::var_os("TACIT_SCENARIO_DIR") {
        return Ok(PathBuf::from(d));
    }
    if let Some(c) = checkout_dir() {
        return Ok(c.join("scenarios"));
    }
    unpack_shipped()
}

/// `$XDG_DATA_HOME/tacit-<version>/scenarios` (or `~/.local/share/…`).
fn data_dir() -> Result<PathBuf, UnpackError> {
    let base = match std::env::var_os("XDG_DATA_HOME").filter(|v| !v.is_empty()) {
        Some(d) => PathBuf::from(d),
        None => match std::env::var_os("HOME") {
            Some(h) => PathBuf::from(h).join(".local/share"),
            None => {
                return Err(UnpackError {
                    path: PathBuf::from("$HOME"),
                    err: std::io::Error::other("neither XDG_DATA_HOME nor HOME is set"),
                })
            }
        },
    };
    Ok(base.join(format!("tacit-{}", env!("CARGO_PKG_VERSION"))).join("scenarios"))
}

/// Writes the built-in scenarios into the data folder and returns it. A file that is missing is
/// written; one that differs from the built-in text (an edit) is first moved aside to
/// `<file>.edited` (or `.edited-2`, …), said on stderr, so that an edit is never lost and a name
/// always runs what was shipped.
fn unpack_shipped() -> Result<PathBuf, UnpackError> {
    let dir = data_dir()?;
    fn at(path: &Path) -> impl FnOnce(std::io::Error) -> UnpackError + '_ {
        move |err| UnpackError { path: path.to_path_buf(), err }
    }
    let mut wrote = 0;
    for (rel, text) in shipped_scenarios() {
        let p = dir.join(rel);
        match std::fs::read(&p) {
            Ok(t) if t == text.as_bytes() => continue,
            Ok(_) => {
                let aside = (1..)
                    .map(|i| {
                        let suffix = if i == 1 { "edited".to_string() } else { format!("edited-{i}") };
                        p.with_extension(format!("toml.{suffix}"))
                    })
                    .find(|q| !q.exists())
                    .unwrap_or_else(|| p.with_extension("toml.edited"));
                std::fs::rename(&p, &aside).map_err(at(&p))?;
                eprintln!(
                    "note: {} differed from the built-in scenario; your version is kept as {}",
                    p.display(),
                    aside.display()
                );
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(at(&p)(e)),
        }
        if let Some(parent) = p.parent() {
            std::fs::create_dir_all(parent).map_err(at(parent))?;
        }
        std::fs::write(&p, text).map_err(at(&p))?;
        wrote += 1;
    }
    if wrote > 0 {
        eprintln!("note: unpacked {wrote} built-in scenario files into {}", dir.display());
    }
    Ok(dir)
}

/// The shipped scenario a name stands for ("a5-closed-loop-backward-pos", "mobile/a5-….toml" or
/// "scenarios/mobile/a5-….toml"): its path under `scenarios/`.
fn shipped_name(arg: &Path) -> Option<&'static str> {
    let wanted = arg.to_string_lossy().replace('\\', "/");
    let wanted = wanted.strip_prefix("scenarios/").unwrap_or(&wanted);
    let stem = wanted.strip_suffix(".toml").unwrap_or(wanted);
    shipped_scenarios()
        .iter()
        .find(|(rel, _)| {
            let rel_stem = rel.strip_suffix(".toml").unwrap_or(rel);
            *rel == wanted || rel_stem == stem || rel_stem.rsplit('/').next() == Some(stem)
        })
        .map(|(rel, _)| *rel)
}

/// The shipped scenario names nearest `arg` (by edit distance of the stems), best first.
pub fn nearest_names(arg: &Path) -> Vec<&'static str> {
    let stem = arg.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
    let mut scored: Vec<(usize, &'static str)> = shipped_scenarios()
        .iter()
        .filter_map(|(rel, _)| {
            let name = rel.rsplit('/').next()?.strip_suffix(".toml")?;
            Some((strsim::levenshtein(&stem, name), name))
        })
        .filter(|(d, name)| *d <= (name.len() / 3).max(2))
        .collect();
    scored.sort();
    scored.into_iter().take(3).map(|(_, n)| n).collect()
}

/// A scenario named on the command line: the path if it exists, else a shipped scenario of that
/// name in [`scenario_dir`]. A name that is neither is refused, with the nearest shipped names.
pub fn resolve_scenario(arg: &Path) -> Result<PathBuf, ScenarioError> {
    if arg.exists() {
        return Ok(arg.to_path_buf());
    }
    let missing = |message: String| ScenarioError::Parse { path: arg.display().to_string(), message };
    if let Some(rel) = shipped_name(arg) {
        let dir = scenario_dir().map_err(|e| missing(format!("not a file here, and {e}")))?;
        return Ok(dir.join(rel));
    }
    let near = nearest_names(arg);
    let hint = if near.is_empty() {
        String::new()
    } else {
        let quoted: Vec<String> = near.iter().map(|n| format!("`{n}`")).collect();
        format!("; did you mean {}?", quoted.join(" or "))
    };
    Err(missing(format!("no such file, and no shipped scenario of that name{hint} (`tacit list` names them)")))
}

/// Every `.toml` under `dir`, sorted.
pub fn scenario_files(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        let Ok(rd) = std::fs::read_dir(&d) else { continue };
        for e in rd.flatten() {
            let p = e.path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "toml") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}
