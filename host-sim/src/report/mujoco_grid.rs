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
    /// The leader's commands shaped to (u̇, ṙ) at most (m/s², rad/s²), or as the law gives them.
    #[serde(default)]
    pub shaping: Option<[f64; 2]>,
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
    let p = dir.join(FILE);
    let Some(bytes) = bounded(&p)? else { return Ok(None) };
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

/// The bytes of `p` within [`MAX_BYTES`]; `None` if there is no such file.
fn bounded(p: &Path) -> Result<Option<Vec<u8>>> {
    use std::io::Read;
    let f = match std::fs::File::open(p) {
        Ok(f) => f,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        Err(e) => return Err(e).with_context(|| format!("cannot read {}", p.display())),
    };
    let mut bytes = Vec::new();
    f.take(MAX_BYTES + 1).read_to_end(&mut bytes).with_context(|| format!("cannot read {}", p.display()))?;
    if bytes.len() as u64 > MAX_BYTES {
        bail!("{}: larger than {} MiB; a grid study is a few hundred kilobytes", p.display(), MAX_BYTES >> 20);
    }
    Ok(Some(bytes))
}

fn law(e: &Entry) -> String {
    let law = match &e.leader_from {
        None => "its own".into(),
        Some(l) => format!("{l}'s"),
    };
    match e.shaping {
        None => law,
        Some([a, y]) => format!("{law}, shaped to {a} m/s² and {y} rad/s²"),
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
         file's, and the bar's force and torque pushing the robots' bodies through their drives), and on MuJoCo with the file's latency and sensor noise applied there too. A start counts when the \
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

/// The file `compare.py` writes B2's grid to (`sims/mujoco/grid_b2.py`).
pub const B2_FILE: &str = "grid-b2.json";

/// One plant's verdict on one B2 case.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct B2Side {
    /// Every claim of the file held.
    pub claims: bool,
    /// No controller fault, the run ended, grasp forces within ten times the file's bound.
    pub stable: bool,
    pub first_failure: Option<String>,
    pub first_failure_s: Option<f64>,
    pub max_grasp_force_n: f64,
}

/// One B2 case: the leader's load share, the object's mass, the grasp's stiffness.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct B2Case {
    pub load_share_l: f64,
    pub mass_kg: f64,
    pub stiffness_n_per_m: f64,
}

#[derive(Clone, Debug, serde::Deserialize)]
pub struct B2Row {
    pub case: B2Case,
    pub tacit: B2Side,
    pub mujoco: B2Side,
}

/// B2's grid as `compare.py` writes it.
#[derive(Clone, Debug, serde::Deserialize)]
pub struct B2Grid {
    pub seconds: f64,
    pub damping_ratio: f64,
    pub rows: Vec<B2Row>,
}

/// `dir/grid-b2.json`, if there, checked like [`read`]'s: size, at most 10,000 cases, sane names.
pub fn read_b2(dir: &Path) -> Result<Option<B2Grid>> {
    let p = dir.join(B2_FILE);
    let Some(bytes) = bounded(&p)? else { return Ok(None) };
    let g: B2Grid = serde_json::from_slice(&bytes).with_context(|| format!("{}: not a B2 grid study", p.display()))?;
    if g.rows.len() > 10_000 {
        bail!("{}: {} cases: not a B2 grid study", p.display(), g.rows.len());
    }
    let long = |s: &B2Side| s.first_failure.as_ref().is_some_and(|f| f.len() > 200);
    if g.rows.iter().any(|r| long(&r.tacit) || long(&r.mujoco)) {
        bail!("{}: a first failure's name is longer than 200 bytes: not a B2 grid study", p.display());
    }
    Ok(Some(g))
}

fn b2_verdict(s: &B2Side) -> String {
    let v = if s.claims {
        "holds"
    } else if s.stable {
        "stable"
    } else {
        "fails"
    };
    match (&s.first_failure, s.first_failure_s) {
        (Some(f), Some(t)) => format!("{v} ({f} {t:.2} s)"),
        _ => v.to_string(),
    }
}

