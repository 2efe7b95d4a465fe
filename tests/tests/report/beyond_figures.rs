//! The figures beyond the thesis: tracking (the formation on its reference), N robots and the
//! adaptive mass, each holding its bounds.

use tacit_sim::output::figure::Series;

use super::{paired, report};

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
