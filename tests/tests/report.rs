//! `tacit report` checked where it matters: in the data behind each regenerated thesis figure, not in
//! pixels. One reduced report (the grids CI runs) is built once and shared by the tests.

use std::f64::consts::FRAC_PI_2;
use std::sync::OnceLock;
use tacit_sim::output::figure::{Figure, Series};
use tacit_sim::report::studies::Grids;
use tacit_sim::report::{self, Report};

fn report() -> &'static Report {
    static R: OnceLock<Report> = OnceLock::new();
    R.get_or_init(|| report::build(&Grids::quick(), &|| {}).unwrap_or_else(|e| panic!("{e:#}")))
}

fn fig(n: &str) -> &'static Figure {
    report().thesis_figure(n).unwrap_or_else(|| panic!("no figure {n} in the report"))
}

fn series<'a>(f: &'a Figure, label: &str) -> &'a Series {
    f.series(label).unwrap_or_else(|| panic!("figure {:?}: no series `{label}`", f.thesis))
}

/// Pairs the y values of two series sampled at the same instants.
fn paired<'a>(a: &'a Series, b: &'a Series) -> impl Iterator<Item = (f64, f64, f64)> + 'a {
    assert_eq!(a.points.len(), b.points.len());
    a.points.iter().zip(&b.points).map(|(p, q)| {
        assert_eq!(p.0, q.0);
        (p.0, p.1, q.1)
    })
}

#[test]
fn every_thesis_figure_is_regenerated_with_its_number() {
    let want: Vec<String> =
        (6..=14).chain(16..=23).map(|k| format!("2.{k}")).chain((3..=5).map(|k| format!("3.{k}"))).collect();
    for n in &want {
        let f = fig(n);
        assert!(f.title().starts_with(&format!("Figure {n} (thesis).")), "{}", f.title());
        assert!(f.panels.iter().all(|p| p.series.iter().any(|s| s.points.len() > 10)), "{n}: empty panel");
    }
    let numbered = report().figures().filter(|f| f.thesis.is_some()).count();
    assert_eq!(numbered, want.len(), "a thesis figure appears twice");
}

#[test]
fn figure_2_6_and_2_7_show_the_funnels_held() {
    let f = fig("2.6");
    let n = paired(series(f, "F − F_d"), series(f, "ρ_f")).filter(|(t, _, _)| *t > 0.0).count();
    assert!(n > 1000);
    for (t, e, rho) in paired(series(f, "F − F_d"), series(f, "ρ_f")).filter(|(t, _, _)| *t > 0.0) {
        assert!(e > 0.0 && e < rho, "t = {t}: F − F_d = {e}, ρ_f = {rho}");
    }
    // ρ_f decays from ρ₀ = 50 N towards ρ∞ = 0.1 N at e^{−0.5t}.
    let rho = series(f, "ρ_f");
    assert!((rho.points[0].1 - 50.0).abs() < 1e-6 && rho.points.last().unwrap().1 < 0.2);
    let g = fig("2.7");
    for (t, tq, rho) in paired(series(g, "T"), series(g, "ρ_τ")).filter(|(t, _, _)| *t > 0.0) {
        assert!(tq.abs() < rho, "t = {t}: T = {tq}, ρ_τ = {rho}");
    }
}

