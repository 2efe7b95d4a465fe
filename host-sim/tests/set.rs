//! `--set KEY=VALUE`: applied to the scenario's TOML before its family loads it, on every command
//! that takes a scenario; refused with the key named and exit 2; recorded in the run's folder.

use std::path::{Path, PathBuf};
use std::process::Output;
mod common;
use common::{edited, said, scenarios, tacit};

const A5: &str = "a5-closed-loop-backward-pos-1khz";

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("set", name)
}

fn run_into(out: &Path, scenario: &std::ffi::OsStr, sets: &[&str]) -> Output {
    let mut c = tacit();
    c.arg("run").arg(scenario).args(["--no-plots", "--out"]).arg(out);
    for s in sets {
        c.args(["--set", s]);
    }
    c.output().unwrap()
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn a_set_changes_the_run_as_the_same_edit_of_the_file_does() {
    let dir = temp_dir("applies");
    let short = ["sim.duration_s=1.0"];
    let plain = run_into(&dir.join("plain"), A5.as_ref(), &short);
    assert_eq!(plain.status.code(), Some(1), "{}", said(&plain)); // 1 s: the claims cannot settle
    let set = run_into(&dir.join("set"), A5.as_ref(), &["sim.duration_s=1.0", "follower.k_f_mps=0.3"]);
    assert_eq!(set.status.code(), Some(1), "{}", said(&set));
    let file = edited(
        &dir,
        &format!("mobile/{A5}.toml"),
        "a5-edited.toml",
        &[("duration_s = 40.0", "duration_s = 1.0"), ("k_f_mps = 0.5", "k_f_mps = 0.3")],
    );
    let by_file = run_into(&dir.join("file"), file.as_os_str(), &[]);
    assert_eq!(by_file.status.code(), Some(1), "{}", said(&by_file));
    let trace = |d: &str| read(&dir.join(d).join("trace.csv"));
    assert_ne!(trace("plain"), trace("set"), "k_f_mps=0.3 changed nothing");
    assert_eq!(trace("set"), trace("file"), "--set and the edited file ran differently");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_folder_records_the_overrides_and_the_effective_scenario_which_reproduces_the_run() {
    let dir = temp_dir("recorded");
    let sets = ["sim.duration_s=0.5", "leader.eigenvalues_per_s=[-0.6, -0.5, -0.4]"];
    let o = run_into(&dir.join("a"), A5.as_ref(), &sets);
    assert!(o.status.code() == Some(0) || o.status.code() == Some(1), "{}", said(&o));
    let summary: serde_json::Value = serde_json::from_str(&read(&dir.join("a/summary.json"))).unwrap();
    assert_eq!(
        summary["overrides"],
        serde_json::json!(["sim.duration_s=0.5", "leader.eigenvalues_per_s=[-0.6, -0.5, -0.4]"])
    );
    assert_eq!(summary["scenario_file"], "scenario.toml");
    let effective = read(&dir.join("a/scenario.toml"));
    let original = read(&scenarios().join(format!("mobile/{A5}.toml")));
    assert!(effective.contains("eigenvalues_per_s = [-0.6, -0.5, -0.4]"), "{effective}");
    // The file's comments are kept: only the set lines differ.
    let changed: Vec<(&str, &str)> = original.lines().zip(effective.lines()).filter(|(a, b)| a != b).collect();
    assert_eq!(changed.len(), 2, "{changed:?}");
    let again = run_into(&dir.join("b"), dir.join("a/scenario.toml").as_os_str(), &[]);
    assert_eq!(o.status.code(), again.status.code(), "{}", said(&again));
    assert_eq!(read(&dir.join("a/trace.csv")), read(&dir.join("b/trace.csv")));
    let plain: serde_json::Value = serde_json::from_str(&read(&dir.join("b/summary.json"))).unwrap();
    assert_eq!(plain["overrides"], serde_json::json!([]));
    assert!(!dir.join("b/scenario.toml").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `tacit check A5 --set …`: its exit code and what it printed.
fn check(sets: &[&str]) -> (Option<i32>, String) {
    let mut c = tacit();
    c.args(["check", A5]);
    for s in sets {
        c.args(["--set", s]);
    }
    let o = c.output().unwrap();
    (o.status.code(), said(&o))
}

#[test]
fn a_refused_set_names_its_key_and_exits_2() {
    let (code, out) = check(&["follower.k_f_mps=0.3", "leader.internal_wrench=[-10,0,0]"]);
    assert_eq!(code, Some(2), "{out}"); // A5's leader has no such key
    assert!(out.contains("`leader.internal_wrench` is not a key this scenario takes"), "{out}");
    let cases: [(&str, &[&str]); 6] = [
        ("follower.k_f_mp=0.3", &["`follower.k_f_mp` is not a key", "did you mean `follower.k_f_mps`?"]),
        ("follower.k_f_mps=-1", &["`follower.k_f_mps` must be > 0"]),
        ("follower.k_f_mps=\"fast\"", &["k_f_mps = \"fast\"", "invalid type: string"]),
        ("follower.rho_f0_n=1.0", &["`follower.rho_f0_n` Assumption 2.1 violated"]),
        ("leader.eigenvalues_per_s.3=-1", &["`leader.eigenvalues_per_s` has 3 elements; there is no element 3"]),
        ("follower.k_f_mps.x=1", &["`follower.k_f_mps` is a float, not a table or an array"]),
    ];
    for (set, says) in cases {
        let (code, out) = check(&[set]);
        assert_eq!(code, Some(2), "--set {set}: {out}");
        for s in says {
            assert!(out.contains(s), "--set {set}: `{s}` not in\n{out}");
        }
    }
    // Usage errors (clap's): no `=`, a value that is not TOML, an empty part of the key.
    for (set, says) in [
        ("follower.k_f_mps", "expected KEY=VALUE"),
        ("follower.k_f_mps=fast", "a string is quoted"),
        ("follower..k=1", "must be a dotted TOML path"),
    ] {
        let (code, out) = check(&[set]);
        assert_eq!(code, Some(2), "--set {set}: {out}");
        assert!(out.contains(says), "--set {set}: `{says}` not in\n{out}");
    }
    assert_eq!(check(&["follower.k_f_mps=0.3", "leader.eigenvalues_per_s.0=-0.6"]).0, Some(0));
}

#[test]
fn every_command_that_takes_a_scenario_takes_set() {
    let dir = temp_dir("commands");
    let b1 = scenarios().join("manipulator/b1-sinusoid-1d.toml");
    let b1 = b1.to_str().unwrap();
    let out = dir.join("o");
    let out = out.to_str().unwrap();
    let commands: [Vec<&str>; 7] = [
        vec!["run", A5, "--no-plots", "--out", out],
        vec!["check", A5],
        vec!["sweep", A5, "--param", "follower.k_tau_radps=0.1,0.2", "--out", out],
        vec!["robustness", A5, "--out", out],
        vec!["rate-study", A5, "--rates-hz", "1000"],
        vec!["compare", b1, b1, "--out", out],
        vec!["free-run", A5, "--seconds", "0.1", "--out", out],
    ];
    for args in &commands {
        let o = tacit().args(args).args(["--set", "follower.k_f_mp=0.3"]).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", said(&o));
        let text = said(&o);
        assert!(text.contains("`follower.k_f_mp` is not a key"), "{args:?}: {text}");
    }
    assert!(!dir.join("o").exists(), "a refused --set wrote an output folder");
    // And a set they take is applied: the sweep's study records the overridden text.
    let o = tacit()
        .args(["sweep", A5, "--param", "follower.k_tau_radps=0.1", "--out", out])
        .args(["--set", "sim.duration_s=0.2", "--set", "follower.k_f_mps=0.3"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", said(&o));
    let spec: serde_json::Value = serde_json::from_str(&read(&dir.join("o/sweep.json"))).unwrap();
    let text = spec["spec"]["text"].as_str().or(spec["text"].as_str()).unwrap_or_else(|| panic!("{spec}"));
    assert!(text.contains("k_f_mps = 0.3") && text.contains("duration_s = 0.2"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
