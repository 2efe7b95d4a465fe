//! The report's comparison with MuJoCo: every claim of A1-1khz, A5-1khz, A8 and B2 on tacit's own
//! plant and on MuJoCo's, side by side.
//!
//! The MuJoCo side is run by `python3 sims/mujoco/compare.py --out DIR` (the unchanged controllers
//! through the `tacit` Python package), which writes `DIR/<scenario>/summary.json`; `tacit report
//! --mujoco DIR` reads those and runs tacit's plant over the same number of ticks, so a shortened
//! MuJoCo run is compared with an equally short tacit run.

use super::{read, section, Section};
use crate::output::claim::Claim;
use anyhow::{bail, Context, Result};
use std::fmt::Write as _;
use std::path::Path;

/// The files compared, under `scenarios/` (sims/mujoco/compare.py runs the same list).
pub const FILES: [&str; 4] = [
    "mobile/a1-follower-manoeuvres-1khz.toml",
    "mobile/a5-closed-loop-backward-pos-1khz.toml",
    "mobile/a8-closed-loop-tracking.toml",
    "manipulator/b2-planar-transport.toml",
];

/// The one claim MuJoCo's Scenario A runs judge that tacit's do not (its plant's contact has no joint
/// limit; a broken contact counts in the funnel claim there).
const MUJOCO_ONLY: &str = "the contact holds";

/// What the report needs of a MuJoCo run's `summary.json`.
#[derive(Clone, Debug, serde::Deserialize)]
struct MujocoSummary {
    scenario: String,
    plant: String,
    steps: u64,
    claims: Vec<Claim>,
}

/// One claim on both plants; `None` where a plant's run does not judge it.
#[derive(Clone, Debug, PartialEq)]
pub struct Compared {
    pub claim: String,
    pub tacit: Option<(bool, String)>,
    pub mujoco: Option<(bool, String)>,
}

/// One scenario on both plants.
#[derive(Clone, Debug)]
pub struct Comparison {
    pub scenario: String,
    /// MuJoCo's version, as the run wrote it (`mujoco 3.17.0`).
    pub plant: String,
    pub steps: u64,
    pub claims: Vec<Compared>,
}

/// Claims matched by their text: tacit's in its order, each with MuJoCo's verdict where MuJoCo's run
/// judges the same claim, then the claims only MuJoCo's run judges (the contact's compression limit).
pub fn pair(tacit: Vec<Claim>, mujoco: Vec<Claim>) -> Vec<Compared> {
    let mut rest = mujoco;
    let mut out: Vec<Compared> = tacit
        .into_iter()
        .map(|t| {
            let m = rest.iter().position(|m| m.text == t.text).map(|i| rest.remove(i));
            Compared { claim: t.text, tacit: Some((t.holds, t.measured)), mujoco: m.map(|m| (m.holds, m.measured)) }
        })
        .collect();
    out.extend(rest.into_iter().map(|m| Compared { claim: m.text, tacit: None, mujoco: Some((m.holds, m.measured)) }));
    out
}

/// The largest `summary.json` of a MuJoCo run read (1 MiB); one is a few kilobytes.
pub const MAX_SUMMARY_BYTES: u64 = 1 << 20;

/// `dir/<scenario>/summary.json`, checked: within [`MAX_SUMMARY_BYTES`], the run of `scenario`, of
/// 1 to `max_steps` ticks (the scenario file's own length: MuJoCo's run is of the same file,
/// perhaps shortened), with at most 64 claims of sane length.
fn mujoco_summary(dir: &Path, scenario: &str, max_steps: u64) -> Result<MujocoSummary> {
    use std::io::Read;
    let p = dir.join(scenario).join("summary.json");
    let mut bytes = Vec::new();
    std::fs::File::open(&p).and_then(|f| f.take(MAX_SUMMARY_BYTES + 1).read_to_end(&mut bytes)).with_context(|| {
        format!(
            "cannot read {}: run `python3 sims/mujoco/compare.py --out {}` first (it needs `pip install ./python \
                 \"mujoco>=3.2,<4\"`)",
            p.display(),
            dir.display()
        )
    })?;
    if bytes.len() as u64 > MAX_SUMMARY_BYTES {
        bail!(
            "{}: larger than {} MiB; a MuJoCo run's summary is a few kilobytes",
            p.display(),
            MAX_SUMMARY_BYTES >> 20
        );
    }
    let s: MujocoSummary =
        serde_json::from_slice(&bytes).with_context(|| format!("{}: not a MuJoCo run's summary", p.display()))?;
    if s.scenario != scenario {
        bail!("{}: the run of {:?}, expected {scenario:?}", p.display(), s.scenario);
    }
    if s.steps == 0 {
        bail!("{}: a run of 0 ticks has nothing to compare", p.display());
    }
    if s.steps > max_steps {
        bail!(
            "{}: `steps` is {}, more than the {max_steps} ticks of the scenario file itself: not a run of it",
            p.display(),
            s.steps
        );
    }
    if s.claims.len() > 64 || s.plant.len() > 200 {
        bail!(
            "{}: {} claims and a plant name of {} bytes: not a MuJoCo run's summary",
            p.display(),
            s.claims.len(),
            s.plant.len()
        );
    }
    if let Some(c) = s.claims.iter().find(|c| c.text.len() > 1000 || c.measured.len() > 1000) {
        bail!("{}: a claim of {} bytes: not a MuJoCo run's summary", p.display(), c.text.len() + c.measured.len());
    }
    Ok(s)
}

