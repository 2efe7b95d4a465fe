//! `tacit sweep`: a parameter study over any scenario file.
//!
//! A parameter is a dotted key of the scenario's TOML (`follower.k_f_mps`, `leader.eigenvalues_per_s.0`)
//! with a grid of values. The study runs the cartesian product of the grids, in parallel (rayon), each
//! point through the same loader as `tacit run`, so a value the loader refuses is refused here, by key.
//! Points are numbered in row-major order (the last parameter varies fastest); shard `i/N` runs the
//! points whose index is `i − 1` modulo `N`, and [`merge`] joins the shards' CSV files again.
//!
//! Every run is deterministic; a `[faults]` table's seed is set to the study's seed.

use crate::mobile::claims;
use crate::LinkKind;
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
            if v.is_finite() {
                Ok(v)
            } else {
                Err(format!("`{s}`: {v} is not finite"))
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

impl std::str::FromStr for Shard {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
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
            .map(|(p, v)| format!("{} = {v}", p.key))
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

/// What one point produced: named numbers and whether every claim held.
#[derive(Clone, Debug, PartialEq)]
pub struct Outcome {
    pub metrics: Vec<f64>,
    pub claims_hold: bool,
}

/// The scenario kinds a sweep can run, each with its metric columns.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Mobile,
    Manip,
    Planar,
    Spatial,
}

impl Kind {
    pub fn of_text(text: &str) -> Kind {
        let t: Option<toml::Table> = text.parse().ok();
        match t.as_ref().and_then(|t| t.get("kind")).and_then(|k| k.as_str()) {
            Some(crate::manip_1d::pair::KIND) => Kind::Manip,
            Some(crate::arms::PLANAR_KIND) => Kind::Planar,
            Some(crate::arms::SPATIAL_KIND) => Kind::Spatial,
            _ => Kind::Mobile,
        }
    }

    /// The metric columns of this kind, in [`Outcome::metrics`] order.
    pub fn metrics(self) -> &'static [&'static str] {
        match self {
            Kind::Mobile => &[
                "funnel_violations_after_first",
                "min_funnel_margin",
                "max_abs_phi_l_rad",
                "final_leader_distance_m",
                "final_z1_m",
                "final_theta_rad",
                "final_phi_l_rad",
                "contact_failure_ticks",
                "reached_goal",
                "converged",
            ],
            Kind::Manip => &[
                "funnel_violations",
                "max_abs_xi",
                "tail_max_abs_e_est_m",
                "tail_max_abs_e_track_m",
                "max_abs_grasp_force_n",
                "diverged",
            ],
            Kind::Planar | Kind::Spatial => &[
                "funnel_violations",
                "max_abs_xi",
                "tail_max_abs_e_track",
                "max_grasp_force_n",
                "min_obstacle_clearance_m",
                "diverged",
            ],
        }
    }
}

/// A last-quarter metric, or NaN when the run has no sample there.
fn tail(samples: u64, v: f64) -> f64 {
    if samples > 0 {
        v
    } else {
        f64::NAN
    }
}

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

/// Parses and validates a scenario text of any kind, without running it.
pub fn validate(text: &str, origin: &str) -> Result<()> {
    match Kind::of_text(text) {
        Kind::Mobile => crate::Scenario::parse(text, origin).map(|_| ())?,
        Kind::Manip => crate::manip_1d::pair::ManipScenario::parse(text, origin).map(|_| ())?,
        Kind::Planar => crate::arms::PlanarScenario::parse(text, origin).map(|_| ())?,
        Kind::Spatial => crate::arms::SpatialScenario::parse(text, origin).map(|_| ())?,
    }
    Ok(())
}