/// B2's grid as the report's prose.
pub fn b2_prose(g: &B2Grid) -> String {
    let esc = super::html::esc;
    let agree =
        g.rows.iter().filter(|r| r.tacit.claims == r.mujoco.claims && r.tacit.stable == r.mujoco.stable).count();
    let mut s = format!(
        "<h3>B2 with grasps that give, on two plants</h3><p>B2 with the leader's load share c_l, the object's mass \
         and a spring-damper grasp (k_t N/m, k_r = k_t/10 N·m/rad, damping ratio {}), {} s each, on tacit's \
         compliant closed chain and on MuJoCo. <i>holds</i>: every claim; <i>stable</i>: a bound broke but no \
         fault, and grasp forces stayed within ten times the file's bound; <i>fails</i>: neither. The plants agree \
         on {agree} of {} cases.</p><table><tr><th>k_t (N/m)</th><th>c_l</th><th>m_o (kg)</th><th>tacit</th>\
         <th>MuJoCo</th><th>largest grasp force, tacit / MuJoCo (N)</th></tr>",
        g.damping_ratio,
        g.seconds,
        g.rows.len()
    );
    for r in &g.rows {
        let c = &r.case;
        let _ = write!(
            s,
            "<tr><td>{:.0e}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{:.3} / {:.3}</td></tr>",
            c.stiffness_n_per_m,
            c.load_share_l,
            c.mass_kg,
            esc(&b2_verdict(&r.tacit)),
            esc(&b2_verdict(&r.mujoco)),
            r.tacit.max_grasp_force_n,
            r.mujoco.max_grasp_force_n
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
                 "shaping": [1.0, 2.0], "rows": [{rows}]}}]}}"#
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
        assert!(p.contains("<td>a4-closed-loop-forward-pos's, shaped to 1 m/s² and 2 rad/s²</td>"), "{p}");
        assert!(p.contains("motor_lag_s = 0.0088"), "{p}");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn a_b2_grid_is_shown_per_case_with_the_plants_agreement() {
        let d = dir("b2");
        assert!(read_b2(&d).unwrap().is_none());
        let side = |claims: bool, f: &str| {
            format!(
                r#"{{"claims": {claims}, "stable": true, "first_failure": {f}, "first_failure_s": {},
                    "max_e_track": [0.01, 0.0, 0.0], "max_grasp_force_n": 13.7, "fault_ticks": 0}}"#,
                if claims { "null" } else { "1.25" }
            )
        };
        let row = |cl: f64, a: bool, b: bool| {
            format!(
                r#"{{"case": {{"load_share_l": {cl}, "mass_kg": 4.0, "stiffness_n_per_m": 20000.0}},
                    "tacit": {}, "mujoco": {}}}"#,
                side(a, if a { "null" } else { "\"tracking\"" }),
                side(b, if b { "null" } else { "\"tracking\"" })
            )
        };
        let text = format!(
            r#"{{"seconds": 12.0, "damping_ratio": 0.7, "rows": [{}, {}]}}"#,
            row(0.7, true, true),
            row(0.3, false, true)
        );
        std::fs::write(d.join(B2_FILE), text).unwrap();
        let p = b2_prose(&read_b2(&d).unwrap().unwrap());
        assert!(p.contains("The plants agree on 1 of 2 cases"), "{p}");
        assert!(p.contains("<td>2e4</td><td>0.3</td><td>4</td><td>stable (tracking 1.25 s)</td><td>holds</td>"), "{p}");
        std::fs::write(d.join(B2_FILE), "[]").unwrap();
        let e = format!("{:#}", read_b2(&d).unwrap_err());
        assert!(e.contains("grid-b2.json: not a B2 grid study"), "{e}");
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
