//! `tacit run --animate`: the HTML player in a real browser (headless Chromium, Debian's `chromium`).
//!
//! The player reads `#t=…` and `?play=1&speed=…` from its URL and writes its state (the time and each
//! robot's x, y, θ) into `<pre id="state">`; Chromium's `--dump-dom` prints the page after
//! `--virtual-time-budget` of simulated time, and the test compares the robots with `trace.csv`.
//!
//! Without Chromium the test is skipped, with a message, except under CI (`CI` set), where it fails:
//! `cargo xtask ci` installs the package.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use tacit_sim::RunOptions;

/// The browser: `$TACIT_CHROMIUM`, or `chromium` / `chromium-browser` on the PATH.
fn chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("TACIT_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    std::env::split_paths(&path).flat_map(|d| ["chromium", "chromium-browser"].map(|b| d.join(b))).find(|p| p.is_file())
}

fn in_ci() -> bool {
    std::env::var("CI").is_ok_and(|v| !v.is_empty() && v != "false" && v != "0")
}

/// One row of trace.csv: t, then (x, y, θ) of the leader and the follower.
type Row = [f64; 7];

fn read_trace(p: &Path) -> Vec<Row> {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let cols = ["t", "x_l", "y_l", "theta_l", "x_f", "y_f", "theta_f"].map(col);
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            cols.map(|c| f[c].parse::<f64>().unwrap())
        })
        .collect()
}

/// The row nearest `t`.
fn row_at(trace: &[Row], t: f64) -> Row {
    let i = trace.partition_point(|r| r[0] < t).min(trace.len() - 1);
    let j = i.saturating_sub(1);
    if (trace[j][0] - t).abs() < (trace[i][0] - t).abs() {
        trace[j]
    } else {
        trace[i]
    }
}

fn wrap(a: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    a - tau * (a / tau).round()
}

/// Loads `url` in headless Chromium for `budget_ms` of virtual time and returns the player's state.
fn state(browser: &Path, url: &str, budget_ms: u32) -> serde_json::Value {
    let profile = std::env::temp_dir().join(format!("tacit-chromium-{}-{budget_ms}-{}", std::process::id(), url.len()));
    let _ = std::fs::remove_dir_all(&profile);
    let mut child = Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-quic",
            "--no-first-run",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--window-size=1000,900",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .arg("--dump-dom")
        .arg(url)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap_or_else(|e| panic!("cannot start {}: {e}", browser.display()));
    // Read as it comes: the page (its data inline) is larger than a pipe holds.
    let mut stdout = child.stdout.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut buf = Vec::new();
        std::io::Read::read_to_end(&mut stdout, &mut buf).map(|_| buf)
    });
    let start = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if start.elapsed() > Duration::from_secs(60) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{}: no answer within 60 s for {url}", browser.display());
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let out = reader.join().unwrap().unwrap();
    let _ = std::fs::remove_dir_all(&profile);
    let dom = String::from_utf8_lossy(&out);
    let start =
        dom.find("<pre id=\"state\">").unwrap_or_else(|| panic!("no #state in the page for {url}:\n{dom:.2000}"))
            + "<pre id=\"state\">".len();
    let end = start + dom[start..].find("</pre>").unwrap();
    serde_json::from_str(&dom[start..end]).unwrap_or_else(|e| panic!("{url}: state {:?}: {e}", &dom[start..end]))
}

/// How far any robot moves in the trace within `dt` of `t` (position, heading): the most the
/// player's interpolation between frames `dt` apart can be off by.
fn motion_near(trace: &[Row], t: f64, dt: f64) -> (f64, f64) {
    let now = row_at(trace, t);
    let (mut dp, mut dth) = (0.0f64, 0.0f64);
    for r in trace.iter().filter(|r| (r[0] - t).abs() <= dt) {
        for k in [1, 4] {
            dp = dp.max((r[k] - now[k]).hypot(r[k + 1] - now[k + 1]));
            dth = dth.max(wrap(r[k + 2] - now[k + 2]).abs());
        }
    }
    (dp, dth)
}