#[test]
fn figure_2_8_and_2_9_the_follower_keeps_up_without_overreacting() {
    let f = fig("2.8");
    let (l, fo) = (series(f, "leader"), series(f, "follower"));
    // The bar, drawn at a dozen instants, keeps its length near L_d = L₀ − F_d/K_F = 0.98 m once settled.
    let bars: Vec<&Series> = f.panels[0].series.iter().filter(|s| s.label.is_empty()).collect();
    assert!(bars.len() >= 10);
    for b in &bars[2..] {
        let (p, q) = (b.points[0], b.points[1]);
        let len = (p.0 - q.0).hypot(p.1 - q.1);
        assert!((len - 0.98).abs() < 0.01, "bar length {len}");
    }
    // Turns of +90° and then −90°: the formation moves sideways by more than a metre, and the follower
    // ends a bar's length behind the leader, up the leader's path (x grows along the run).
    let (end_l, end_f) = (l.points.last().unwrap(), fo.points.last().unwrap());
    assert!(((end_l.0 - end_f.0).hypot(end_l.1 - end_f.1) - 0.98).abs() < 0.01, "{end_l:?}, {end_f:?}");
    assert!(end_l.0 > end_f.0 && end_l.0 > l.points[0].0 + 2.0, "leader {end_l:?}, follower {end_f:?}");
    assert!(end_l.1 - l.points[0].1 > 1.0, "the turns moved the formation sideways");
    let g = fig("2.9");
    let (ul, uf) = (series(g, "u_l"), series(g, "u_f"));
    // After the first second the follower never reverses nor outruns the leader's 0.25 m/s by more than
    // 5%; it slows in the turns (to about 0.11 m/s), where it runs on the inside of the leader's arc.
    for (t, a, b) in paired(ul, uf).filter(|(t, _, _)| *t > 1.0) {
        assert!(b > 0.0 && b < 1.05 * a, "t = {t}: u_l = {a}, u_f = {b}");
    }
    // And it turns more gently than the leader: its peak turn rate is below the leader's (0.24 against
    // 0.79 rad/s when this was written).
    let (rl, rf) = (series(g, "r_l"), series(g, "r_f"));
    let max = |s: &Series| s.max_abs_after(1.0);
    assert!(max(rf) < 0.5 * max(rl), "r_f peaks at {} against r_l's {}", max(rf), max(rl));
}

#[test]
fn figures_2_10_to_2_14_open_loop_reaches_the_origin_and_jack_knifes_backward() {
    let state = fig("2.10");
    for s in ["x_l", "y_l", "θ_l"] {
        let v = series(state, s);
        assert!(v.points.last().unwrap().1.abs() < 0.1, "{s} ends at {:?}", v.points.last());
        assert!(v.points[0].1.abs() > 0.05 || s == "θ_l", "{s} starts at {:?}", v.points[0]);
    }
    for n in ["2.11", "2.13"] {
        let end = *series(fig(n), "leader").points.last().unwrap();
        assert!(end.0.hypot(end.1) < 0.1, "{n}: the leader ends at {end:?}");
    }
    assert!(series(fig("2.12"), "φ_l").max_abs_after(0.0) < FRAC_PI_2);
    assert!(series(fig("2.14"), "φ_l").max_abs_after(0.0) > FRAC_PI_2);
    // The bound lines are where the caption says.
    assert!(series(fig("2.14"), "π/2").ys().all(|y| y == FRAC_PI_2));
}

#[test]
fn figures_2_16_to_2_23_closed_loop_converges_in_all_four_cases() {
    let st = fig("2.17");
    for s in ["x", "y", "θ", "φ_l"] {
        let end = series(st, s).points.last().unwrap().1;
        assert!(end.abs() < 0.05, "2.17: {s} ends at {end}");
    }
    assert!(series(st, "φ_l").max_abs_after(0.0) < FRAC_PI_2);
    for n in ["2.16", "2.20", "2.22", "2.23"] {
        let f = fig(n);
        // The leader is the car's front: it ends L_d ahead of the origin on the x axis, the follower behind.
        let l = *series(f, "leader").points.last().unwrap();
        assert!((l.0 - 0.98).abs() < 0.03 && l.1.abs() < 0.05, "{n}: leader ends at {l:?}");
        assert!(series(f, "goal").points == vec![(0.0, 0.0)]);
    }
    // Chained form and (2.49): every coordinate ends near zero; z₁ shrinks by its start's size.
    let z = fig("2.18");
    let z1 = series(z, "z₁");
    assert!(z1.points[0].1.abs() > 1.0 && z1.points.last().unwrap().1.abs() < 0.02);
    for s in ["z₂", "z₃", "z₄"] {
        assert!(series(z, s).points.last().unwrap().1.abs() < 0.05, "{s}");
    }
    let x = fig("2.19");
    for s in ["ξ₃ = z₃/z₁", "ξ₄ = z₄/z₁²"] {
        let v = series(x, s);
        assert!(v.points.last().unwrap().1.abs() < 0.1 * v.max_abs_after(0.0).max(1e-3), "{s} does not decay");
    }
    let c = fig("2.21");
    assert!(series(c, "closed loop").max_abs_after(0.0) < FRAC_PI_2);
    assert!(series(c, "open loop").max_abs_after(0.0) > FRAC_PI_2);
}