/// Runs one scenario text (in-process) and reduces it to its kind's metrics.
pub fn evaluate(text: &str, origin: &str) -> Result<Outcome> {
    match Kind::of_text(text) {
        Kind::Mobile => {
            let sc = crate::Scenario::parse(text, origin)?;
            let m = mobile_metrics(&sc)?;
            let f = &m.final_state;
            Ok(Outcome {
                metrics: vec![
                    m.funnel_violations_after_first as f64,
                    m.min_funnel_margin,
                    m.max_abs_phi_l_rad,
                    f.leader_distance_m,
                    f.z1_m,
                    f.theta_rad,
                    f.phi_l_rad,
                    m.contact_failure_ticks as f64,
                    flag(claims::reached_goal(&sc, &m)),
                    flag(claims::converged(&sc, &m)),
                ],
                claims_hold: claims::all(&sc, &m).iter().all(|c| c.holds),
            })
        }
        Kind::Manip => {
            let sc = crate::manip_1d::pair::ManipScenario::parse(text, origin)?;
            let m = crate::manip_1d::pair::run(&sc, LinkKind::InProc, |_| {})?;
            Ok(Outcome {
                metrics: vec![
                    m.funnel_violations as f64,
                    m.max_abs_xi,
                    // NaN when the run stopped before the last quarter: nothing was measured there.
                    tail(m.tail_samples, m.tail_max_abs_e_est_m),
                    tail(m.tail_samples, m.tail_max_abs_e_track_m),
                    m.max_abs_grasp_force_n,
                    flag(m.diverged_at_s.is_some()),
                ],
                claims_hold: crate::manip_1d::claims::manip(&sc, &m).iter().all(|c| c.holds),
            })
        }
        Kind::Planar => arm_outcome(&crate::arms::PlanarScenario::parse(text, origin)?),
        Kind::Spatial => arm_outcome(&crate::arms::SpatialScenario::parse(text, origin)?),
    }
}

/// Runs a Scenario A file in-process, metrics only.
pub fn mobile_metrics(sc: &crate::Scenario) -> Result<crate::output::metrics::Metrics> {
    let opts = crate::RunOptions {
        link: LinkKind::InProc,
        out: None,
        trace_every: 1,
        plots: false,
        progress: false,
        qemu: Default::default(),
    };
    Ok(crate::run_scenario(sc, &opts)?.summary.metrics)
}

fn arm_outcome<const R: usize, const N: usize>(sc: &crate::arms::ArmScenario<R, N>) -> Result<Outcome> {
    let m = crate::arms::run(sc, LinkKind::InProc, &Default::default(), |_| {})?;
    Ok(Outcome {
        metrics: vec![
            m.funnel_violations as f64,
            m.max_abs_xi,
            tail(m.tail_samples, m.tail_max_abs_e_track.iter().copied().fold(0.0, f64::max)),
            m.max_grasp_force_n,
            m.min_obstacle_clearance_m.unwrap_or(f64::NAN),
            flag(m.diverged_at_s.is_some()),
        ],
        claims_hold: crate::arms::claims(sc, &m).iter().all(|c| c.1),
    })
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
    let points: Vec<usize> = (0..spec.total()).filter(|i| shard.contains(*i)).collect();
    let mut rows: Vec<Row> = points
        .par_iter()
        .map(|&index| {
            let outcome = spec
                .point_text(index)
                .and_then(|t| evaluate(&t, &format!("{} point {index}", spec.scenario)))
                .map_err(|e| format!("{e:#}"));
            tick();
            Row { index, values: spec.point(index), outcome }
        })
        .collect();
    rows.sort_by_key(|r| r.index);
    rows
}

/// The CSV header of a study.
pub fn header(spec: &Spec) -> Vec<String> {
    let mut h = vec!["index".to_string()];
    h.extend(spec.params.iter().map(|p| p.key.clone()));
    h.extend(Kind::of_text(&spec.text).metrics().iter().map(|s| s.to_string()));
    h.push("claims_hold".into());
    h.push("error".into());
    h
}

