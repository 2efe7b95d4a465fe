//! The report's grid study of unseen Scenario A starts on three plants, read from the `grid-a.json`
//! that `python3 sims/mujoco/compare.py --out DIR` writes beside its runs (`sims/mujoco/grid_a.py`):
//! each follower tuning under each leader law, from seeded starts around the law's own, with the
//! funnel's verdict on tacit's plant, on tacit's plant with the wheels identified from MuJoCo, and
//! on MuJoCo with the file's latency and noise applied there too.

use anyhow::{bail, Context, Result};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// The file `compare.py` writes the grid to, in its output folder.
pub const FILE: &str = "grid-a.json";

/// The largest `grid-a.json` read (8 MiB); a 30-start grid of eleven entries is about 200 kB.
pub const MAX_BYTES: u64 = 8 << 20;

/// One start of one entry: (funnel kept, contact held) on each plant, and when MuJoCo's funnel broke.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct Start {
    pub start: BTreeMap<String, f64>,
    pub tacit: (bool, bool),
    pub limited: (bool, bool),
    pub mujoco: (bool, bool),
    pub mujoco_first_break_s: Option<f64>,
}

/// One follower tuning (`file`) under one leader law (`leader_from`, or the file's own).
#[derive(Clone, Debug, serde::Deserialize)]
pub struct Entry {
    pub file: String,
    pub leader_from: Option<String>,
    pub rows: Vec<Start>,
}

/// The whole grid as `grid_a.report_grid` writes it.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct Grid {
    /// The `[plant]` keys identified from MuJoCo's robots (`identify_drive.py`).
    pub identified: BTreeMap<String, f64>,
    pub starts: u32,
    pub seconds: f64,
    pub spread_m: f64,
    pub seed: u64,
    pub grids: Vec<Entry>,
}

impl Entry {
    /// Starts whose funnel held on each plant: (tacit, limited, MuJoCo).
    pub fn held(&self) -> (usize, usize, usize) {
        let n = |f: fn(&Start) -> bool| self.rows.iter().filter(|r| f(r)).count();
        (n(|r| r.tacit.0), n(|r| r.limited.0), n(|r| r.mujoco.0))
    }

    /// The share of starts on which a tacit plant's funnel verdict is MuJoCo's: (plain, limited).
    pub fn agreement(&self) -> (f64, f64) {
        let n = self.rows.len().max(1) as f64;
        let same = |f: fn(&Start) -> bool| self.rows.iter().filter(|r| f(r)).count() as f64 / n;
        (same(|r| r.tacit.0 == r.mujoco.0), same(|r| r.limited.0 == r.mujoco.0))
    }
}

/// `dir/grid-a.json`, if there, checked: within [`MAX_BYTES`], at most 64 entries of at most 10,000
/// starts, each entry with the number of starts the grid says, times finite and non-negative.
pub fn read(dir: &Path) -> Result<Option<Grid>> {
    use std::io::Read;
    let p = dir.join(FILE);
    let f = match std::fs::File::open(&p) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", p.display())),
    };
    let mut bytes = Vec::new();
    f.take(MAX_BYTES + 1).read_to_end(&mut bytes).with_context(|| format!("cannot read {}", p.display()))?;
    if bytes.len() as u64 > MAX_BYTES {
        bail!("{}: larger than {} MiB; a grid study is a few hundred kilobytes", p.display(), MAX_BYTES >> 20);
    }
    let g: Grid = serde_json::from_slice(&bytes).with_context(|| format!("{}: not a grid study", p.display()))?;
    if g.grids.len() > 64 || g.starts > 10_000 {
        bail!("{}: {} entries of {} starts: not a grid study", p.display(), g.grids.len(), g.starts);
    }
    for e in &g.grids {
        if e.rows.len() != g.starts as usize {
            bail!("{}: {} has {} starts, the grid says {}", p.display(), e.file, e.rows.len(), g.starts);
        }
        if e.file.len() > 200 || e.leader_from.as_ref().is_some_and(|l| l.len() > 200) {
            bail!("{}: an entry's name is longer than 200 bytes: not a grid study", p.display());
        }
        if let Some(t) = e.rows.iter().filter_map(|r| r.mujoco_first_break_s).find(|t| !t.is_finite() || *t < 0.0) {
            bail!("{}: {}: a first break at {t} s", p.display(), e.file);
        }
    }
    Ok(Some(g))
}

fn law(e: &Entry) -> String {
    match &e.leader_from {
        None => "its own".into(),
        Some(l) => format!("{l}'s"),
    }
}

