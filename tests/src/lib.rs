//! Helpers shared by the integration tests in `tests/tests/`.

pub mod qemu_io;
pub mod schema;
pub mod wire_by_hand;

use std::path::PathBuf;
use tacit_sim::mobile::metrics::Metrics;
use tacit_sim::one_d::team::TeamRecord;
use tacit_sim::{LinkKind, Record, RunOptions, Scenario, Simulation};

/// Every shipped Scenario A file name, without the extension.
pub const MOBILE: [&str; 14] = [
    "a1-follower-manoeuvres",
    "a1-follower-manoeuvres-1khz",
    "a1-follower-manoeuvres-robot",
    "a2-open-loop-forward",
    "a3-open-loop-backward",
    "a4-closed-loop-forward-pos",
    "a5-closed-loop-backward-pos",
    "a5-closed-loop-backward-pos-1khz",
    "a5-closed-loop-backward-pos-robot",
    "a5-closed-loop-backward-pos-robot-500hz",
    "a6-closed-loop-forward-neg",
    "a7-closed-loop-backward-neg",
    "a8-closed-loop-tracking",
    "a9-closed-loop-tracking-backward",
];

/// The text of a page of the user guide, `book/src/<page>` (where the measured tables live).
pub fn guide_page(page: &str) -> String {
    let path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../book/src").join(page);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Path of a shipped scenario.
pub fn scenario_path(name: &str) -> PathBuf {
    tacit_sim::default_scenario_dir().join("mobile").join(format!("{name}.toml"))
}

/// Path of a shipped Scenario B file (`scenarios/manipulator/NAME.toml`).
pub fn manip_path(name: &str) -> PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

/// Loads a shipped scenario; panics with the loader's message if it is invalid.
pub fn load(name: &str) -> Scenario {
    Scenario::load(&scenario_path(name)).unwrap_or_else(|e| panic!("{e}"))
}

/// Runs a scenario in memory and returns its metrics.
pub fn run(sc: &Scenario, link: LinkKind) -> Metrics {
    let opts = RunOptions::in_memory(link);
    tacit_sim::run_scenario(sc, &opts).unwrap_or_else(|e| panic!("{}: {e:#}", sc.name)).summary.metrics
}

/// Every number of a record as raw bits, so that −0.0 ≠ 0.0 and NaN = NaN compare as bits do.
pub fn record_bits(r: &Record) -> Vec<u64> {
    let s = &r.state;
    let d = &r.derived;
    let mut v: Vec<u64> = [
        r.t, s.x_l, s.y_l, s.theta_l, s.x_f, s.y_f, s.theta_f, d.theta, d.length, d.phi_l, d.phi_f, d.force, d.torque,
        r.rho_f, r.rho_tau, r.xi_f, r.xi_tau,
    ]
    .iter()
    .map(|x| x.to_bits())
    .collect();
    for c in [&r.leader, &r.follower] {
        v.extend([c.u_mps.to_bits() as u64, c.r_radps.to_bits() as u64, c.status.funnel_margin.to_bits() as u64]);
        v.extend([c.status.word() as u64, c.status.frame_errors as u64]);
    }
    v.push(r.tick);
    v.push(d.contact_failure as u64);
    v
}

/// An N-robot record as raw bits: the object, every grasp force, and each robot's command (force,
/// desired position, object mass in use, status word).
pub fn team_record_bits(r: &TeamRecord) -> Vec<u64> {
    let mut v = vec![r.p_o.to_bits()];
    v.extend(r.forces.iter().map(|f| f.to_bits()));
    for c in &r.commands {
        v.extend(
            [c.force_n.to_bits(), c.desired_m.to_bits(), c.object_mass_kg.to_bits(), c.status.word()].map(u64::from),
        );
    }
    v
}

/// Steps two simulations side by side and returns the first tick where their records differ.
pub fn first_difference(a: &mut Simulation, b: &mut Simulation) -> Option<(u64, String)> {
    loop {
        let ra = a.step().unwrap_or_else(|e| panic!("{e}"));
        let rb = b.step().unwrap_or_else(|e| panic!("{e}"));
        match (ra, rb) {
            (None, None) => return None,
            (Some(x), Some(y)) => {
                if record_bits(x) != record_bits(y) {
                    return Some((x.tick, format!("{x:?}\n  vs\n{y:?}")));
                }
            }
            (x, y) => return Some((0, format!("runs of different length: {:?} vs {:?}", x.is_some(), y.is_some()))),
        }
    }
}

/// Checks a drawn legend against its panel's data, independently of how the renderer placed it:
/// every entry names a series and its key is drawn as that series is (dashed for bounds and
/// references, a marker for markers, a line otherwise); a legend inside the plot covers no point of
/// any series, of the lines between its points (64 samples a segment), or of a shape's outline.
pub fn legend_covers_no_data(
    panel: &tacit_sim::output::figure::Panel,
    l: &tacit_sim::output::figure::LegendLayout,
) -> Result<(), String> {
    use tacit_sim::output::figure::{Key, LegendAt, Style};
    for (label, key) in &l.entries {
        if label.trim().is_empty() {
            return Err("an empty legend entry".into());
        }
        let s = panel.series.iter().find(|s| s.label.trim() == label).ok_or(format!("entry {label} has no series"))?;
        let want = match s.style {
            Style::Bound | Style::Reference => Key::Dashed,
            Style::Markers => Key::Marker,
            Style::Line | Style::Segment => Key::Line,
        };
        if *key != want {
            return Err(format!("entry {label}: key {key:?}, but the series is drawn {:?}", s.style));
        }
    }
    if l.at == LegendAt::Outside {
        return Ok(());
    }
    let tx = |v: f64| if panel.log_x { v.log10() } else { v };
    let ty = |v: f64| if panel.log_y { v.log10() } else { v };
    let frac = |q: &(f64, f64)| {
        ((tx(q.0) - l.x_range.0) / (l.x_range.1 - l.x_range.0), (ty(q.1) - l.y_range.0) / (l.y_range.1 - l.y_range.0))
    };
    let r = l.rect;
    let check = |p: (f64, f64), margin: (f64, f64), what: &str| -> Result<(), String> {
        let inside_plot = (0.0..=1.0).contains(&p.0) && (0.0..=1.0).contains(&p.1);
        if inside_plot && p.0 > r.0 - margin.0 && p.0 < r.2 + margin.0 && p.1 > r.1 - margin.1 && p.1 < r.3 + margin.1 {
            return Err(format!("the legend ({:?}) covers {what} at {p:?} of the plot", l.at));
        }
        Ok(())
    };
    let path = |pts: &[(f64, f64)], connected: bool, closed: bool, what: &str| -> Result<(), String> {
        let f: Vec<(f64, f64)> = pts.iter().filter(|q| q.0.is_finite() && q.1.is_finite()).map(frac).collect();
        let margin = if connected { (0.0, 0.0) } else { l.marker_margin };
        for p in &f {
            check(*p, margin, what)?;
        }
        if connected {
            let mut segs: Vec<((f64, f64), (f64, f64))> = f.windows(2).map(|w| (w[0], w[1])).collect();
            if closed && f.len() > 2 {
                segs.push((f[f.len() - 1], f[0]));
            }
            for (a, b) in segs {
                for k in 1..64 {
                    let s = k as f64 / 64.0;
                    check((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)), margin, what)?;
                }
            }
        }
        Ok(())
    };
    for s in &panel.series {
        path(&s.points, s.style != Style::Markers, false, &format!("series {:?}", s.label))?;
    }
    for sh in &panel.shapes {
        path(&sh.points, true, true, "a shape")?;
    }
    Ok(())
}

