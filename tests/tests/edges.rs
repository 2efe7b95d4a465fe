//! Issue 11 at the library's edges: absurd values the loaders must refuse by key, errors inside
//! `[leader]` that must name their key, and plots that must not hang on any finite data.

use std::time::Duration;
use tacit_sim::one_d::pair::ManipScenario;
use tacit_sim::Scenario;
use tacit_tests::scenario_path;

/// A shipped Scenario A file with the first line whose key is `key` replaced by `key = value`.
fn with(name: &str, key: &str, value: &str) -> String {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if !found && l.split('=').next().map(str::trim) == Some(key) {
                found = true;
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "{name} has no key {key}");
    out.join("\n")
}

fn refused(text: &str, what: &str) -> tacit_sim::ScenarioError {
    match Scenario::parse(text, "x.toml") {
        Ok(_) => panic!("{what} was accepted"),
        Err(e) => e,
    }
}

/// Defect 2: physically absurd sizes and positions are refused by key, with the range that is allowed.
#[test]
fn absurd_sizes_and_positions_are_refused_with_their_range() {
    for (name, key, value, want_key) in [
        ("a1-follower-manoeuvres", "natural_length_m", "1e308", "plant.natural_length_m"),
        ("a1-follower-manoeuvres", "x_l_m", "1e308", "initial.x_l_m"),
        ("a1-follower-manoeuvres", "y_l_m", "-1e12", "initial.y_l_m"),
        ("a5-closed-loop-backward-pos", "x_l_m", "1e308", "initial.x_l_m"),
        ("a1-follower-manoeuvres", "theta_rad", "1e300", "initial.theta_rad"),
        ("a1-follower-manoeuvres", "force_stiffness_n_per_m", "1e300", "plant.force_stiffness_n_per_m"),
    ] {
        let e = refused(&with(name, key, value), &format!("{name}: {key} = {value}"));
        assert_eq!(e.key(), Some(want_key), "{name}: {key} = {value}: {e}");
        let msg = e.to_string();
        assert!(msg.contains("must lie in"), "{key} = {value}: no range in `{msg}`");
    }
}

/// Defect 8: values that would act silently or print hundreds of digits are refused by key, and the
/// message stays short.
#[test]
fn absurd_fault_and_stiffness_values_are_refused_by_key() {
    let base = std::fs::read_to_string(scenario_path("a5-closed-loop-backward-pos-1khz")).unwrap();
    let faulty = |table: &str| format!("{base}\n[faults]\nseed = 1\n{table}\n");
    for (text, want_key) in [
        (
            faulty("[[faults.follower.sensor]]\nchannel = \"force_n\"\nstuck_from_s = nan"),
            "faults.follower.sensor[0].stuck_from_s",
        ),
        (
            faulty("[[faults.follower.sensor]]\nchannel = \"force_n\"\nstuck_from_s = 1.0\nstuck_until_s = inf"),
            "faults.follower.sensor[0].stuck_until_s",
        ),
        (faulty("[faults.follower]\nsilent_s = [[-1e308, 1e308]]"), "faults.follower.silent_s[0]"),
        (faulty("[faults.leader]\nsilent_s = [[-1.0, 2.0]]"), "faults.leader.silent_s[0]"),
        (
            with("a5-closed-loop-backward-pos-1khz", "force_stiffness_n_per_m", "1e-320"),
            "plant.force_stiffness_n_per_m",
        ),
        (with("a5-closed-loop-backward-pos-1khz", "torque_stiffness_nm", "1e-320"), "plant.torque_stiffness_nm"),
    ] {
        let e = refused(&text, want_key);
        assert_eq!(e.key(), Some(want_key), "{e}");
        let msg = e.to_string();
        assert!(msg.len() < 300, "{want_key}: a message of {} characters: {msg}", msg.len());
    }
}

/// Defect 5: a run shorter than one control period has no tick: refused, naming the key and the period.
#[test]
fn zero_tick_runs_are_refused() {
    let e = refused(&with("a1-follower-manoeuvres", "duration_s", "0.0001"), "a 0.1 ms run at 5 kHz");
    assert_eq!(e.key(), Some("sim.duration_s"), "{e}");
    assert!(e.to_string().contains("0.0002 s"), "{e}");
    let b1 = std::fs::read_to_string(tacit_sim::default_scenario_dir().join("manipulator/b1-sinusoid-1d.toml"))
        .unwrap()
        .replace("duration_s = 60.0", "duration_s = 0.0009");
    let e = ManipScenario::parse(&b1, "b1").expect_err("a 0.9 ms B1 run at 1 kHz was accepted");
    assert_eq!(e.key(), Some("sim.duration_s"), "{e}");
}