/// The grid as the report's prose: what it is, then one row per entry.
pub fn prose(g: &Grid) -> String {
    let esc = super::html::esc;
    let identified: Vec<String> = g.identified.iter().map(|(k, v)| format!("{k} = {v}")).collect();
    let mut s = format!(
        "<h3>Unseen starts on three plants</h3><p>Each follower tuning under a leader law, from {} seeded starts \
         around the law's own (x_l, y_l within ±{} m, θ within ±0.4 rad; seed {}), {} s each, on tacit's plant, on \
         tacit's plant with the wheels identified from MuJoCo (<code>{}</code>, the identified lag in place of the \
         file's), and on MuJoCo with the file's latency and sensor noise applied there too. A start counts when the \
         funnel of Theorem 2.1 holds after the first sample. Agreement: the share of starts on which a tacit plant's \
         verdict is MuJoCo's.</p><table><tr><th>follower tuning</th><th>leader law</th><th>tacit</th>\
         <th>limited</th><th>MuJoCo</th><th>agreement (plain, limited)</th><th>MuJoCo's first breaks (s)</th></tr>",
        g.starts,
        g.spread_m,
        g.seed,
        g.seconds,
        esc(&identified.join(", "))
    );
    for e in &g.grids {
        let (t, l, m) = e.held();
        let (ap, al) = e.agreement();
        let mut breaks: Vec<f64> = e.rows.iter().filter_map(|r| r.mujoco_first_break_s).collect();
        breaks.sort_by(f64::total_cmp);
        let shown: Vec<String> = breaks.iter().take(6).map(|t| format!("{t:.2}")).collect();
        let more = if breaks.len() > 6 { format!(", … ({} in all)", breaks.len()) } else { String::new() };
        let n = e.rows.len();
        let _ = write!(
            s,
            "<tr><td>{}</td><td>{}</td><td>{t}/{n}</td><td>{l}/{n}</td><td>{m}/{n}</td><td>{:.0}%, {:.0}%</td>\
             <td>{}{more}</td></tr>",
            esc(&e.file),
            esc(&law(e)),
            100.0 * ap,
            100.0 * al,
            if shown.is_empty() { "none".to_string() } else { shown.join(", ") }
        );
    }
    s.push_str("</table>");
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("tacit-grid-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    const ROW_HELD: &str = r#"{"start": {"x_l_m": 1.0, "y_l_m": 0.0, "theta_rad": 0.1}, "tacit": [true, true],
        "limited": [true, true], "mujoco": [true, true], "mujoco_first_break_s": null}"#;
    const ROW_BROKE: &str = r#"{"start": {"x_l_m": 2.0, "y_l_m": 0.5, "theta_rad": -0.2}, "tacit": [true, true],
        "limited": [false, true], "mujoco": [false, true], "mujoco_first_break_s": 0.187}"#;

    fn grid(starts: u32, rows: &str) -> String {
        format!(
            r#"{{"identified": {{"motor_lag_s": 0.0088}}, "starts": {starts}, "seconds": 8.0, "spread_m": 1.5,
               "seed": 1, "grids": [{{"file": "a1-follower-manoeuvres-robot", "leader_from": null, "rows": [{rows}]}},
               {{"file": "a5-closed-loop-backward-pos-robot", "leader_from": "a4-closed-loop-forward-pos",
                 "rows": [{rows}]}}]}}"#
        )
    }

    #[test]
    fn a_grid_is_counted_per_plant_and_its_agreement_is_the_share_of_equal_verdicts() {
        let d = dir("ok");
        std::fs::write(d.join(FILE), grid(2, &format!("{ROW_HELD}, {ROW_BROKE}"))).unwrap();
        let g = read(&d).unwrap().expect("the grid is there");
        assert_eq!(g.grids[0].held(), (2, 1, 1));
        assert_eq!(g.grids[0].agreement(), (0.5, 1.0));
        let p = prose(&g);
        assert!(p.contains("<td>a1-follower-manoeuvres-robot</td><td>its own</td><td>2/2</td><td>1/2</td><td>1/2</td><td>50%, 100%</td><td>0.19</td>"), "{p}");
        assert!(p.contains("<td>a4-closed-loop-forward-pos's</td>"), "{p}");
        assert!(p.contains("motor_lag_s = 0.0088"), "{p}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn no_grid_is_none_and_a_malformed_one_is_refused_naming_the_file() {
        let d = dir("bad");
        assert!(read(&d).unwrap().is_none());
        std::fs::write(d.join(FILE), grid(3, ROW_HELD)).unwrap();
        let e = format!("{:#}", read(&d).unwrap_err());
        assert!(e.contains("a1-follower-manoeuvres-robot has 1 starts, the grid says 3"), "{e}");
        std::fs::write(d.join(FILE), "{\"grids\": 1}").unwrap();
        let e = format!("{:#}", read(&d).unwrap_err());
        assert!(e.contains("grid-a.json: not a grid study"), "{e}");
        std::fs::write(d.join(FILE), grid(1, &ROW_BROKE.replace("0.187", "-1.0"))).unwrap();
        let e = format!("{:#}", read(&d).unwrap_err());
        assert!(e.contains("a first break at -1 s"), "{e}");
        let _ = std::fs::remove_dir_all(&d);
    }
}
