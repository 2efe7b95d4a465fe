//! `tacit sweep`: a parameter study over any scenario file.
//!
//! A parameter is a dotted key of the scenario's TOML (`follower.k_f_mps`, `leader.eigenvalues_per_s.0`)
//! with a grid of values. The study runs the cartesian product of the grids, in parallel (rayon), each
//! point through the same loader as `tacit run`, so a value the loader refuses is refused here, by key.
//! Points are numbered in row-major order (the last parameter varies fastest); shard `i/N` runs the
//! points whose index is `i − 1` modulo `N`, and [`merge`] joins the shards' CSV files again.
//!
//! Every run is deterministic; a `[faults]` table's seed is set to the study's seed.

mod evaluate;
mod files;

pub use evaluate::*;
pub use files::*;

use anyhow::{anyhow, bail, Context, Result};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// One swept key and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Param {
    pub key: String,
    pub values: Vec<f64>,
}

/// The most points a study holds, all grids multiplied: refused above it before anything is
/// allocated or run (every point is validated, then run, and gets a row).
pub const MAX_POINTS: usize = 100_000;

/// The grammar of `--param`, for error messages.
pub const PARAM_SYNTAX: &str = "KEY=a..b:n (n values from a to b), KEY=a..b:n:log (geometric), or KEY=v1,v2,…";

impl std::str::FromStr for Param {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        let (key, spec) = s.split_once('=').ok_or_else(|| format!("`{s}`: expected {PARAM_SYNTAX}"))?;
        let key = key.trim();
        if key.is_empty() || key.split('.').any(str::is_empty) {
            return Err(format!("`{s}`: the key must be a dotted TOML path such as follower.k_f_mps"));
        }
        let num = |t: &str| -> Result<f64, String> {
            let v: f64 = t.trim().parse().map_err(|_| format!("`{s}`: `{}` is not a number", t.trim()))?;
            if !v.is_finite() {
                Err(format!("`{s}`: {v} is not finite"))
            } else if v != 0.0 && v.abs() < f64::from(f32::MIN_POSITIVE) {
                // The controllers' parameters are f32: a value this small is 0 (or a subnormal) there.
                Err(format!(
                    "`{s}`: {} is below {} in magnitude, which the controllers' single-precision parameters cannot \
                     hold (it would become 0); give 0 or a larger value",
                    crate::input::num(v),
                    crate::input::num(f64::from(f32::MIN_POSITIVE))
                ))
            } else {
                Ok(v)
            }
        };
        let values = if let Some((a, rest)) = spec.split_once("..") {
            let mut parts = rest.split(':');
            let b = num(parts.next().unwrap_or(""))?;
            let n_text = parts.next().ok_or_else(|| format!("`{s}`: missing the count, expected {PARAM_SYNTAX}"))?;
            let n: usize =
                n_text.trim().parse().map_err(|_| format!("`{s}`: the count `{n_text}` is not a positive integer"))?;
            let log = match parts.next() {
                None => false,
                Some("log") => true,
                Some(o) => return Err(format!("`{s}`: unknown grid `{o}`; the only option is `log`")),
            };
            if parts.next().is_some() {
                return Err(format!("`{s}`: expected {PARAM_SYNTAX}"));
            }
            let a = num(a)?;
            if n == 0 {
                return Err(format!("`{s}`: the count must be at least 1"));
            }
            if n > MAX_POINTS {
                return Err(format!("`{s}`: {n} points; a sweep holds at most 100,000 points in all"));
            }
            if log && (a <= 0.0 || b <= 0.0) {
                return Err(format!("`{s}`: a geometric grid needs a > 0 and b > 0"));
            }
            (0..n)
                .map(|i| {
                    let f = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
                    if log {
                        a * (b / a).powf(f)
                    } else {
                        a + (b - a) * f
                    }
                })
                .collect()
        } else {
            if spec.split(',').count() > MAX_POINTS {
                return Err(format!("`{s}`: more than 100,000 values; a sweep holds at most 100,000 points in all"));
            }
            spec.split(',').map(num).collect::<Result<Vec<f64>, String>>()?
        };
        Ok(Param { key: key.to_string(), values })
    }
}

/// Shard `index + 1` of `count`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    pub index: usize,
    pub count: usize,
}

impl Shard {
    pub const ALL: Shard = Shard { index: 0, count: 1 };

    pub fn contains(&self, point: usize) -> bool {
        point % self.count == self.index
    }
}

