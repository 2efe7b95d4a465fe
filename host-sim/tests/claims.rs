//! A run judged on its claims, in each family: a file whose claim fails makes `tacit run` print
//! `[FAILS]`, record `"failed"` in summary.json and exit non-zero.

use std::path::PathBuf;

mod common;
use common::tacit;

/// The shipped mobile scenarios (the manipulator's are `../manipulator`).
fn scenarios() -> PathBuf {
    common::scenarios().join("mobile")
}

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("claims", name)
}

/// A team file whose claims fail: B5 with its `[leader.mass_adaptation]` table deleted, so every
/// robot lifts the 1 kg object believing it weighs 0.7 kg. The run itself is fine (bounded, funnels
/// kept), but the tracking bound (N.8), which assumes the true mass, fails by tens of centimetres:
/// `tacit run` prints `[FAILS]`, writes the verdicts and `"failed"` in summary.json and exits non-zero.
#[test]
fn team_run_exits_non_zero_when_a_claim_fails() {
    let dir = temp_dir("team-fails");
    let text = std::fs::read_to_string(scenarios().join("../manipulator/b5-unknown-mass-1d.toml")).unwrap();
    let cut = "[leader.mass_adaptation]\ngain = 0.02\nmin_kg = 0.25\nmax_kg = 4.0\n";
    assert!(text.contains(cut));
    let sc = dir.join("b5-no-adaptation.toml");
    std::fs::write(&sc, text.replace(cut, "")).unwrap();
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out).arg("--no-plots").output().unwrap();
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(!o.status.success(), "a failed claim must fail the run:\n{stdout}");
    assert!(stdout.contains("object mass: M̂_o = 0.7000 kg fixed"), "{stdout}");
    assert!(stdout.contains("[FAILS] |p_o − p_dl| settles within (1 − w_l)ρ"), "{stdout}");
    assert!(stdout.contains("[holds] every follower keeps |e| < ρ"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
    let claims = summary["claims"].as_array().unwrap();
    let track = claims.iter().find(|c| c["claim"].as_str().unwrap().contains("(N.8)")).unwrap();
    assert_eq!(track["holds"], false);
    assert_eq!(track["verdict"], "fails");
    let tail = summary["metrics"]["tail_max_abs_e_track_m"].as_f64().unwrap();
    assert!(tail > 0.05, "the wrong mass costs centimetres: {tail} m");
    let failures = summary["failures"].as_array().unwrap();
    assert!(failures.iter().any(|f| f.as_str().unwrap().contains("(N.8)")), "{failures:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Scenario A: A8 at 1.2 m/s, past the speed at which the study finds the follower's funnel breaks,
/// is judged on every claim of its kind: `[FAILS]` on the funnel, a non-zero exit, and the claims
/// in `summary.json`.
#[test]
fn mobile_run_exits_non_zero_when_a_claim_fails() {
    let dir = temp_dir("mobile-fails");
    let text = std::fs::read_to_string(scenarios().join("a8-closed-loop-tracking.toml")).unwrap();
    assert!(text.contains("speed_x_mps = 0.2\n"));
    let sc = dir.join("a8-fast.toml");
    std::fs::write(&sc, text.replace("speed_x_mps = 0.2\n", "speed_x_mps = 1.2\n")).unwrap();
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out).arg("--no-plots").output().unwrap();
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(!o.status.success(), "a failed claim must fail the run:\n{stdout}");
    assert!(stdout.contains("[FAILS] 0 < F − F_d < ρ_f and |T| < ρ_τ at every sample after the first"), "{stdout}");
    assert!(stdout.contains("[holds] |φ_l| < π/2 throughout"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
    let claims = summary["claims"].as_array().unwrap();
    assert_eq!(claims.len(), 5, "{claims:?}");
    let funnel = claims.iter().find(|c| c["claim"].as_str().unwrap().contains("Theorem 2.1")).unwrap();
    assert_eq!(funnel["holds"], false);
    assert!(funnel["measured"].as_str().unwrap().contains("violations"));
    assert!(summary["failures"].as_array().unwrap().iter().any(|f| f.as_str().unwrap().contains("Theorem 2.1")));
    // The shipped file itself holds every claim and exits 0.
    let ok = tacit()
        .arg("run")
        .arg(scenarios().join("a8-closed-loop-tracking.toml"))
        .arg("--out")
        .arg(dir.join("ok"))
        .arg("--no-plots")
        .output()
        .unwrap();
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stdout));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("ok").join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "ok");
    assert!(summary["claims"].as_array().unwrap().iter().all(|c| c["holds"] == true));
    let _ = std::fs::remove_dir_all(&dir);
}

/// B1: a funnel too narrow for its gain (ρ_∞ = 0.002 m, k = 1 m/s, the cell where study 3 finds it
/// broken) fails Theorem 3.1's claim, and the run exits non-zero.
#[test]
fn manip_run_exits_non_zero_when_a_claim_fails() {
    let dir = temp_dir("manip-fails");
    let text = std::fs::read_to_string(scenarios().join("../manipulator/b1-sinusoid-1d.toml")).unwrap();
    let mut t: toml::Table = text.parse().unwrap();
    let est = t["follower"]["estimator"].as_table().unwrap().clone();
    let mut est = est;
    est.insert("rho_inf_m".into(), toml::Value::Float(0.002));
    est.insert("gain_mps".into(), toml::Value::Float(1.0));
    t["follower"].as_table_mut().unwrap().insert("estimator".into(), toml::Value::Table(est));
    let sc = dir.join("b1-narrow.toml");
    std::fs::write(&sc, toml::to_string(&t).unwrap()).unwrap();
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out).arg("--no-plots").output().unwrap();
    let stdout = String::from_utf8(o.stdout).unwrap();
    assert!(!o.status.success(), "a failed claim must fail the run:\n{stdout}");
    assert!(stdout.contains("[FAILS] |e| < ρ at every sample (Theorem 3.1)"), "{stdout}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "failed");
    let claims = summary["claims"].as_array().unwrap();
    assert!(claims.iter().any(|c| c["claim"].as_str().unwrap().contains("Theorem 3.1") && c["holds"] == false));
    let _ = std::fs::remove_dir_all(&dir);
}