#[test]
fn figures_3_3_to_3_5_the_ppc_estimator_beats_the_baseline() {
    let v = fig("3.3");
    let e = series(v, "p_dl − p_df");
    let end = e.points.last().unwrap().0;
    for (t, err, rho) in paired(e, series(v, "ρ")) {
        // |p_dl − p_df| is bounded by ρ + (3/(c_l+1))Δp̄ (3.27); once settled, by ρ_∞ = 0.01 m.
        if t > 0.75 * end {
            assert!(err.abs() < 0.0105 && rho < 0.0101, "t = {t}: {err} with ρ = {rho}");
        }
    }
    let o = series(fig("3.4"), "p_dl − p_df");
    assert!(o.max_abs_after(0.75 * end) > 10.0 * e.max_abs_after(0.75 * end));
    // The baseline's error does not shrink: the last quarter's peak matches the third's.
    let q3 = o.points.iter().filter(|p| p.0 > 0.5 * end && p.0 <= 0.75 * end).map(|p| p.1.abs()).fold(0.0, f64::max);
    assert!((o.max_abs_after(0.75 * end) / q3 - 1.0).abs() < 0.05);
    let s = fig("3.5");
    assert_eq!(series(s, "PPC (3.18)").points, e.points);
    assert_eq!(series(s, "linear baseline").points, o.points);
}

#[test]
fn the_formation_is_drawn_to_scale_at_several_instants() {
    let strip = report().sections.iter().find(|s| s.strip).expect("a section of still frames");
    let a: Vec<&Figure> = strip.figures.iter().filter(|f| f.slug.starts_with("frame-a5")).collect();
    assert_eq!(a.len(), 6);
    let mut last_t = -1.0;
    for f in &a {
        let p = &f.panels[0];
        assert!(p.equal_aspect && p.x_range == a[0].panels[0].x_range, "frames share their axes, to scale");
        assert_eq!(p.shapes.len(), 2, "two robots");
        let bar = p.series("bar").unwrap();
        let len = (bar.points[0].0 - bar.points[1].0).hypot(bar.points[0].1 - bar.points[1].1);
        assert!(len > 0.9 && len < 1.0, "bar length {len}");
        // The leader's triangle is centred on its end of the bar.
        let tri = &p.shapes[0].points;
        let c = (tri.iter().map(|q| q.0).sum::<f64>() / 3.0, tri.iter().map(|q| q.1).sum::<f64>() / 3.0);
        assert!((c.0 - bar.points[1].0).hypot(c.1 - bar.points[1].1) < 0.1);
        let t: f64 = p.title.trim_start_matches("t = ").trim_end_matches(" s").parse().unwrap();
        assert!(t > last_t);
        last_t = t;
        // The path so far ends where the leader is now.
        assert_eq!(p.series("leader").unwrap().points.last(), Some(&bar.points[1]));
    }
    // Drawn large enough to read: two to a row of the page, at the size shown.
    assert!(a.iter().all(|f| f.size.0 >= 540), "{:?}", a.iter().map(|f| f.size).collect::<Vec<_>>());
    for name in ["b2", "b3"] {
        let b: Vec<&Figure> = strip.figures.iter().filter(|f| f.slug.starts_with(&format!("frame-{name}"))).collect();
        assert_eq!(b.len(), 4, "{name}");
        for f in b {
            let p = &f.panels[0];
            let obj = p.series("object (grasp to grasp)").unwrap();
            // Each arm's last joint frame is at its grasp (the hand holds the object).
            for (arm, g) in [("leader arm", obj.points[0]), ("follower arm", obj.points[1])] {
                let hand = *p.series(arm).unwrap().points.last().unwrap();
                assert!((hand.0 - g.0).hypot(hand.1 - g.1) < 0.3, "{name} {arm}: hand {hand:?}, grasp {g:?}");
            }
        }
    }
}

