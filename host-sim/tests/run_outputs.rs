//! What `tacit run` writes, in each family: the trace (thinned above 1 kHz, with its units
//! sidecar), the summary, the plots and the animation, and what it prints.

use std::path::PathBuf;

mod common;
use common::{short_a1, tacit};

/// The shipped mobile scenarios (the manipulator's are `../manipulator`).
fn scenarios() -> PathBuf {
    common::scenarios().join("mobile")
}

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("run", name)
}

/// Without `--trace-every` a run above 1 kHz keeps at most 1,000 rows per simulated second (every
/// ⌈rate / 1000⌉-th tick and the last), says so on stderr, and writes the units sidecar beside the
/// trace; `trace.mcap` only with `--mcap`.
#[test]
fn the_default_trace_keeps_1000_rows_per_second_and_the_last_tick() {
    let dir = temp_dir("default-every");
    let sc = short_a1(&dir);
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("one row every 5 ticks") && err.contains("--trace-every 1"), "{err}");
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let ts: Vec<f64> = trace.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    // 2 s at 5 kHz: ticks 0, 5, …, 9995 and the last, 9999.
    assert_eq!(ts.len(), 2001);
    assert_eq!(ts[1], 5.0 / 5000.0);
    assert_eq!(*ts.last().unwrap(), 9999.0 / 5000.0);
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trace.columns.json")).unwrap()).unwrap();
    let names: Vec<&str> = sidecar["columns"].as_array().unwrap().iter().map(|c| c["name"].as_str().unwrap()).collect();
    assert_eq!(names.join(","), trace.lines().next().unwrap());
    assert!(!out.join("trace.mcap").exists());
    // At 1 kHz nothing is thinned, and nothing is said.
    let b1 = dir.join("b1-short.toml");
    let text = std::fs::read_to_string(scenarios().join("../manipulator/b1-sinusoid-1d.toml")).unwrap();
    std::fs::write(&b1, text.replace("duration_s = 60.0", "duration_s = 1.0")).unwrap();
    let o = tacit().arg("run").arg(&b1).args(["--no-plots", "--mcap", "--out"]).arg(&out).output().unwrap();
    assert!(!String::from_utf8_lossy(&o.stderr).contains("one row every"));
    assert_eq!(std::fs::read_to_string(out.join("trace.csv")).unwrap().lines().count(), 1001);
    assert!(out.join("trace.mcap").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn run_writes_trace_summary_and_plots() {
    let dir = temp_dir("run");
    let sc = short_a1(&dir);
    let out_dir = dir.join("out");
    for link in ["inproc", "bytes"] {
        let o = tacit()
            .args(["run"])
            .arg(&sc)
            .args(["--link", link, "--trace-every", "1", "--out"])
            .arg(&out_dir)
            .output()
            .unwrap();
        // 2 s is too short for the follower to align (2.23): that claim fails, the run says so and
        // exits non-zero, and everything is still written.
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(!o.status.success() && stdout.contains("[FAILS] the follower aligns"), "{stdout}");
        assert!(stdout.contains("[holds] 0 < F − F_d < ρ_f"), "{stdout}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("the run failed (2 reasons"), "{stdout}");
        let trace = std::fs::read_to_string(out_dir.join("trace.csv")).unwrap();
        let mut lines = trace.lines();
        assert_eq!(
            lines.next().unwrap(),
            "t,x_l,y_l,theta_l,x_f,y_f,theta_f,theta,L,phi_l,phi_f,F,T,u_l,r_l,u_f,r_f,xi_f,xi_tau,rho_f,rho_tau,status_l,status_f"
        );
        // One row per control tick: 2 s at 5 kHz.
        assert_eq!(lines.clone().count(), 10_000);
        let first: Vec<f64> = lines.next().unwrap().split(',').map(|v| v.parse().unwrap()).collect();
        assert_eq!(first.len(), 23);
        assert_eq!(first[0], 0.0);
        assert!((first[11] - 40.0).abs() < 1e-9, "F(0) = {}", first[11]);
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap()).unwrap();
        for key in [
            "scenario",
            "link",
            "control_rate_hz",
            "steps",
            "wall_s",
            "steps_per_s",
            "funnel_violations",
            "max_abs_phi_l",
            "final",
        ] {
            assert!(summary.get(key).is_some(), "summary.json lacks {key}");
        }
        assert_eq!(summary["link"], link);
        assert_eq!(summary["steps"], 10_000);
        assert_eq!(summary["funnel_violations"], 0);
        assert_eq!(summary["status"], "failed");
        assert_eq!(summary["claims"].as_array().unwrap().len(), 3, "A1's scripted leader: the follower's three");
        assert!(summary["final"]["x_l_m"].as_f64().unwrap() > 2.0);
        for png in ["trajectories.png", "funnels.png", "phi_l.png", "inputs.png"] {
            let bytes = std::fs::read(out_dir.join(png)).unwrap();
            assert!(bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG"), "{png}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn team_run_prints_per_follower_and_mass_metrics_and_writes_the_n_robot_trace() {
    let dir = temp_dir("team");
    let out = dir.join("out");
    for (file, needles) in [
        (
            "b4-three-robots-1d.toml",
            &["3 robots", "follower 1:", "follower 2:", "(1 − w_l)ρ_∞", "load-share residual"][..],
        ),
        (
            "b5-unknown-mass-1d.toml",
            &["2 robots", "follower 1:", "object mass: M̂_o 0.7000 ->", "projection active on"][..],
        ),
    ] {
        // The full 60 s: the last-quarter claims are over the settled funnel (a team run takes < 1 s).
        let sc = scenarios().join("../manipulator").join(file);
        let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out).arg("--trace-every").arg("30").output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        let stdout = String::from_utf8(o.stdout).unwrap();
        for n in needles {
            assert!(stdout.contains(n), "{file}: no `{n}` in\n{stdout}");
        }
        let summary: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
        for key in ["kappa", "track_bound_m", "followers", "mass", "max_follower_disagreement_m"] {
            assert!(summary["metrics"].get(key).is_some(), "{file}: summary.json lacks metrics.{key}");
        }
        assert_eq!(summary["status"], "ok", "{file}");
        let claims = summary["claims"].as_array().unwrap();
        assert!(claims.len() >= 5 && claims.iter().all(|c| c["holds"] == true), "{file}: {claims:?}");
        assert!(!stdout.contains("[FAILS]") && stdout.contains("[holds] |p_o − p_dl| settles within"), "{stdout}");
        let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
        assert_eq!(trace.lines().count(), 2002);
    }
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    assert_eq!(
        trace.lines().next().unwrap(),
        "t,p_o,v_o,p_dl,e_track,m_hat,p_df1,e_est1,rho1,F_l,F_f1,U_l,U_f1,status_l,status_f1"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn manipulator_run_writes_the_one_coordinate_trace() {
    let dir = temp_dir("b1");
    let text = std::fs::read_to_string(scenarios().join("../manipulator/b1-sinusoid-1d.toml")).unwrap();
    let text = text.replace("duration_s = 60.0", "duration_s = 2.0");
    let sc = dir.join("b1-short.toml");
    std::fs::write(&sc, text).unwrap();
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).arg("--out").arg(&out).output().unwrap();
    // 2 s is too short for the last-quarter claims (the estimate still converging): they fail, the
    // run exits non-zero, and everything is still written.
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(!o.status.success() && stdout.contains("[FAILS] |p_dl − p_df| settles within ρ_∞ = 0.0100 m"), "{stdout}");
    assert!(stdout.contains("[holds] |e| < ρ at every sample (Theorem 3.1)"), "{stdout}");
    let trace = std::fs::read_to_string(out.join("trace.csv")).unwrap();
    let mut lines = trace.lines();
    assert_eq!(lines.next().unwrap(), "t,p_o,v_o,p_dl,p_df,e_track,e_est,rho,F_l,F_f,U_l,U_f,status_l,status_f");
    assert_eq!(lines.count(), 2000);
    for f in ["summary.json", "errors.png", "forces.png"] {
        assert!(out.join(f).is_file(), "{f}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `--animate` writes the player and the GIF beside the trace; the next run without it removes them.
#[test]
fn run_animate_writes_the_player_and_the_gif() {
    let dir = temp_dir("animate");
    let sc = short_a1(&dir);
    let out = dir.join("out");
    let o = tacit().arg("run").arg(&sc).args(["--no-plots", "--animate", "--out"]).arg(&out).output().unwrap();
    let stdout = String::from_utf8(o.stdout).unwrap();
    for f in ["animation.html", "animation.gif"] {
        assert!(stdout.contains(&format!("wrote {}", out.join(f).display())), "{stdout}");
    }
    let html = std::fs::read_to_string(out.join("animation.html")).unwrap();
    assert!(html.starts_with("<!doctype html>") && html.contains("\"name\":\"a1-follower-manoeuvres\""));
    let gif = std::fs::read(out.join("animation.gif")).unwrap();
    assert!(gif.starts_with(b"GIF89a") && gif.len() > 10_000, "{} bytes", gif.len());
    tacit().arg("run").arg(&sc).args(["--no-plots", "--out"]).arg(&out).output().unwrap();
    assert!(out.join("trace.csv").is_file());
    assert!(!out.join("animation.html").exists() && !out.join("animation.gif").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
