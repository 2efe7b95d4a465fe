//! Verdicts say what they judged (SPEC, "What every command promises"): a failing claim's text names
//! every reason it fails, every claim of every kind carries its measured value on the console's line
//! and in summary.json, and a claim over a window the run did not reach, or whose bound had not
//! settled, is "not evaluated" and fails the run.

use std::path::{Path, PathBuf};
use tacit_controllers::manip::one_d::Estimator;
use tacit_sim::arms::{PlanarScenario, TeamArmScenario};
use tacit_sim::one_d::pair::{ManipMetrics, ManipScenario};
use tacit_sim::one_d::team::TeamScenario;
use tacit_sim::{LinkKind, RunOptions};

fn manip(name: &str) -> PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

/// A fresh output folder for one test.
fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-verdicts-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Options that write `summary.json` (and nothing heavy) into `dir`.
fn to(dir: &Path) -> RunOptions {
    let mut o = RunOptions::in_memory(LinkKind::InProc);
    o.out = Some(dir.to_path_buf());
    o.trace_every = 1_000_000;
    o
}

fn summary(dir: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// The claims of a summary.json, each with a measured value (panics naming the claim if it has none).
fn measured_claims(s: &serde_json::Value) -> Vec<(String, bool, String, String)> {
    s["claims"]
        .as_array()
        .expect("claims")
        .iter()
        .map(|c| {
            let text = c["claim"].as_str().unwrap().to_string();
            let measured = c["measured"].as_str().unwrap_or_else(|| panic!("`{text}` has no measured value: {c}"));
            assert!(!measured.trim().is_empty(), "`{text}`: empty measured value");
            let verdict = c["verdict"].as_str().unwrap_or(if c["holds"] == true { "holds" } else { "fails" });
            (text, c["holds"].as_bool().unwrap(), verdict.to_string(), measured.to_string())
        })
        .collect()
}

/// Scenario A's Theorem 2.1 claim is broken by a funnel violation or a lost contact: a run with no
/// violation but the contact lost on 3 ticks fails it, and its measured value says so (it used to say
/// only "0 violations in … samples, min margin …", reading like a pass).
#[test]
fn a_failing_funnel_claim_names_the_contact_failure() {
    let sc = tacit_tests::load("a1-follower-manoeuvres");
    let mut m = tacit_tests::run(&sc, LinkKind::InProc);
    assert_eq!(m.funnel_violations_after_first, 0);
    let kept = tacit_sim::mobile::claims::follower(&sc, &m);
    assert!(kept[0].holds, "{kept:?}");
    m.contact_failure_ticks = 3;
    m.first_contact_failure_s = Some(3.21);
    let c = &tacit_sim::mobile::claims::follower(&sc, &m)[0];
    assert!(!c.holds);
    assert!(c.measured.contains("contact failure on 3 ticks, the first at t = 3.21 s"), "{c:?}");
    // And both reasons when both break it.
    m.funnel_violations_after_first = 7;
    let c = &tacit_sim::mobile::claims::follower(&sc, &m)[0];
    assert!(c.measured.contains("7 violations") && c.measured.contains("contact failure"), "{c:?}");
}

/// B1's "bounded" claim is broken by a divergence or by a fault: each is named, both when both.
#[test]
fn b1_claims_name_every_reason_they_fail() {
    let sc = ManipScenario::load(&manip("b1-sinusoid-1d")).unwrap();
    let m = ManipMetrics {
        steps: 30_080,
        diverged_at_s: Some(30.08),
        fault_ticks: 12,
        first_fault_s: Some(29.5),
        funnel_violations: 4,
        max_abs_xi: 1.2,
        ..Default::default()
    };
    let claims = tacit_sim::one_d::pair::claims::manip(&sc, &m);
    let bounded = &claims[0];
    assert!(!bounded.holds);
    assert!(
        bounded.measured.contains("diverged at t = 30.08") && bounded.measured.contains("12 fault ticks"),
        "{bounded:?}"
    );
    let funnel = &claims[1];
    assert!(funnel.measured.contains("4 violations") && funnel.measured.contains("diverged"), "{funnel:?}");
}

/// Every shipped kind's claims carry a measured value in summary.json: B2 (arms), B6 (three arms),
/// B4 (an N-robot team), B1 and A; and each shipped run that held still holds.
#[test]
fn every_claim_of_every_kind_carries_its_measured_value() {
    let dir = out_dir("measured");
    let b2 = PlanarScenario::load(&manip("b2-planar-transport")).unwrap();
    let r = tacit_sim::run_arm_scenario(&b2, &to(&dir.join("b2"))).unwrap();
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    let b6 = TeamArmScenario::load(&manip("b6-three-arms-planar")).unwrap();
    let r = tacit_sim::run_team_arm_scenario(&b6, &to(&dir.join("b6"))).unwrap();
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    let b4 = TeamScenario::load(&manip("b4-three-robots-1d")).unwrap();
    let r = tacit_sim::run_team_scenario(&b4, &to(&dir.join("b4"))).unwrap();
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    let b1 = ManipScenario::load(&manip("b1-sinusoid-1d")).unwrap();
    let r = tacit_sim::run_manip_scenario(&b1, &to(&dir.join("b1"))).unwrap();
    assert!(r.failures.is_empty(), "{:?}", r.failures);
    for kind in ["b2", "b6", "b4", "b1"] {
        let claims = measured_claims(&summary(&dir.join(kind)));
        assert!(claims.len() >= 4, "{kind}: {claims:?}");
        for (text, holds, verdict, _) in &claims {
            assert!(*holds && verdict == "holds", "{kind}: `{text}` {verdict}");
        }
    }
    // B2's tracking claim carries the three coordinates' maxima.
    let b2c = measured_claims(&summary(&dir.join("b2")));
    let track = b2c.iter().find(|c| c.0.contains("at every sample") && c.0.contains("tracking")).unwrap();
    assert!(track.3.starts_with("max |p_o − p_dl| = ["), "{track:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// B4 with every follower's funnel decaying at `decay_per_s`, for `duration_s`.
fn b4_with(decay_per_s: f32, duration_s: f64) -> TeamScenario {
    let mut sc = TeamScenario::load(&manip("b4-three-robots-1d")).unwrap();
    for f in &mut sc.followers {
        if let Estimator::Ppc { decay_per_s: d, .. } = &mut f.estimator {
            *d = decay_per_s;
        }
    }
    sc.sim.duration_s = duration_s;
    sc
}

/// The (N.8) tracking claim of a team run, from its summary.json: (holds, verdict, measured).
fn tracking_claim(sc: &TeamScenario, dir: &Path) -> (bool, String, String, serde_json::Value) {
    tacit_sim::run_team_scenario(sc, &to(dir)).unwrap();
    let s = summary(dir);
    let c = s["claims"].as_array().unwrap().iter().find(|c| c["claim"].as_str().unwrap().contains("(N.8)")).unwrap();
    let measured = c["measured"].as_str().unwrap_or("").to_string();
    (c["holds"].as_bool().unwrap(), c["verdict"].as_str().unwrap().to_string(), measured, s)
}

/// The team's tracking claim (N.8) is judged against the final bound (1 − w_l)ρ_∞ over the part of
/// the last quarter where ρ is within 1% of ρ_∞. A funnel decaying at 0.05/s is at 6.2 ρ_∞ when a
/// 60 s run's last quarter starts: judged against ρ there, the claim used to hold on a run over the
/// final bound; it is not evaluated now ("too short to settle"), and the run fails.
#[test]
fn team_tracking_is_judged_against_the_final_bound_once_settled() {
    let dir = out_dir("settle");
    let slow = b4_with(0.05, 60.0);
    let (holds, verdict, measured, s) = tracking_claim(&slow, &dir.join("slow"));
    assert!(!holds, "a 60 s run with ρ at 6 ρ_∞ in its last quarter kept (N.8): {measured}");
    assert_eq!(verdict, "not evaluated", "{measured}");
    assert!(measured.contains("too short to settle"), "{measured}");
    assert_eq!(s["status"], "failed");
    // The shipped decay (1/s) settles at 8.5 s and keeps the bound.
    let (holds, verdict, measured, _) = tracking_claim(&b4_with(1.0, 60.0), &dir.join("shipped"));
    assert!(holds && verdict == "holds", "{verdict}: {measured}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A run of zero ticks judged at the claim level (the CLI refuses such a file; a library caller or a
/// truncated run can still ask): no claim of any kind holds, each is not evaluated and says why.
#[test]
fn zero_tick_runs_evaluate_no_claim() {
    let sc = tacit_tests::load("a1-follower-manoeuvres");
    let m = tacit_sim::mobile::metrics::Metrics::new(&sc);
    for c in tacit_sim::mobile::claims::all(&sc, &m) {
        assert!(!c.holds && c.measured.starts_with("not evaluated"), "A: {c:?}");
    }
    let b1 = ManipScenario::load(&manip("b1-sinusoid-1d")).unwrap();
    for c in tacit_sim::one_d::pair::claims::manip(&b1, &ManipMetrics::default()) {
        assert!(!c.holds && c.measured.starts_with("not evaluated"), "B1: {c:?}");
    }
    let dir = out_dir("zero");
    let mut b2 = PlanarScenario::load(&manip("b2-planar-transport")).unwrap();
    b2.sim.duration_s = 0.0;
    tacit_sim::run_arm_scenario(&b2, &to(&dir.join("b2"))).unwrap();
    let mut b6 = TeamArmScenario::load(&manip("b6-three-arms-planar")).unwrap();
    b6.sim.duration_s = 0.0;
    tacit_sim::run_team_arm_scenario(&b6, &to(&dir.join("b6"))).unwrap();
    let b4 = b4_with(1.0, 0.0);
    tacit_sim::run_team_scenario(&b4, &to(&dir.join("b4"))).unwrap();
    for kind in ["b2", "b6", "b4"] {
        let s = summary(&dir.join(kind));
        assert_eq!(s["status"], "failed", "{kind}: a zero-tick run passed");
        for (text, holds, _, measured) in measured_claims(&s) {
            assert!(!holds, "{kind}: `{text}` holds on zero ticks ({measured})");
            assert!(measured.contains("no sample"), "{kind}: `{text}`: {measured}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// B1's last-quarter claims are against ρ_∞ too: a run whose funnel is still shrinking there is not
/// evaluated ("too short to settle") rather than failed or passed on a bound it never reached.
#[test]
fn b1_tail_claims_need_a_settled_funnel() {
    let mut sc = ManipScenario::load(&manip("b1-sinusoid-1d")).unwrap();
    if let Estimator::Ppc { decay_per_s, .. } = &mut sc.follower.estimator {
        *decay_per_s = 0.05;
    }
    let r = tacit_sim::run_manip_scenario(&sc, &RunOptions::in_memory(LinkKind::InProc)).unwrap();
    let tails: Vec<_> = r.claims.iter().filter(|c| c.text.contains("last quarter")).collect();
    assert_eq!(tails.len(), 2, "{:?}", r.claims);
    for c in tails {
        assert!(!c.holds && c.measured.contains("too short to settle"), "{c:?}");
    }
    assert!(!r.failures.is_empty());
}

/// The (N.8) claim over a sweep of B4's funnel decay rate and run length. Judged the old way (against
/// (1 − w_l)ρ at the last quarter's start) a slow funnel passed runs over the final bound; judged now,
/// every cell whose last quarter reaches ρ within 1% of ρ_∞ keeps the final bound (1 − w_l)ρ_∞, and
/// every other cell is "not evaluated" (never "holds"). The table is printed (`--nocapture`).
#[test]
fn team_tracking_over_a_sweep_of_decay_and_length() {
    let dir = out_dir("sweep");
    let mut old_passes_over_final = 0;
    let mut evaluated = 0;
    eprintln!("decay/s  T/s   settled at/s  last-quarter max/final bound  old verdict  new verdict");
    for decay in [0.02f32, 0.05, 0.1, 0.2, 0.5, 1.0, 2.0] {
        for duration in [20.0, 60.0, 120.0, 240.0] {
            let sc = b4_with(decay, duration);
            let cell = dir.join(format!("d{decay}-t{duration}"));
            let (holds, verdict, measured, s) = tracking_claim(&sc, &cell);
            let m = &s["metrics"];
            let bound = m["track_bound_m"].as_f64().unwrap();
            let tail = m["tail_max_abs_e_track_m"].as_f64().unwrap();
            let quarter_s = 0.75 * duration;
            let rho_q = sc.rho(0, quarter_s).unwrap();
            let old_holds = tail < (1.0 - sc.leader_weight()) * rho_q;
            let settled_s = m["settled"]["rho_settled_s"].as_f64().unwrap();
            eprintln!(
                "{decay:>7} {duration:>5} {settled_s:>12.1} {:>29.2} {:>12} {verdict:>12}",
                tail / bound,
                if old_holds { "holds" } else { "FAILS" }
            );
            if old_holds && tail > bound {
                old_passes_over_final += 1;
            }
            if settled_s < duration {
                evaluated += 1;
                assert!(holds && verdict == "holds", "decay {decay}, {duration} s: {verdict}: {measured}");
            } else {
                assert_eq!(verdict, "not evaluated", "decay {decay}, {duration} s: {measured}");
                assert!(measured.contains("too short to settle"), "{measured}");
            }
            let _ = std::fs::remove_dir_all(&cell);
        }
    }
    eprintln!("{evaluated} cells evaluated; the old judge passed {old_passes_over_final} cells over the final bound");
    assert!(old_passes_over_final > 0, "the sweep no longer shows the old judge's defect");
    assert!(evaluated >= 10);
    let _ = std::fs::remove_dir_all(&dir);
}