#[test]
fn the_studies_show_what_their_claims_say() {
    let r = report();
    let rate = r.figures().find(|f| f.slug == "study-rate").unwrap();
    let thesis = series(rate, "measured, ρ_f,∞ = 0.1 N");
    let at = |s: &Series, k: f64| s.points.iter().find(|p| p.0 == k).map(|p| p.1).unwrap();
    // SPEC's independent check: broken at ≤ 2 kHz, held at 5 kHz, for k_f = 0.1, ρ_∞ = 0.1 N.
    let f01 = at(thesis, 0.1);
    assert!(f01 > 2000.0 && f01 <= 5000.0, "{f01}");
    // Ten times k_f needs several times the rate; ten times ρ_∞ needs several times less.
    assert!(at(thesis, 1.0) > 3.0 * f01);
    assert!(at(series(rate, "measured, ρ_f,∞ = 1 N"), 0.1) < f01 / 3.0);
    let est = series(rate, "estimate a/2, ρ_f,∞ = 0.1 N");
    assert!((at(est, 1.0) / at(thesis, 1.0) - 1.0).abs() < 0.5);
    let att = r.figures().find(|f| f.slug == "study-attraction").unwrap();
    // Panel 2 is backward by θ: the closed loop's fraction is never below the open loop's.
    let back = &att.panels[2];
    let closed = back.series.iter().find(|s| s.label.starts_with("closed")).unwrap();
    let open = back.series.iter().find(|s| s.label.starts_with("open")).unwrap();
    assert!(paired(closed, open).all(|(_, c, o)| c >= o));
    assert!(paired(closed, open).any(|(_, c, o)| c > o));
    let est = r.figures().find(|f| f.slug == "study-estimator").unwrap();
    let base = series(est, "linear baseline").points[0].1;
    for s in est.panels[0].series.iter().filter(|s| s.label.starts_with("PPC")) {
        assert!(s.ys().all(|y| y < base), "{}", s.label);
    }
    // Study 4: the shipped robot tuning (k_f = 0.5, ρ_f,∞ = 10 N) is drawn as holding with the noise at
    // 2 ticks; at 2 ticks nothing below the estimate's curve at k_f = 0.5 holds, and the 2-tick limit
    // is below the no-delay one.
    let robot = r.figures().find(|f| f.slug == "study-robot").unwrap();
    let two = robot.panels.iter().find(|p| p.title.starts_with("2 ticks late")).unwrap();
    let noisy = two.series.iter().find(|s| s.label.starts_with("holds, also at σ = 0.5")).unwrap();
    assert!(noisy.points.contains(&(0.5, 10.0)), "{noisy:?}");
    let curve = two.series.iter().find(|s| s.label.starts_with("estimate")).unwrap();
    let rho_min = curve.points.iter().min_by(|a, b| (a.0 - 0.5).abs().total_cmp(&(b.0 - 0.5).abs())).unwrap().1;
    for s in two.series.iter().filter(|s| s.label.starts_with("holds")) {
        assert!(s.points.iter().filter(|p| p.0 == 0.5).all(|p| p.1 >= 0.8 * rho_min), "{s:?} vs {rho_min}");
    }
    let limit = |title: &str| title.rsplit("p* = ").next().and_then(|v| v.parse::<f64>().ok()).unwrap();
    assert!(limit(&two.title) < limit(&robot.panels[0].title), "{} vs {}", two.title, robot.panels[0].title);
}