/// Defect 7: a type or length error inside `[leader]` names its key, as the other tables do.
#[test]
fn errors_inside_the_leader_table_name_the_key() {
    for (name, key, value) in [
        ("a5-closed-loop-backward-pos", "eigenvalues_per_s", "[-0.5, -0.5]"),
        ("a5-closed-loop-backward-pos", "k_per_s", "\"fast\""),
        ("a2-open-loop-forward", "eigenvalues_per_s", "[-0.5, -0.5, -0.5]"),
        ("a8-closed-loop-tracking", "reverse", "\"yes\""),
        ("a1-follower-manoeuvres", "speed_mps", "true"),
    ] {
        let e = refused(&with(name, key, value), &format!("{name}: {key} = {value}"));
        let msg = e.to_string();
        // toml's message quotes the offending line (inside `[leader]` it quoted the table header),
        // or the refusal names the key.
        let named = e.key() == Some(format!("leader.{key}").as_str());
        assert!(
            named || msg.contains(&format!("{key} = {value}")),
            "{name}: {key} = {value}: `{msg}` does not point at the key"
        );
    }
    // The law's tag itself, and keys of another law, are still refused by name.
    let e = refused(&with("a5-closed-loop-backward-pos", "law", "\"teleport\""), "law = teleport");
    assert!(e.to_string().contains("teleport"), "{e}");
    let text = with("a8-closed-loop-tracking", "reverse", "false\nstop_bound_m = 0.01");
    assert!(refused(&text, "a closed-loop key in a tracking table").to_string().contains("stop_bound_m"));
    // The tag need not come first.
    let text = std::fs::read_to_string(scenario_path("a5-closed-loop-backward-pos"))
        .unwrap()
        .replace("law = \"closed-loop\"\n", "")
        .replace("stop_bound_m = 0.01", "stop_bound_m = 0.01\nlaw = \"closed-loop\"");
    Scenario::parse(&text, "x").unwrap_or_else(|e| panic!("the law's tag after the other keys: {e}"));
}

/// Runs `f` on its own thread and fails the test if it does not return within `limit`.
fn within<T: Send + 'static>(limit: Duration, what: &str, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(f());
    });
    rx.recv_timeout(limit).unwrap_or_else(|_| panic!("{what}: still drawing after {limit:?}"))
}

fn point(x: f64, y: f64, e: f64) -> tacit_sim::output::plot::PlotPoint {
    tacit_sim::output::plot::PlotPoint {
        t: 0.0,
        x_l: x,
        y_l: y,
        x_f: x - 1.0,
        y_f: y,
        phi_l: e,
        e_f: e,
        rho_f: 1.0,
        torque: e,
        rho_tau: 1.0,
        u_l: e,
        r_l: e,
        u_f: e,
        r_f: e,
        reference: None,
    }
}

/// Defect 2: plotting returns on any finite data (huge, tiny, zero or enormous spans), either
/// with the figures or with an error naming the figure; it never spins.
#[test]
fn plots_never_hang_on_finite_data() {
    let dir = std::env::temp_dir().join(format!("tacit-edges-plots-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases: Vec<(&str, Vec<tacit_sim::output::plot::PlotPoint>)> = vec![
        (
            "constant 1e308",
            (0..10)
                .map(|k| {
                    let mut p = point(1e308, 1e308, 1e308);
                    p.t = k as f64;
                    p
                })
                .collect(),
        ),
        (
            "spanning ±1e308",
            (0..10)
                .map(|k| {
                    let s = if k % 2 == 0 { 1.0 } else { -1.0 };
                    let mut p = point(s * 1e308, -s * 1e308, s * 1.7e308);
                    p.t = k as f64;
                    p
                })
                .collect(),
        ),
        (
            "tiny span at 1e15",
            (0..10)
                .map(|k| {
                    let mut p = point(1e15 + k as f64 * 0.125, 0.0, 1e15 + k as f64 * 0.125);
                    p.t = k as f64;
                    p
                })
                .collect(),
        ),
        ("one sample", vec![point(3.0, 4.0, 0.5)]),
        ("all zero, t constant", (0..10).map(|_| point(0.0, 0.0, 0.0)).collect()),
    ];
    for (what, points) in cases {
        let d = dir.clone();
        let r = within(Duration::from_secs(60), what, move || {
            tacit_sim::output::plot::write_plots(&d, "edge", &points).map_err(|e| format!("{e:#}"))
        });
        if let Err(e) = r {
            assert!(e.contains(".png"), "{what}: the error does not name the figure: {e}");
        }
    }
    // The report's and the sweep's figures.
    use tacit_sim::output::figure::{Figure, Panel, Series, Style};
    for (what, pts) in [
        ("spanning ±1e308", vec![(0.0, -1e308), (1.0, 1e308)]),
        ("x spanning ±1.7e308", vec![(-1.7e308, 0.0), (1.7e308, 1.0)]),
        ("constant 1e308", vec![(0.0, 1e308), (1.0, 1e308)]),
        ("tiny span at 1e300", vec![(0.0, 1e300), (1.0, 1e300 * (1.0 + f64::EPSILON))]),
    ] {
        let d = dir.clone();
        let fig =
            Figure::new("edge", None, what, vec![Panel::new(what, "x", "y").with(Series::new("s", Style::Line, pts))]);
        let r = within(Duration::from_secs(60), what, move || {
            tacit_sim::output::figure::render(&fig, &d).map(|_| ()).map_err(|e| format!("{e:#}"))
        });
        if let Err(e) = r {
            assert!(e.contains("edge"), "{what}: the error does not name the figure: {e}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