/// File stem of a shard's CSV and JSON.
pub fn shard_stem(shard: Shard) -> String {
    if shard.count == 1 {
        "sweep".into()
    } else {
        format!("sweep-{}-of-{}", shard.index + 1, shard.count)
    }
}

/// Writes `<stem>.csv` and `<stem>.json` (the spec and the shard) into `dir`.
pub fn write(dir: &Path, spec: &Spec, shard: Shard, rows: &[Row]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stem = shard_stem(shard);
    let csv_path = dir.join(format!("{stem}.csv"));
    let n_metrics = Kind::of_text(&spec.text).metrics().len();
    let mut w = csv::Writer::from_path(&csv_path).with_context(|| format!("cannot create {}", csv_path.display()))?;
    w.write_record(header(spec))?;
    for r in rows {
        let mut rec = vec![r.index.to_string()];
        rec.extend(r.values.iter().map(|v| v.to_string()));
        match &r.outcome {
            Ok(o) => {
                rec.extend(o.metrics.iter().map(|v| v.to_string()));
                rec.push(o.claims_hold.to_string());
                rec.push(String::new());
            }
            Err(e) => {
                rec.extend(std::iter::repeat_n(String::new(), n_metrics));
                rec.push(String::new());
                rec.push(e.clone());
            }
        }
        w.write_record(rec)?;
    }
    w.flush()?;
    let json_path = dir.join(format!("{stem}.json"));
    let meta = ShardFile { spec: spec.clone(), shard, points: rows.len() };
    std::fs::write(&json_path, serde_json::to_string_pretty(&meta)?)
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    Ok(vec![csv_path, json_path])
}

/// The sidecar of a shard's CSV.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardFile {
    pub spec: Spec,
    pub shard: Shard,
    pub points: usize,
}

/// Reads rows back from a study CSV.
pub fn read(csv_path: &Path, spec: &Spec) -> Result<Vec<Row>> {
    let mut rd = csv::Reader::from_path(csv_path).with_context(|| format!("cannot read {}", csv_path.display()))?;
    let want = header(spec);
    let got: Vec<String> = rd.headers()?.iter().map(str::to_string).collect();
    if got != want {
        bail!("{}: its columns {:?} are not this study's {:?}", csv_path.display(), got, want);
    }
    let np = spec.params.len();
    let nm = Kind::of_text(&spec.text).metrics().len();
    let mut rows = Vec::new();
    for (line, rec) in rd.records().enumerate() {
        let rec = rec?;
        let at = |i: usize| rec.get(i).unwrap_or("");
        let num = |i: usize| -> Result<f64> {
            at(i).parse().map_err(|_| anyhow!("{} row {}: `{}` is not a number", csv_path.display(), line + 2, at(i)))
        };
        let index: usize = at(0).parse().map_err(|_| anyhow!("{} row {}: bad index", csv_path.display(), line + 2))?;
        let values = (1..=np).map(num).collect::<Result<Vec<_>>>()?;
        let error = at(np + nm + 2);
        let outcome = if error.is_empty() {
            Ok(Outcome {
                metrics: (np + 1..=np + nm).map(num).collect::<Result<Vec<_>>>()?,
                claims_hold: at(np + nm + 1) == "true",
            })
        } else {
            Err(error.to_string())
        };
        rows.push(Row { index, values, outcome });
    }
    Ok(rows)
}