#[test]
fn every_claim_of_the_report_holds_and_the_page_is_written() {
    let r = report();
    let failed: Vec<_> = r.claims.iter().filter(|c| !c.holds).collect();
    assert!(failed.is_empty(), "{failed:#?}");
    assert!(r.claims.len() > 40);
    let dir = std::env::temp_dir().join(format!("tacit-report-test-{}", std::process::id()));
    let files = report::write(r, &dir, 1.0).unwrap();
    let html = std::fs::read_to_string(&files[0]).unwrap();
    for f in r.figures() {
        assert!(html.contains(&format!("id=\"{}\"", f.slug)), "{} missing from the page", f.slug);
        assert!(dir.join("figures").join(format!("{}.svg", f.slug)).is_file());
        assert!(dir.join("figures").join(format!("{}.png", f.slug)).is_file());
    }
    assert!(html.contains("Figure 2.14 (thesis)") && html.contains("data:image/png;base64,"));
    assert!(!html.contains("src=\"http"), "the page must not load anything from the network");
    // The A5 animation beside the page: its player linked, its GIF shown.
    assert!(dir.join("animation-a5.html").is_file() && dir.join("animation-a5.gif").is_file());
    assert!(html.contains("href=\"animation-a5.html\"") && html.contains("data:image/gif;base64,"));
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&files[1]).unwrap()).unwrap();
    assert_eq!(json.as_array().map(|a| a.len()), Some(r.claims.len()));
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn the_tracking_figures_show_the_formation_on_its_reference() {
    let r = report();
    let errs = r.figures().find(|f| f.slug == "tracking-errors").expect("the tracking figure");
    for name in ["a8-closed-loop-tracking", "a9-closed-loop-tracking-backward"] {
        let pos = errs.panels[0].series(name).unwrap();
        let end = pos.points.last().unwrap().0;
        assert!(pos.points[0].1 > 0.5, "{name} starts {} m off its reference", pos.points[0].1);
        assert!(pos.max_abs_after(0.5 * end) < 0.02, "{name}: {}", pos.max_abs_after(0.5 * end));
        assert!(errs.panels[1].series(name).unwrap().max_abs_after(0.5 * end) < 0.03);
        let paths = r.figures().find(|f| f.slug == format!("tracking-{name}")).unwrap();
        let reference = paths.series("reference (rear point)").unwrap();
        let follower = paths.series("follower").unwrap();
        let (a, b) = (reference.points.last().unwrap(), follower.points.last().unwrap());
        assert!((a.0 - b.0).hypot(a.1 - b.1) < 0.02, "{name}: ends at {b:?}, reference at {a:?}");
    }
}