/// The scenario's name and its number of ticks, from its file.
fn name_and_steps(rel: &str) -> Result<(String, u64)> {
    let (text, origin) = read(rel)?;
    if rel.starts_with("mobile/") {
        let sc = crate::dispatch::parse_as::<crate::Scenario>(&text, &origin)?;
        Ok((sc.name.clone(), sc.steps()))
    } else {
        let sc = crate::dispatch::parse_as::<crate::arms::PlanarScenario>(&text, &origin)?;
        Ok((sc.name.clone(), sc.steps()))
    }
}

/// Reads and checks every summary `tacit report --mujoco DIR` compares, before anything runs: a
/// folder that is not there, a missing or malformed summary, or one whose `steps` is not a run of
/// its scenario is refused at once.
pub fn check(dir: &Path) -> Result<()> {
    if !dir.is_dir() {
        bail!(
            "--mujoco {}: no such folder; run `python3 sims/mujoco/compare.py --out {}` first",
            dir.display(),
            dir.display()
        );
    }
    for rel in FILES {
        let (name, steps) = name_and_steps(rel)?;
        mujoco_summary(dir, &name, steps)?;
    }
    Ok(())
}

/// tacit's claims on `rel`, run in-process over `steps` ticks.
fn tacit_claims(rel: &str, steps: u64) -> Result<Vec<Claim>> {
    let (text, origin) = read(rel)?;
    if rel.starts_with("mobile/") {
        let mut sc = crate::dispatch::parse_as::<crate::Scenario>(&text, &origin)?;
        sc.sim.duration_s = steps as f64 / sc.sim.control_rate_hz;
        let run = super::gallery::run_mobile(&sc)?;
        Ok(crate::mobile::claims::all(&sc, &run.metrics))
    } else {
        let mut sc = crate::dispatch::parse_as::<crate::arms::PlanarScenario>(&text, &origin)?;
        sc.sim.duration_s = steps as f64 / sc.sim.control_rate_hz;
        let m = crate::arms::run(&sc, crate::LinkKind::InProc, &crate::link::qemu::QemuOptions::default(), |_| {})?;
        Ok(crate::arms::claims(&sc, &m))
    }
}

/// Every file of [`FILES`] on both plants, MuJoCo's read from `dir`.
pub fn compare(dir: &Path, tick: &(dyn Fn() + Sync)) -> Result<Vec<Comparison>> {
    FILES
        .iter()
        .map(|rel| {
            let (name, steps) = name_and_steps(rel)?;
            let mj = mujoco_summary(dir, &name, steps)?;
            let tacit = tacit_claims(rel, mj.steps)?;
            tick();
            let claims = pair(tacit, mj.claims);
            // Only the contact's compression limit is MuJoCo's alone (tacit's plant counts a broken
            // contact in the funnel claim); any other unpaired claim is wording that drifted apart.
            if let Some(r) = claims.iter().find(|r| r.tacit.is_none() && !r.claim.starts_with(MUJOCO_ONLY)) {
                bail!(
                    "{name}: MuJoCo's claim {:?} pairs with none of tacit's: sims/mujoco/ words it differently from \
                     host-sim's claims",
                    r.claim
                );
            }
            Ok(Comparison { scenario: name, plant: mj.plant, steps: mj.steps, claims })
        })
        .collect()
}

