//! The `tacit` binary as a user runs it.

use std::path::{Path, PathBuf};
use std::process::Command;

fn tacit() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tacit"))
}

fn scenarios() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/mobile")
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A1 shortened to 2 s, so the test is quick.
fn short_a1(dir: &Path) -> PathBuf {
    let text = std::fs::read_to_string(scenarios().join("a1-follower-manoeuvres.toml")).unwrap();
    let text = text.replace("duration_s = 25.0", "duration_s = 2.0");
    assert!(text.contains("duration_s = 2.0"));
    let p = dir.join("a1-short.toml");
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn list_shows_every_shipped_scenario_on_one_line() {
    let out = tacit().arg("list").output().unwrap();
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    // One line per shipped file, whatever their number.
    let shipped: usize = ["mobile", "manipulator"]
        .iter()
        .map(|d| {
            std::fs::read_dir(scenarios().join("..").join(d))
                .unwrap()
                .filter(|e| e.as_ref().unwrap().path().extension().is_some_and(|x| x == "toml"))
                .count()
        })
        .sum();
    assert_eq!(lines.len(), shipped, "{text}");
    assert!(shipped >= 23, "{shipped} files");
    for name in [
        "a1-follower-manoeuvres.toml",
        "a5-closed-loop-backward-pos-1khz.toml",
        "a5-closed-loop-backward-pos-robot.toml",
        "a8-closed-loop-tracking.toml",
        "a9-closed-loop-tracking-backward.toml",
        "b1-sinusoid-1d-baseline.toml",
        "b2-planar-transport.toml",
        "b3-spatial-transport.toml",
        "b4-three-robots-1d.toml",
        "b5-unknown-mass-1d.toml",
        "b2-unknown-mass-vertical.toml",
        "b6-three-arms-planar.toml",
        "b6-three-arms-horizontal.toml",
        "a1-follower-manoeuvres-robot.toml",
        "a5-closed-loop-backward-pos-robot-500hz.toml",
    ] {
        // Each line starts with the name `tacit run` takes: the file's stem.
        let stem = name.strip_suffix(".toml").unwrap();
        assert_eq!(lines.iter().filter(|l| l.split_whitespace().next() == Some(stem)).count(), 1, "{stem} in {text}");
    }
    assert!(!text.contains("INVALID"), "{text}");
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

#[test]
fn qemu_link_without_images_or_emulator_says_how_to_get_them() {
    let dir = temp_dir("qemu-missing");
    let sc = short_a1(&dir);
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--images"])
        .arg(dir.join("no-images"))
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("not found") && err.contains("cargo xtask firmware"), "{err}");

    // Images present (empty stand-ins suffice: QEMU is looked for first), emulator missing.
    let imgs = dir.join("imgs");
    std::fs::create_dir_all(&imgs).unwrap();
    for i in ["leader", "follower"] {
        std::fs::write(imgs.join(i), b"").unwrap();
    }
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--qemu", "/nonexistent/qemu-system-arm", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("/nonexistent/qemu-system-arm") && err.contains("apt-get install qemu-system-arm"), "{err}");

    // The semihosting channel on a board it has no images for: refused before anything starts,
    // with no output folder left behind.
    let o = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--channel", "semihosting", "--machine", "ast1030-evb", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out-ast"))
        .output()
        .unwrap();
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("semihosting channel's images are built for mps2-an386, not ast1030-evb"), "{err}");
    assert!(!dir.join("out-ast").join("trace.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// QEMU processes die with the run when it is interrupted.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn ctrl_c_stops_every_qemu() {
    let dir = temp_dir("ctrl-c");
    // A private copy of the images, so that only this test's QEMUs match the search below.
    let src = tacit_sim::link::qemu::default_image_dir();
    let imgs = dir.join("images");
    std::fs::create_dir_all(&imgs).unwrap();
    for i in ["leader", "follower"] {
        std::fs::copy(src.join(i), imgs.join(i)).expect("build the images with `cargo xtask firmware`");
    }
    let sc = scenarios().join("a5-closed-loop-backward-pos-1khz.toml");
    let mut child = tacit()
        .arg("run")
        .arg(&sc)
        .args(["--link", "qemu", "--no-plots", "--images"])
        .arg(&imgs)
        .arg("--out")
        .arg(dir.join("out"))
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let running = || {
        let o = Command::new("pgrep").arg("-f").arg(format!("kernel {}", imgs.display())).output().unwrap();
        String::from_utf8_lossy(&o.stdout).lines().count()
    };
    let start = std::time::Instant::now();
    while running() < 2 {
        assert!(start.elapsed().as_secs() < 20, "the two QEMUs never started");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    std::thread::sleep(std::time::Duration::from_millis(500));
    Command::new("kill").arg("-INT").arg(child.id().to_string()).status().unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "an interrupted run exits 130");
    let start = std::time::Instant::now();
    while running() > 0 {
        assert!(start.elapsed().as_secs() < 5, "QEMU outlived the interrupted run");
        std::thread::sleep(std::time::Duration::from_millis(50));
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

/// `tacit sweep` in two shards and `tacit sweep-merge` give the same CSV as one unsharded sweep.
#[test]
fn sweep_in_shards_merges_to_the_unsharded_study() {
    let dir = temp_dir("sweep");
    // A1 over its first 12 s, where ρ_f has narrowed to about 0.2 N.
    let text = std::fs::read_to_string(short_a1(&dir)).unwrap().replace("duration_s = 2.0", "duration_s = 12.0");
    let sc = dir.join("a1-12s.toml");
    std::fs::write(&sc, text).unwrap();
    let sweep = |extra: &[&str], out: &Path| {
        let mut c = tacit();
        c.args(["sweep"]).arg(&sc).args([
            "--param",
            "follower.k_f_mps=0.1..0.3:3",
            "--param",
            "sim.control_rate_hz=1000,5000",
        ]);
        c.args(extra).arg("--out").arg(out);
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let whole = dir.join("whole");
    let text = sweep(&[], &whole);
    assert!(text.contains("6 points"), "{text}");
    let shards = dir.join("shards");
    sweep(&["--shard", "1/2"], &shards);
    sweep(&["--shard", "2/2"], &shards);
    let merge = |files: &[&str]| {
        let mut c = tacit();
        c.arg("sweep-merge");
        for f in files {
            c.arg(shards.join(f));
        }
        c.output().unwrap()
    };
    let lone = merge(&["sweep-1-of-2.csv"]);
    assert!(!lone.status.success());
    assert!(String::from_utf8_lossy(&lone.stderr).contains("shards missing: 2/2"));
    let ok = merge(&["sweep-2-of-2.csv", "sweep-1-of-2.csv"]);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let a = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let b = std::fs::read_to_string(shards.join("sweep.csv")).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.lines().count(), 7);
    // At 1 kHz the thesis's gains break the funnel; at 5 kHz they hold.
    let rows: Vec<Vec<&str>> = a.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][1..3], ["0.1", "1000"]);
    assert_ne!(rows[0][3], "0", "funnel violations at 1 kHz");
    assert_eq!(rows[1][3], "0", "no violations at 5 kHz");
    assert!(whole.join("sweep.png").is_file() && whole.join("sweep.svg").is_file());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn sweep_refuses_unknown_keys_and_bad_grids_by_name() {
    let dir = temp_dir("sweep-bad");
    let sc = short_a1(&dir);
    for (param, says) in [
        ("follower.k_f=0.1..0.2:2", "no key `k_f` under `follower`"),
        ("follower.k_f_mps=0.1..0.2", "missing the count"),
        ("follower.k_f_mps=-1,0.1", "k_f_mps"),
        ("sim.substeps=1.5", "integer"),
    ] {
        let o = tacit().arg("sweep").arg(&sc).args(["--param", param, "--out"]).arg(&dir).output().unwrap();
        assert!(!o.status.success(), "{param} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{param}: {err}");
    }
    let _ = std::fs::remove_dir_all(dir);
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

/// An installed `tacit` whose checkout is gone (`TACIT_IGNORE_CHECKOUT=1`), run from a folder with no
/// scenarios in it: it lists the shipped scenarios from its built-in copy (unpacked into
/// `$XDG_DATA_HOME`, byte for byte the checkout's files), and runs one named by its name.
#[test]
fn an_installed_tacit_works_from_anywhere() {
    let home = temp_dir("installed");
    let data = home.join("data");
    let run = |args: &[&str]| {
        let o = tacit()
            .current_dir(&home)
            .env("TACIT_IGNORE_CHECKOUT", "1")
            .env("XDG_DATA_HOME", &data)
            .env_remove("TACIT_SCENARIO_DIR")
            .args(args)
            .output()
            .unwrap();
        (
            o.status.success(),
            String::from_utf8_lossy(&o.stdout).into_owned(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (ok, stdout, stderr) = run(&["list"]);
    assert!(ok, "{stderr}");
    let unpacked = data.join("tacit-0.1.0/scenarios");
    assert!(stderr.contains("unpacked"), "{stderr}");
    let shipped: Vec<PathBuf> = tacit_sim::scenario_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios"));
    assert_eq!(stdout.lines().count(), shipped.len(), "{stdout}");
    for f in &shipped {
        let rel = f.strip_prefix(Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios")).unwrap();
        assert_eq!(std::fs::read(unpacked.join(rel)).unwrap(), std::fs::read(f).unwrap(), "{}", rel.display());
    }
    // A second run finds them in place and says nothing.
    let (ok, _, stderr) = run(&["list"]);
    assert!(ok && !stderr.contains("unpacked"), "{stderr}");
    // By name, and by the checkout-relative path the README uses.
    for arg in ["a2-open-loop-forward", "scenarios/mobile/a2-open-loop-forward.toml"] {
        let (ok, stdout, stderr) = run(&["run", arg, "--no-plots", "--out", "o"]);
        assert!(ok, "{arg}: {stderr}");
        assert!(stderr.contains("using the shipped"), "{stderr}");
        assert!(stdout.contains("a2-open-loop-forward:"), "{stdout}");
        assert!(home.join("o/summary.json").is_file());
    }
    // A name that is nothing still gets the loader's message.
    let (ok, _, stderr) = run(&["run", "no-such-scenario"]);
    assert!(!ok && stderr.contains("no-such-scenario"), "{stderr}");
    let _ = std::fs::remove_dir_all(home);
}