/// The `tacit` binary: `$TACIT_BIN`, or built once next to the calling test executable
/// (target/<profile>), for the tests that run the binary itself (signals, serial ports).
pub fn tacit_binary() -> &'static std::path::Path {
    use std::path::Path;
    static BIN: std::sync::OnceLock<PathBuf> = std::sync::OnceLock::new();
    BIN.get_or_init(|| {
        if let Some(p) = std::env::var_os("TACIT_BIN") {
            return PathBuf::from(p);
        }
        let exe = std::env::current_exe().unwrap();
        // target/<profile>/deps/<test>-<hash> → target/<profile>
        let profile_dir = exe.parent().and_then(Path::parent).unwrap().to_path_buf();
        let target_dir = profile_dir.parent().unwrap();
        let mut build = std::process::Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()));
        build
            .current_dir(env!("CARGO_MANIFEST_DIR"))
            .args(["build", "--quiet", "-p", "tacit-sim", "--bin", "tacit", "--target-dir"])
            .arg(target_dir);
        if profile_dir.file_name().is_some_and(|n| n == "release") {
            build.arg("--release");
        }
        let status = build.status().expect("cannot run cargo to build tacit");
        assert!(status.success(), "building tacit failed ({status})");
        let bin = profile_dir.join("tacit");
        assert!(bin.is_file(), "{} missing after the build", bin.display());
        bin
    })
}
