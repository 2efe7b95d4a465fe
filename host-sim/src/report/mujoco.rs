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

fn mujoco_summary(dir: &Path, scenario: &str) -> Result<MujocoSummary> {
    let p = dir.join(scenario).join("summary.json");
    let text = std::fs::read_to_string(&p).with_context(|| {
        format!(
            "cannot read {}: run `python3 sims/mujoco/compare.py --out {}` first (it needs `pip install ./python \
             \"mujoco>=3.2,<4\"`)",
            p.display(),
            dir.display()
        )
    })?;
    let s: MujocoSummary =
        serde_json::from_str(&text).with_context(|| format!("{}: not a MuJoCo run's summary", p.display()))?;
    if s.scenario != scenario {
        bail!("{}: the run of {:?}, expected {scenario:?}", p.display(), s.scenario);
    }
    if s.steps == 0 {
        bail!("{}: a run of 0 ticks has nothing to compare", p.display());
    }
    Ok(s)
}

/// tacit's claims on `rel`, run in-process over `steps` ticks.
fn tacit_claims(rel: &str, steps: u64) -> Result<Vec<Claim>> {
    let (text, origin) = read(rel)?;
    if rel.starts_with("mobile/") {
        let mut sc = crate::Scenario::parse(&text, &origin)?;
        sc.sim.duration_s = steps as f64 / sc.sim.control_rate_hz;
        let run = super::gallery::run_mobile(&sc)?;
        Ok(crate::mobile::claims::all(&sc, &run.metrics))
    } else {
        let mut sc = crate::arms::PlanarScenario::parse(&text, &origin)?;
        sc.sim.duration_s = steps as f64 / sc.sim.control_rate_hz;
        let m = crate::arms::run(&sc, crate::LinkKind::InProc, &crate::link::qemu::QemuOptions::default(), |_| {})?;
        let claims = crate::arms::claims(&sc, &m);
        Ok(claims.into_iter().map(|(text, holds, measured)| Claim { text, holds, measured }).collect())
    }
}

/// The scenario's name, from its file.
fn scenario_name(rel: &str) -> Result<String> {
    let (text, _) = read(rel)?;
    let doc: toml::Table = text.parse().with_context(|| format!("{rel}: not TOML"))?;
    doc.get("name").and_then(|v| v.as_str()).map(str::to_string).with_context(|| format!("{rel}: no name"))
}

/// Every file of [`FILES`] on both plants, MuJoCo's read from `dir`.
pub fn compare(dir: &Path, tick: &(dyn Fn() + Sync)) -> Result<Vec<Comparison>> {
    FILES
        .iter()
        .map(|rel| {
            let name = scenario_name(rel)?;
            let mj = mujoco_summary(dir, &name)?;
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
             <code>tacit report --mujoco out/mujoco</code>. The README's MuJoCo section says what differs and why.",
            Vec::new(),
        ));
    };
    let rows = compare(dir, tick)?;
    let mut prose = String::from(
        "The same controllers, unchanged, on two plants: tacit's own (kinematic unicycles with the compliant contact; \
         B2's rigid closed chain) and MuJoCo's (sims/mujoco/: wheeled robots on friction contacts with PI wheel \
         drives at 30 Hz bandwidth and frictionless casters; B2's chains built from the file's DH table holding the \
         bar through stiff grasps of 2·10⁴ N/m). Each tacit run covers the ticks MuJoCo's did. A claim only one plant \
         judges says so. The README's MuJoCo section explains the differences (drive stiffness, wheel slip at the \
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

    #[test]
    fn a_short_mujoco_run_is_compared_with_an_equally_short_tacit_run() {
        // A summary as compare.py writes it, for 200 ticks of A5-1khz: tacit's side runs 200 ticks too,
        // and its funnel claim pairs with MuJoCo's by text.
        let dir = std::env::temp_dir().join(format!("tacit-mujoco-short-{}", std::process::id()));
        let funnel = "0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the first (Theorem 2.1)";
        for rel in FILES {
            let name = scenario_name(rel).unwrap();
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