impl Shard {
    /// The shard a batch scheduler's array task is, from its environment (`get` reads a variable):
    /// `TACIT_SHARD=i/N`; Slurm's `SLURM_ARRAY_TASK_ID` with `SLURM_ARRAY_TASK_COUNT` (and
    /// `SLURM_ARRAY_TASK_MIN`, `SLURM_ARRAY_TASK_STEP` when the array does not start at 1 or steps);
    /// Grid Engine's `SGE_TASK_ID` with `SGE_TASK_FIRST`, `SGE_TASK_LAST` and `SGE_TASK_STEPSIZE`.
    pub fn from_env_with(get: impl Fn(&str) -> Option<String>) -> Result<Shard, String> {
        let num = |name: &str| -> Result<Option<i64>, String> {
            match get(name) {
                None => Ok(None),
                Some(v) if v.trim().is_empty() || v.trim() == "undefined" => Ok(None),
                Some(v) => v.trim().parse().map(Some).map_err(|_| format!("{name}={v}: not a whole number")),
            }
        };
        let array = |id: i64, first: i64, step: i64, count: i64, names: &str| -> Result<Shard, String> {
            if step < 1 || count < 1 {
                return Err(format!("{names}: a step of {step} and a count of {count} make no array"));
            }
            let offset = id - first;
            if offset < 0 || offset % step != 0 || offset / step >= count {
                return Err(format!(
                    "{names}: task {id} is not one of the {count} tasks from {first} in steps of {step}"
                ));
            }
            Ok(Shard { index: (offset / step) as usize, count: count as usize })
        };
        if let Some(v) = get("TACIT_SHARD") {
            return v.parse().map_err(|e| format!("TACIT_SHARD={e}"));
        }
        if let Some(id) = num("SLURM_ARRAY_TASK_ID")? {
            let names = "Slurm's SLURM_ARRAY_TASK_*";
            let first = num("SLURM_ARRAY_TASK_MIN")?.unwrap_or(1);
            let step = num("SLURM_ARRAY_TASK_STEP")?.unwrap_or(1);
            let count = match num("SLURM_ARRAY_TASK_COUNT")? {
                Some(c) => c,
                None => match num("SLURM_ARRAY_TASK_MAX")? {
                    Some(max) => (max - first) / step.max(1) + 1,
                    None => return Err(format!("{names}: SLURM_ARRAY_TASK_ID is set but neither COUNT nor MAX")),
                },
            };
            return array(id, first, step, count, names);
        }
        if let Some(id) = num("SGE_TASK_ID")? {
            let names = "Grid Engine's SGE_TASK_*";
            let first = num("SGE_TASK_FIRST")?.unwrap_or(1);
            let step = num("SGE_TASK_STEPSIZE")?.unwrap_or(1);
            let Some(last) = num("SGE_TASK_LAST")? else {
                return Err(format!("{names}: SGE_TASK_ID is set but not SGE_TASK_LAST"));
            };
            return array(id, first, step, (last - first) / step.max(1) + 1, names);
        }
        Err("--shard env: no array task in the environment (set TACIT_SHARD=i/N, or run as a Slurm or \
             Grid Engine array task)"
            .into())
    }
}

impl std::str::FromStr for Shard {
    type Err = String;
    /// `i/N`, or `env`: the batch scheduler's array task ([`Shard::from_env_with`]).
    fn from_str(s: &str) -> Result<Self, String> {
        if s.trim() == "env" {
            return Shard::from_env_with(|k| std::env::var(k).ok());
        }
        let bad = || format!("`{s}`: expected i/N with 1 ≤ i ≤ N, e.g. 2/8");
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let i: usize = i.trim().parse().map_err(|_| bad())?;
        let n: usize = n.trim().parse().map_err(|_| bad())?;
        if n == 0 || i == 0 || i > n {
            return Err(bad());
        }
        Ok(Shard { index: i - 1, count: n })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index + 1, self.count)
    }
}

/// What a study is: the scenario text, the grids and the seed. Shards of one study share it exactly.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    /// The scenario file, as given.
    pub scenario: String,
    /// Its text at the time of the study (so that a merge of shards run elsewhere can be checked).
    pub text: String,
    pub params: Vec<Param>,
    pub seed: u64,
}

impl Spec {
    pub fn new(scenario: &Path, params: Vec<Param>, seed: u64) -> Result<Spec> {
        let text = crate::input::read_text(scenario)?;
        Spec::from_text(&scenario.display().to_string(), text, params, seed)
    }