/// The robots of `state` against the trace at the state's time; returns the worst position error.
fn check_robots(trace: &[Row], s: &serde_json::Value) -> f64 {
    let t = s["t"].as_f64().unwrap();
    let dt = s["frame_dt_s"].as_f64().unwrap();
    let want = row_at(trace, t);
    // Positions are stored to 10⁻⁵ m; the trace row nearest t is at most one sample away.
    let (dp, dth) = motion_near(trace, t, dt);
    let (tol_p, tol_th) = (dp + 1e-4, dth + 1e-4);
    let robots = s["robots"].as_array().unwrap();
    assert_eq!(robots.len(), 2);
    let mut worst = 0.0f64;
    for (k, r) in robots.iter().enumerate() {
        let (x, y, th) = (r["x"].as_f64().unwrap(), r["y"].as_f64().unwrap(), r["th"].as_f64().unwrap());
        let [wx, wy, wth] = [want[1 + 3 * k], want[2 + 3 * k], want[3 + 3 * k]];
        let e = (x - wx).hypot(y - wy);
        worst = worst.max(e);
        assert!(e <= tol_p, "t = {t}: {} at ({x}, {y}), the trace says ({wx}, {wy}); tolerance {tol_p}", r["name"]);
        let eth = wrap(th - wth).abs();
        assert!(eth <= tol_th, "t = {t}: {} heading {th}, the trace says {wth}; tolerance {tol_th}", r["name"]);
    }
    worst
}

#[test]
fn the_player_loads_plays_and_puts_the_robots_where_the_trace_does() {
    let Some(browser) = chromium() else {
        assert!(!in_ci(), "chromium not found, and CI is set: `cargo xtask ci` installs it (apt-get install chromium)");
        eprintln!("skipped: chromium not found (set TACIT_CHROMIUM, or apt-get install chromium)");
        return;
    };
    let sc = tacit_tests::load("a5-closed-loop-backward-pos-1khz");
    let dir = std::env::temp_dir().join(format!("tacit-animation-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let opts = RunOptions {
        link: tacit_sim::LinkKind::InProc,
        out: Some(dir.clone()),
        trace_every: 1,
        trace_format: Default::default(),
        mcap: false,
        plots: false,
        animate: true,
        progress: false,
        qemu: Default::default(),
        provenance: None,
    };
    let run = tacit_sim::run_scenario(&sc, &opts).unwrap_or_else(|e| panic!("{e:#}"));
    let html = dir.join("animation.html");
    assert!(run.files.contains(&html) && run.files.contains(&dir.join("animation.gif")), "{:?}", run.files);
    let trace = read_trace(&dir.join("trace.csv"));
    let url = format!("file://{}", html.canonicalize().unwrap().display());

    // Loaded at chosen times, paused: the time asked for, and the robots where the trace has them.
    let mut paused = Vec::new();
    for t in [0.0, 4.25, 12.5, 33.0] {
        let s = state(&browser, &format!("{url}#t={t}"), 500);
        assert_eq!(s["ready"], true);
        assert_eq!(s["playing"], false);
        assert!((s["t"].as_f64().unwrap() - t).abs() < 1e-9, "asked for t = {t}: {s}");
        assert!(s["frames"].as_u64().unwrap() > 1000 && s["frames"].as_u64().unwrap() <= 2001, "{s}");
        let worst = check_robots(&trace, &s);
        eprintln!("t = {t}: worst position error {worst:.2e} m");
        paused.push(s);
    }
    // The check could fail: 2 s later the leader is elsewhere (it is reversing then).
    let s = &paused[1];
    let (later, now) = (row_at(&trace, 6.25), row_at(&trace, 4.25));
    let (x, y) = (s["robots"][0]["x"].as_f64().unwrap(), s["robots"][0]["y"].as_f64().unwrap());
    assert!((x - later[1]).hypot(y - later[2]) > 0.1 + (x - now[1]).hypot(y - now[2]), "{s}");

    // Played at 2× from t = 1 for 3 s of (virtual) time: the time advanced, and still matches the trace.
    let s = state(&browser, &format!("{url}?play=1&speed=2#t=1"), 3000);
    let t = s["t"].as_f64().unwrap();
    assert_eq!(s["playing"], true, "{s}");
    assert_eq!(s["speed"], 2.0);
    assert!(t > 3.0 && t < 7.5, "after 3 s at 2× from t = 1, t = {t}");
    check_robots(&trace, &s);
    let _ = std::fs::remove_dir_all(&dir);
}