#[test]
fn the_n_robot_and_adaptive_mass_figures_hold_their_bounds() {
    let r = report();
    let team = r.figures().find(|f| f.slug == "team-b4-three-robots-1d").expect("the N-robot figure");
    let est = &team.panels[0];
    let followers: Vec<&Series> = est.series.iter().filter(|s| s.label.starts_with("p_dl − p_df")).collect();
    assert_eq!(followers.len(), 2, "N = 3: two followers");
    let rho = est.series("ρ").unwrap();
    for f in &followers {
        // Each follower's estimate stays within ρ + κ|Δ̄| of p_dl; after the transient, within ρ (N.7).
        let end = f.points.last().unwrap().0;
        for (t, e, rho) in paired(f, rho).filter(|(t, _, _)| *t > 0.25 * end) {
            assert!(e.abs() < rho, "{}: t = {t}: {e} against ρ = {rho}", f.label);
        }
    }
    let track = team.panels[1].series("p_o − p_dl").unwrap();
    let bound = team.panels[1].series("±(1 − w_l)ρ_∞ (N.8)").unwrap().points[0].1;
    assert!((bound - 0.65 * 0.01).abs() < 1e-9, "(1 − w_l)ρ_∞ = {bound}");
    let end = track.points.last().unwrap().0;
    assert!(track.max_abs_after(0.75 * end) < bound);
    // Issue 17's study: B4's bodies over N ∈ {2, 3, 5, 9, 13, 17} × c_l ∈ {0.2, 0.5, 0.8}, each cell
    // judged on every team claim, (N.8) among them.
    let study: Vec<_> = r.claims.iter().filter(|c| c.figure == "N × c_l study").collect();
    assert_eq!(study.len(), 18, "{study:#?}");
    assert!(study.iter().all(|c| c.holds && c.claim.contains("(N.8)")), "{study:#?}");
    assert!(study.iter().any(|c| c.claim.starts_with("N = 17, c_l = 0.2")));
    // And the adaptive mass over M̂_o(0) ∈ {0.5, 0.75, 1.25, 1.5} M_o × c_l ∈ {0.2, 0.5, 0.8}.
    let study: Vec<_> = r.claims.iter().filter(|c| c.figure == "M̂_o(0) × c_l study").collect();
    assert_eq!(study.len(), 12, "{study:#?}");
    assert!(study.iter().all(|c| c.holds && c.claim.contains("M̂_o within 1%")), "{study:#?}");
    for start in ["M̂_o(0) = 0.5 M_o, c_l = 0.2", "M̂_o(0) = 1.5 M_o, c_l = 0.8"] {
        assert!(study.iter().any(|c| c.claim.starts_with(start)), "no cell {start}");
    }
    let mass = r.figures().find(|f| f.slug == "adaptive-mass").expect("the adaptive-mass figure");
    let m = &mass.panels[0];
    for s in m.series.iter().filter(|s| s.label.contains("adaptive")) {
        let first = s.points[0].1;
        assert!((first - 0.7).abs() < 1e-6 || (first - 1.3).abs() < 1e-6, "{}: starts at {first}", s.label);
        assert!((s.points.last().unwrap().1 - 1.0).abs() < 0.01, "{} ends at {:?}", s.label, s.points.last());
    }
    let errs = &mass.panels[1];
    let b = errs.series.iter().find(|s| s.label.starts_with("B1's bound")).unwrap().points[0].1;
    for s in errs.series.iter().filter(|s| s.label.starts_with("M̂")) {
        let tail = s.max_abs_after(0.75 * end);
        if s.label.contains("adaptive") {
            assert!(tail < b, "{}: {tail}", s.label);
        } else {
            assert!(tail > 10.0 * b, "{}: {tail}", s.label);
        }
    }
}

#[test]
fn the_tracking_study_judges_every_cell_and_the_readme_states_its_ranges() {
    use tacit_sim::report::beyond::{tracking_range, tracking_ranges_table, TRACKING_PARAMS};
    let r = report();
    let rows: Vec<_> = r.claims.iter().filter(|c| c.figure == "tracking study").collect();
    let cells: usize = TRACKING_PARAMS.iter().map(|p| p.values.len()).sum();
    assert_eq!(rows.len(), 2 * cells);
    // Every row holds: inside its stated range every claim of the run holds, outside a claim fails.
    assert!(rows.iter().all(|c| c.holds), "{:#?}", rows.iter().filter(|c| !c.holds).collect::<Vec<_>>());
    for (file, scenario) in [("A8", "a8-closed-loop-tracking"), ("A9", "a9-closed-loop-tracking-backward")] {
        for p in TRACKING_PARAMS {
            let (lo, hi) = tracking_range(file, p.key).expect("a stated range");
            let mine: Vec<_> = rows
                .iter()
                .filter(|c| c.scenario == scenario && c.claim.starts_with(&format!("{} = ", p.name)))
                .collect();
            assert_eq!(mine.len(), p.values.len(), "{file} {}", p.key);
            let inside = mine.iter().filter(|c| c.claim.contains("inside the stated range")).count();
            let expect = p.values.iter().filter(|&&v| v >= lo && v <= hi).count();
            assert_eq!(inside, expect, "{file} {}", p.key);
            // The range contains the shipped point and ends where a grid value fails.
            assert!(expect >= 2, "{file} {}: a range of one cell", p.key);
            for c in mine.iter().filter(|c| c.claim.contains("outside")) {
                assert!(c.measured.contains("fails:"), "{file}: {} holds outside the range", c.claim);
            }
        }
    }
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    assert!(
        readme.contains(&tracking_ranges_table()),
        "README's tracking-range table differs from:\n{}",
        tracking_ranges_table()
    );
    for slug in ["study-tracking-a8", "study-tracking-a9"] {
        let f = r.figures().find(|f| f.slug == slug).unwrap_or_else(|| panic!("no figure {slug}"));
        assert_eq!(f.panels.len(), TRACKING_PARAMS.len());
    }
}