    /// A study of scenario `text`; the first point is checked before anything runs.
    pub fn from_text(scenario: &str, text: String, params: Vec<Param>, seed: u64) -> Result<Spec> {
        if params.is_empty() {
            bail!("nothing to sweep: give at least one --param {PARAM_SYNTAX}");
        }
        for (i, p) in params.iter().enumerate() {
            if params[..i].iter().any(|q| q.key == p.key) {
                bail!("--param {} is given twice", p.key);
            }
        }
        let total =
            params.iter().try_fold(1usize, |acc, p| acc.checked_mul(p.values.len()).filter(|t| *t <= MAX_POINTS));
        if total.is_none() {
            let sizes: Vec<String> = params.iter().map(|p| p.values.len().to_string()).collect();
            bail!(
                "the grid has {} points; a sweep holds at most 100,000 points in all (split the study, e.g. by a coarser grid)",
                sizes.join(" × ")
            );
        }
        // The kind first: a misspelt one is named as such, and a kind a sweep cannot run is refused.
        let kind = crate::dispatch::Kind::of(&text, scenario)?;
        if kind.sweep_metrics().is_empty() {
            bail!(
                "{scenario}: `tacit sweep` runs Scenario A, B1, B2 and B3 files; this one is a {} file",
                kind.describe()
            )
        }
        let spec = Spec { scenario: scenario.to_string(), text, params, seed };
        let table: toml::Table = spec.text.parse().map_err(|e| anyhow!("{}: not valid TOML: {e}", spec.scenario))?;
        for p in &spec.params {
            let mut t = table.clone();
            set_key(&mut t, &p.key, p.values[0]).with_context(|| format!("--param {}", p.key))?;
        }
        // Every point through the loader before anything runs, so a refused value stops the study here.
        for i in 0..spec.total() {
            let origin = format!("{} at {}", spec.scenario, spec.describe(i));
            validate(&spec.point_text(i)?, &origin)?;
        }
        Ok(spec)
    }

    /// Number of points in the grid.
    pub fn total(&self) -> usize {
        self.params.iter().map(|p| p.values.len()).product()
    }

    /// The parameter values of point `index` (row-major, the last parameter fastest).
    pub fn point(&self, mut index: usize) -> Vec<f64> {
        let mut v = vec![0.0; self.params.len()];
        for (slot, p) in v.iter_mut().zip(&self.params).rev() {
            let n = p.values.len();
            *slot = p.values[index % n];
            index /= n;
        }
        v
    }

    /// `key = value, …` of point `index`.
    pub fn describe(&self, index: usize) -> String {
        self.params
            .iter()
            .zip(self.point(index))
            .map(|(p, v)| format!("{} = {}", p.key, crate::input::num(v)))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The scenario text of point `index`.
    pub fn point_text(&self, index: usize) -> Result<String> {
        let mut t: toml::Table = self.text.parse().map_err(|e| anyhow!("{}: not valid TOML: {e}", self.scenario))?;
        for (p, v) in self.params.iter().zip(self.point(index)) {
            set_key(&mut t, &p.key, v)?;
        }
        if let Some(toml::Value::Table(f)) = t.get_mut("faults") {
            f.insert("seed".into(), toml::Value::Integer(self.seed as i64));
        }
        toml::to_string(&t).map_err(|e| anyhow!("cannot write the swept scenario: {e}"))
    }
}

/// Sets the existing number at dotted `key` (array elements by index) to `v`. An integer stays an
/// integer, so `v` must then be whole.
pub fn set_key(table: &mut toml::Table, key: &str, v: f64) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    let top = keys_of(table);
    let mut cur: &mut toml::Value = table
        .get_mut(parts[0])
        .ok_or_else(|| anyhow!("no key `{}` in the scenario (top-level keys: {top})", parts[0]))?;
    let mut path = parts[0].to_string();
    for part in &parts[1..] {
        cur = match cur {
            toml::Value::Table(t) => {
                let listing = keys_of(t);
                t.get_mut(*part).ok_or_else(|| anyhow!("no key `{part}` under `{path}` (it has: {listing})"))?
            }
            toml::Value::Array(a) => {
                let len = a.len();
                let i: usize = part.parse().map_err(|_| anyhow!("`{path}` is an array; index it by number"))?;
                a.get_mut(i).ok_or_else(|| anyhow!("`{path}` has {len} elements; there is no element {i}"))?
            }
            _ => bail!("`{path}` is a value, not a table"),
        };
        path = format!("{path}.{part}");
    }
    match cur {
        toml::Value::Float(f) => *f = v,
        toml::Value::Integer(i) => {
            if v.fract() != 0.0 || v.abs() > 9.0e15 {
                bail!("`{path}` is an integer; {v} is not");
            }
            *i = v as i64;
        }
        other => bail!("`{path}` is a {}, not a number", other.type_str()),
    }
    Ok(())
}

fn keys_of(t: &toml::Table) -> String {
    t.keys().cloned().collect::<Vec<_>>().join(", ")
}

