//! Scenario files refused by key before anything runs (and no output left behind).

use std::path::PathBuf;

mod common;
use common::{short_a1, tacit};

/// The shipped mobile scenarios (the manipulator's are `../manipulator`).
fn scenarios() -> PathBuf {
    common::scenarios().join("mobile")
}

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("refusals", name)
}

#[test]
fn invalid_scenario_is_refused_before_the_run_naming_the_key() {
    let dir = temp_dir("invalid");
    let sc = short_a1(&dir);
    let text = std::fs::read_to_string(&sc).unwrap().replace("rho_f0_n = 50.0", "rho_f0_n = 20.0");
    std::fs::write(&sc, text).unwrap();
    let out_dir = dir.join("out");
    let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out_dir).output().unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("follower.rho_f0_n") && err.contains("Assumption 2.1"), "{err}");
    assert!(!out_dir.exists(), "an invalid scenario must not start a run");
    let o = tacit().arg("run").arg(dir.join("missing.toml")).output().unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.toml"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A team with N ≥ 3 on the Euler step is refused by key before it runs (docs/n-followers.md §5).
#[test]
fn team_file_with_euler_and_three_robots_is_refused() {
    let dir = temp_dir("team-euler");
    let text = std::fs::read_to_string(scenarios().join("../manipulator/b4-three-robots-1d.toml")).unwrap();
    assert!(text.contains("integration = \"taylor2\""));
    let sc = dir.join("b4-euler.toml");
    std::fs::write(&sc, text.replace("integration = \"taylor2\"", "integration = \"euler\"")).unwrap();
    let o = tacit().arg("run").arg(&sc).arg("--out").arg(dir.join("out")).output().unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8(o.stderr).unwrap();
    assert!(stderr.contains("`follower[0].estimator.integration`") && stderr.contains("taylor2"), "{stderr}");
    assert!(!dir.join("out").join("summary.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