fn cell(v: &Option<(bool, String)>) -> String {
    match v {
        Some((true, m)) => format!("<span class=\"pass\">holds</span> {}", super::html::esc(m)),
        Some((false, m)) => format!("<span class=\"fail\">FAILS</span> {}", super::html::esc(m)),
        None => "not judged on this plant".into(),
    }
}

/// The report's section: the comparison as a table, or how to include it.
pub fn section_for(dir: Option<&Path>, tick: &(dyn Fn() + Sync)) -> Result<Section> {
    const TITLE: &str = "The controllers on MuJoCo: each claim on tacit's plant and on MuJoCo's";
    let Some(dir) = dir else {
        return Ok(section(
            TITLE,
            "Not included in this report. Run <code>python3 sims/mujoco/compare.py --out out/mujoco</code> (the unchanged \
             controllers on MuJoCo's wheeled robots and arms, through the <code>tacit</code> Python package), then \
             <code>tacit report --mujoco out/mujoco</code>. The user guide's MuJoCo chapter says what differs and why.",
            Vec::new(),
        ));
    };
    let rows = compare(dir, tick)?;
    let mut prose = String::from(
        "The same controllers, unchanged, on two plants: tacit's own (kinematic unicycles with the compliant contact; \
         B2's rigid closed chain) and MuJoCo's (sims/mujoco/: wheeled robots on friction contacts with PI wheel \
         drives at 30 Hz bandwidth and frictionless casters; B2's chains built from the file's DH table holding the \
         bar through stiff grasps of 2·10⁴ N/m). Each tacit run covers the ticks MuJoCo's did. A claim only one plant \
         judges says so. The user guide's MuJoCo chapter explains the differences (drive stiffness, wheel slip at the \
         start, the grasps' compliance) and the studies of wheel-drive bandwidth and grasp stiffness.",
    );
    for c in &rows {
        let _ = write!(
            prose,
            "<h3>{} ({} ticks; {})</h3><table><tr><th>claim</th><th>tacit's plant</th><th>MuJoCo</th></tr>",
            super::html::esc(&c.scenario),
            c.steps,
            super::html::esc(&c.plant)
        );
        for r in &c.claims {
            let _ = write!(
                prose,
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>",
                super::html::esc(&r.claim),
                cell(&r.tacit),
                cell(&r.mujoco)
            );
        }
        prose.push_str("</table>");
    }
    if let Some(g) = super::mujoco_grid::read_b2(dir)? {
        prose.push_str(&super::mujoco_grid::b2_prose(&g));
    }
    match super::mujoco_grid::read(dir)? {
        Some(g) => prose.push_str(&super::mujoco_grid::prose(&g)),
        None => {
            let _ = write!(
                prose,
                "<p>The grid study of unseen starts is not included: <code>python3 sims/mujoco/compare.py</code> writes \
                 it to {}/{} unless run with <code>--grid-starts 0</code>.</p>",
                super::html::esc(&dir.display().to_string()),
                super::mujoco_grid::FILE
            );
        }
    }
    Ok(section(TITLE, &prose, Vec::new()))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn c(text: &str, holds: bool) -> Claim {
        Claim { text: text.into(), holds, measured: format!("m {text}") }
    }

    #[test]
    fn claims_pair_by_text_and_each_plants_own_claims_are_kept() {
        let got = pair(vec![c("funnel", true), c("z1", true)], vec![c("contact", true), c("funnel", false)]);
        assert_eq!(got.len(), 3);
        assert_eq!(got[0].claim, "funnel");
        assert_eq!(got[0].tacit, Some((true, "m funnel".into())));
        assert_eq!(got[0].mujoco, Some((false, "m funnel".into())));
        assert_eq!((got[1].claim.as_str(), got[1].mujoco.is_none()), ("z1", true));
        assert_eq!((got[2].claim.as_str(), got[2].tacit.is_none()), ("contact", true));
    }

    #[test]
    fn a_missing_mujoco_run_names_the_command_that_makes_it() {
        let dir = std::env::temp_dir().join(format!("tacit-mujoco-missing-{}", std::process::id()));
        let e = compare(&dir, &|| {}).unwrap_err();
        let msg = format!("{e:#}");
        assert!(msg.contains("sims/mujoco/compare.py --out"), "{msg}");
        assert!(msg.contains("a1-follower-manoeuvres-1khz"), "{msg}");
    }

    /// `steps` beyond the scenario's own length (once: 2⁶⁴ − 1, which ran for minutes) is refused by
    /// [`check`] before anything runs, as is a folder that is not there.
    #[test]
    fn a_summary_whose_steps_are_not_a_run_of_its_file_is_refused_before_anything_runs() {
        let e = format!("{:#}", check(Path::new("/nonexistent-mujoco-dir")).unwrap_err());
        assert!(e.contains("--mujoco /nonexistent-mujoco-dir: no such folder"), "{e}");
        let dir = std::env::temp_dir().join(format!("tacit-mujoco-steps-{}", std::process::id()));
        for rel in FILES {
            let (name, _) = name_and_steps(rel).unwrap();
            std::fs::create_dir_all(dir.join(&name)).unwrap();
            let summary =
                serde_json::json!({"scenario": name, "plant": "mujoco test", "steps": u64::MAX, "claims": []});
            std::fs::write(dir.join(&name).join("summary.json"), summary.to_string()).unwrap();
        }
        let e = format!("{:#}", check(&dir).unwrap_err());
        assert!(e.contains("`steps` is 18446744073709551615, more than the"), "{e}");
        let e = format!("{:#}", compare(&dir, &|| {}).unwrap_err());
        assert!(e.contains("`steps` is 18446744073709551615"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_short_mujoco_run_is_compared_with_an_equally_short_tacit_run() {
        // A summary as compare.py writes it, for 200 ticks of A5-1khz: tacit's side runs 200 ticks too,
        // and its funnel claim pairs with MuJoCo's by text.
        let dir = std::env::temp_dir().join(format!("tacit-mujoco-short-{}", std::process::id()));
        let funnel = "0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the first (Theorem 2.1)";
        for rel in FILES {
            let (name, _) = name_and_steps(rel).unwrap();
            std::fs::create_dir_all(dir.join(&name)).unwrap();
            let claims = if rel.starts_with("mobile/") {
                serde_json::json!([{"claim": funnel, "holds": true, "measured": "0 violations"},
                                   {"claim": "the contact holds: compression ≤ 0.1 m", "holds": true, "measured": "0.08 m"}])
            } else {
                serde_json::json!([{"claim": "no controller fault", "holds": true, "measured": "0 fault ticks"}])
            };
            let summary = serde_json::json!({"scenario": name, "plant": "mujoco test", "steps": 200, "claims": claims});
            std::fs::write(dir.join(&name).join("summary.json"), summary.to_string()).unwrap();
        }
        let rows = compare(&dir, &|| {}).unwrap();
        assert_eq!(rows.len(), 4);
        let a5 = &rows[1];
        assert_eq!((a5.scenario.as_str(), a5.steps), ("a5-closed-loop-backward-pos-1khz", 200));
        let f = a5.claims.iter().find(|r| r.claim == funnel).expect("the funnel claim on both plants");
        let (holds, measured) = f.tacit.clone().expect("tacit judges the funnel");
        assert!(holds, "{measured}");
        assert!(measured.contains("in 200 samples"), "tacit ran as many ticks: {measured}");
        assert!(a5.claims.iter().any(|r| r.tacit.is_none() && r.claim.starts_with("the contact holds")));
        // B2's claims are tacit's list; the one MuJoCo's run (here) judges pairs, the rest are tacit's alone.
        let b2 = &rows[3].claims;
        assert!(b2.iter().any(|r| r.claim == "no controller fault" && r.mujoco.is_some() && r.tacit.is_some()));
        assert!(b2.iter().any(|r| r.claim.starts_with("grasp forces") && r.mujoco.is_none()));
        let s = section_for(Some(&dir), &|| {}).unwrap();
        assert!(s.prose.contains("<h3>a5-closed-loop-backward-pos-1khz (200 ticks; mujoco test)</h3>"));
        // A claim worded differently on the MuJoCo side is refused, not shown as two half-empty rows.
        let b2 = dir.join("b2-planar-transport").join("summary.json");
        let drifted = serde_json::json!({
            "scenario": "b2-planar-transport", "plant": "mujoco test", "steps": 200,
            "claims": [{"claim": "no fault at all", "holds": true, "measured": "0"}],
        });
        std::fs::write(&b2, drifted.to_string()).unwrap();
        let e = format!("{:#}", compare(&dir, &|| {}).unwrap_err());
        assert!(e.contains("\"no fault at all\" pairs with none of tacit's"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