/// One point of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    pub index: usize,
    pub values: Vec<f64>,
    /// The outcome, or why the point could not run (a refused value, a link error).
    pub outcome: Result<Outcome, String>,
}

/// Runs the points of `shard` in parallel, calling `tick` after each.
pub fn run(spec: &Spec, shard: Shard, tick: impl Fn() + Sync) -> Vec<Row> {
    run_each(spec, shard, |_| tick())
}

/// [`run`], handing each point's row to `done` as it finishes (in the order they finish).
pub fn run_each(spec: &Spec, shard: Shard, done: impl Fn(&Row) + Sync) -> Vec<Row> {
    let points: Vec<usize> = (0..spec.total()).filter(|i| shard.contains(*i)).collect();
    let mut rows: Vec<Row> = points
        .par_iter()
        .map(|&index| {
            let outcome = spec
                .point_text(index)
                .and_then(|t| evaluate(&t, &format!("{} point {index}", spec.scenario)))
                .map_err(|e| format!("{e:#}"));
            let row = Row { index, values: spec.point(index), outcome };
            done(&row);
            row
        })
        .collect();
    rows.sort_by_key(|r| r.index);
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_grids() {
        let p: Param = "follower.k_f_mps=0.1..0.5:5".parse().unwrap();
        assert_eq!(p.key, "follower.k_f_mps");
        assert_eq!(p.values.len(), 5);
        assert!((p.values[1] - 0.2).abs() < 1e-12 && (p.values[4] - 0.5).abs() < 1e-12);
        let g: Param = "sim.control_rate_hz=1000..100000:3:log".parse().unwrap();
        assert!((g.values[1] - 10000.0).abs() < 1e-6, "{:?}", g.values);
        let l: Param = "a.b=1,2.5,-3".parse().unwrap();
        assert_eq!(l.values, vec![1.0, 2.5, -3.0]);
        let one: Param = "a=2..9:1".parse().unwrap();
        assert_eq!(one.values, vec![2.0]);
        for bad in ["k", "=1", "a..b=1", "a=1..2", "a=1..2:0", "a=x..2:3", "a=0..2:3:log", "a=1..2:3:cubic", "a=nan"] {
            assert!(bad.parse::<Param>().is_err(), "{bad} was accepted");
        }
    }

    #[test]
    fn parses_shards() {
        assert_eq!("2/8".parse::<Shard>().unwrap(), Shard { index: 1, count: 8 });
        for bad in ["0/4", "5/4", "1/0", "x/2", "3"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let s: Shard = "3/4".parse().unwrap();
        let mine: Vec<usize> = (0..12).filter(|i| s.contains(*i)).collect();
        assert_eq!(mine, vec![2, 6, 10]);
    }

    #[test]
    fn sets_keys_and_refuses_unknown_ones() {
        let mut t: toml::Table = "[a]\nx = 1.0\nn = 3\nv = [1.0, 2.0]\ns = \"hi\"\n".parse().unwrap();
        set_key(&mut t, "a.x", 2.5).unwrap();
        set_key(&mut t, "a.n", 4.0).unwrap();
        set_key(&mut t, "a.v.1", -1.0).unwrap();
        assert_eq!(t["a"]["x"].as_float(), Some(2.5));
        assert_eq!(t["a"]["n"].as_integer(), Some(4));
        assert_eq!(t["a"]["v"][1].as_float(), Some(-1.0));
        let e = set_key(&mut t, "a.y", 1.0).unwrap_err().to_string();
        assert!(e.contains("no key `y` under `a`") && e.contains("x"), "{e}");
        assert!(set_key(&mut t, "a.n", 1.5).unwrap_err().to_string().contains("integer"));
        assert!(set_key(&mut t, "a.v.5", 1.0).unwrap_err().to_string().contains("2 elements"));
        assert!(set_key(&mut t, "a.s", 1.0).unwrap_err().to_string().contains("string"));
        assert!(set_key(&mut t, "b", 1.0).unwrap_err().to_string().contains("top-level"));
    }

    #[test]
    fn points_are_row_major() {
        let spec = Spec {
            scenario: "s".into(),
            text: String::new(),
            params: vec![
                Param { key: "a".into(), values: vec![1.0, 2.0] },
                Param { key: "b".into(), values: vec![10.0, 20.0, 30.0] },
            ],
            seed: 1,
        };
        assert_eq!(spec.total(), 6);
        assert_eq!(spec.point(0), vec![1.0, 10.0]);
        assert_eq!(spec.point(2), vec![1.0, 30.0]);
        assert_eq!(spec.point(3), vec![2.0, 10.0]);
        assert_eq!(spec.point(5), vec![2.0, 30.0]);
    }
}