/// Every claim of the report says what was measured, in figures a reader can take in: no empty cell,
/// no `Some(…)`/`None`, no negative zero, no decimal of more than 4 significant digits; and no claim
/// cites a document that is not in the repository.
#[test]
fn every_claim_shows_its_measured_value_cleanly() {
    let r = report();
    // The decimal numbers of a text ("2.5", "-0.0001", "1.00e-3"), each as (mantissa digits, text).
    fn decimals(text: &str) -> Vec<(usize, String)> {
        let mut out = Vec::new();
        let b = text.as_bytes();
        let mut i = 0;
        while i < b.len() {
            if b[i].is_ascii_digit() && (i == 0 || !(b[i - 1].is_ascii_alphanumeric() || b[i - 1] == b'_')) {
                let start = if i > 0 && b[i - 1] == b'-' { i - 1 } else { i };
                let mut j = i;
                while j < b.len() && (b[j].is_ascii_digit() || b[j] == b'.') {
                    j += 1;
                }
                let num = &text[i..j];
                if num.contains('.') && !num.ends_with('.') {
                    let digits: String = num.chars().filter(|c| c.is_ascii_digit()).collect();
                    let significant = digits.trim_start_matches('0').len();
                    out.push((significant, text[start..j].to_string()));
                }
                i = j;
            } else {
                i += 1;
            }
        }
        out
    }
    let mut bad = Vec::new();
    for c in &r.claims {
        let m = &c.measured;
        let mut why = Vec::new();
        if m.trim().is_empty() {
            why.push("empty".to_string());
        }
        if m.contains("Some(") || m.contains("None") {
            why.push("Option text".into());
        }
        if c.claim.starts_with("SPEC") {
            why.push("cites SPEC".into());
        }
        for (sig, num) in decimals(m) {
            if sig > 4 {
                why.push(format!("{num}: {sig} significant digits"));
            }
            if num.starts_with('-') && num[1..].chars().all(|ch| ch == '0' || ch == '.') {
                why.push(format!("{num}: negative zero"));
            }
        }
        if !why.is_empty() {
            bad.push(format!("{} / {}: `{}` ({})", c.scenario, c.claim, m, why.join(", ")));
        }
    }
    assert!(bad.is_empty(), "{} claims:\n{}", bad.len(), bad.join("\n"));
}

/// The README's table of the sampled loop's limit p*(n, τ/T) is what `loop_limit` computes.
#[test]
fn the_readmes_loop_limit_table_is_computed() {
    use tacit_sim::report::robot_study::loop_limit;
    let readme = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md")).unwrap();
    let start = readme.find("| latency n (ticks) | no lag |").expect("the p* table");
    let lags = [0.0, 5.0, 10.0, 20.0, 40.0];
    let mut rows = 0;
    for line in readme[start..].lines().skip(2).take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let n: usize = cells[0].parse().unwrap();
        for (cell, lag) in cells[1..].iter().zip(lags) {
            let want = format!("{:.3}", loop_limit(n, lag));
            assert_eq!(*cell, want, "p*({n}, {lag}) in the README");
        }
        rows += 1;
    }
    assert_eq!(rows, 5);
}

