//! The report's claims: the studies show what their claims say, every claim holds and states its
//! measured value cleanly, the page is written, and the guide's tables (tracking ranges, the
//! sampled loop's limit) are the ones the report computes.

use tacit_sim::output::figure::Series;

use super::{paired, report, series};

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
fn the_tracking_study_judges_every_cell_and_the_guide_states_its_ranges() {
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
    let page = tacit_tests::guide_page("scenario-a.md");
    assert!(
        page.contains(&tracking_ranges_table()),
        "book/src/scenario-a.md's tracking-range table differs from:\n{}",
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

/// The guide's table of the sampled loop's limit p*(n, τ/T) (book/src/tuning.md) is what
/// `loop_limit` computes.
#[test]
fn the_guides_loop_limit_table_is_computed() {
    use tacit_sim::report::robot_study::loop_limit;
    let page = tacit_tests::guide_page("tuning.md");
    let start = page.find("| latency n (ticks) | no lag |").expect("the p* table in book/src/tuning.md");
    let lags = [0.0, 5.0, 10.0, 20.0, 40.0];
    let mut rows = 0;
    for line in page[start..].lines().skip(2).take_while(|l| l.starts_with('|')) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let n: usize = cells[0].parse().unwrap();
        for (cell, lag) in cells[1..].iter().zip(lags) {
            let want = format!("{:.3}", loop_limit(n, lag));
            assert_eq!(*cell, want, "p*({n}, {lag}) in book/src/tuning.md");
        }
        rows += 1;
    }
    assert_eq!(rows, 5);
}