/// Joins the shards of one study (their CSV files, each with its JSON sidecar): every shard present
/// once, all of the same spec, every point exactly once.
pub fn merge(csvs: &[PathBuf]) -> Result<(Spec, Vec<Row>)> {
    let mut spec: Option<Spec> = None;
    let mut count = None;
    let mut seen_shards = Vec::new();
    let mut rows = Vec::new();
    for c in csvs {
        let j = c.with_extension("json");
        let meta: ShardFile = serde_json::from_str(
            &std::fs::read_to_string(&j)
                .with_context(|| format!("cannot read {} (the shard's sidecar)", j.display()))?,
        )
        .with_context(|| format!("{}: not a shard sidecar", j.display()))?;
        match &spec {
            None => spec = Some(meta.spec.clone()),
            Some(s) if *s != meta.spec => {
                bail!("{}: a shard of a different study (scenario, grid or seed)", c.display())
            }
            _ => {}
        }
        if *count.get_or_insert(meta.shard.count) != meta.shard.count {
            bail!("{}: shard {} does not match the other shards' count", c.display(), meta.shard);
        }
        if seen_shards.contains(&meta.shard.index) {
            bail!("{}: shard {} given twice", c.display(), meta.shard);
        }
        seen_shards.push(meta.shard.index);
        let got = read(c, &meta.spec)?;
        if got.len() != meta.points {
            bail!("{}: {} rows, its sidecar says {}", c.display(), got.len(), meta.points);
        }
        rows.extend(got);
    }
    let spec = spec.ok_or_else(|| anyhow!("no shard files given"))?;
    let count = count.unwrap_or(1);
    let missing: Vec<String> =
        (0..count).filter(|i| !seen_shards.contains(i)).map(|i| format!("{}/{count}", i + 1)).collect();
    if !missing.is_empty() {
        bail!("shards missing: {}", missing.join(", "));
    }
    rows.sort_by_key(|r| r.index);
    for (i, r) in rows.iter().enumerate() {
        if r.index != i {
            bail!("point {i} is missing or duplicated (found {})", r.index);
        }
    }
    if rows.len() != spec.total() {
        bail!("{} points, the grid has {}", rows.len(), spec.total());
    }
    Ok((spec, rows))
}

/// A plot of `metric` against the first parameter, one line per combination of the others (at most 8).
pub fn figure(spec: &Spec, rows: &[Row], metric: &str) -> Result<crate::output::figure::Figure> {
    use crate::output::figure::{Figure, Panel, Series, Style};
    let kind = Kind::of_text(&spec.text);
    let col = match metric {
        "claims_hold" => None,
        m => Some(kind.metrics().iter().position(|x| *x == m).ok_or_else(|| {
            anyhow!("no metric `{m}` for this scenario; choose one of: {}, claims_hold", kind.metrics().join(", "))
        })?),
    };
    // (the other parameters' values, the line's points)
    type Line = (Vec<f64>, Vec<(f64, f64)>);
    let mut groups: Vec<Line> = Vec::new();
    for r in rows {
        let Ok(o) = &r.outcome else { continue };
        let y = match col {
            Some(c) => o.metrics[c],
            None => flag(o.claims_hold),
        };
        let rest = r.values[1..].to_vec();
        match groups.iter_mut().find(|g| g.0 == rest) {
            Some(g) => g.1.push((r.values[0], y)),
            None => groups.push((rest, vec![(r.values[0], y)])),
        }
    }
    let mut panel = Panel::new(&format!("{metric} over {}", spec.params[0].key), &spec.params[0].key, metric);
    let lines = groups.len();
    for (rest, pts) in groups.into_iter().take(8) {
        let label = spec.params[1..]
            .iter()
            .zip(&rest)
            .map(|(p, v)| format!("{} = {v:.4}", p.key))
            .collect::<Vec<_>>()
            .join(", ");
        panel.series.push(Series::new(&label, if pts.len() == 1 { Style::Markers } else { Style::Line }, pts));
    }
    let p0 = &spec.params[0].values;
    panel.log_x = p0.len() > 2 && p0.iter().all(|v| *v > 0.0) && p0[p0.len() - 1] / p0[0] > 50.0;
    let caption = format!(
        "Sweep of {} ({} points){}",
        spec.scenario,
        spec.total(),
        if lines > 8 { format!("; the first 8 of {lines} lines") } else { String::new() }
    );
    Ok(Figure::new("sweep", None, &caption, vec![panel]))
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