/// The length of a path.
fn path_length(s: &Series) -> f64 {
    s.points.windows(2).map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1)).sum()
}

#[test]
fn the_formation_frames_show_instants_that_differ() {
    for prefix in ["frame-a5", "frame-a9"] {
        let a: Vec<&Figure> = report().figures().filter(|f| f.slug.starts_with(prefix)).collect();
        assert!(a.len() >= 3, "{prefix}: {}", a.len());
        // How far both robots have travelled by each frame (their paths so far).
        let moved: Vec<f64> = a
            .iter()
            .map(|f| {
                path_length(f.panels[0].series("leader").unwrap())
                    + path_length(f.panels[0].series("follower").unwrap())
            })
            .collect();
        let total = *moved.last().unwrap();
        assert!(total > 3.0, "{prefix}: the robots travel {total} m");
        let even = total / (a.len() - 1) as f64;
        for (k, w) in moved.windows(2).enumerate() {
            // Evenly spread over the motion: no two frames alike (evenly in time, A5's last four were).
            assert!(
                w[1] - w[0] > 0.5 * even,
                "{prefix}: frames {k} and {} only {:.3} m apart (even spacing {even:.3} m)",
                k + 1,
                w[1] - w[0]
            );
        }
        let times: Vec<f64> = a
            .iter()
            .map(|f| f.panels[0].title.trim_start_matches("t = ").trim_end_matches(" s").parse().unwrap())
            .collect();
        assert!(times.windows(2).all(|w| w[0] < w[1]), "{prefix}: {times:?}");
    }
}

#[test]
fn the_report_animates_a5_from_the_run_behind_figure_2_20() {
    let (slug, _, scene) = report().animations.iter().find(|a| a.0 == "a5").expect("an A5 animation");
    assert_eq!(slug, "a5");
    assert!(scene.frames.len() > 500 && scene.frames.len() as u64 <= tacit_sim::output::animation::MAX_FRAMES + 1);
    let leader = series(fig("2.20"), "leader");
    let path: Vec<(f64, f64)> = leader.points.clone();
    for f in &scene.frames {
        let p = (f.poses[0][0], f.poses[0][1]);
        assert!(path.contains(&p), "t = {}: leader at {p:?}, not on Figure 2.20's path", f.t);
        // The bar joins the robots.
        assert_eq!(f.lines[0], vec![[f.poses[1][0], f.poses[1][1]], [f.poses[0][0], f.poses[0][1]]]);
    }
    assert_eq!(scene.frames.last().map(|f| (f.poses[0][0], f.poses[0][1])), path.last().copied());
}

/// No legend of the report covers data (issue 14: funnels, φ_l, adaptive mass, sweep, study-rate
/// had theirs over the curves): each sits in a corner no point or line of its panel crosses, or
/// outside the plot; no entry is blank; every key is drawn as its series is (dashed bounds).
#[test]
fn no_legend_of_the_report_covers_data() {
    let mut outside = 0;
    let mut inside = 0;
    for f in report().figures() {
        let layouts = tacit_sim::output::figure::legends(f).unwrap();
        for (panel, layout) in f.panels.iter().zip(layouts) {
            let Some(l) = layout else {
                assert!(panel.series.iter().all(|s| s.label.trim().is_empty()), "{}: a legend was not drawn", f.slug);
                continue;
            };
            if let Err(e) = tacit_tests::legend_covers_no_data(panel, &l) {
                panic!("{} panel {:?}: {e}", f.slug, panel.title);
            }
            if l.at == tacit_sim::output::figure::LegendAt::Outside {
                outside += 1;
            } else {
                inside += 1;
            }
        }
    }
    assert!(inside > 0, "every legend went outside: the corner search finds nothing");
    eprintln!("legends: {inside} inside a free corner, {outside} outside the plot");
}
