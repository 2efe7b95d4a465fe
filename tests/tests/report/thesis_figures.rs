//! The thesis's figures, number by number (2.6 to 3.5), and the formation drawn to scale: its strip
//! of instants, its frames, and A5's animation from the run behind Figure 2.20.

use std::f64::consts::FRAC_PI_2;
use tacit_sim::output::figure::{Figure, Series};

use super::{fig, paired, report, series};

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
