//! The guide's measured tables are what the commands that make them print: Study 1's table
//! (book/src/studies.md) and the `rate-study` counts (book/src/tuning.md) are recomputed here and
//! compared with the pages' text.

use tacit_sim::report::studies::{self, Grids};

/// The markdown table whose header line starts with `header`, its lines trimmed.
fn table(page: &str, header: &str) -> String {
    let start = page.find(header).unwrap_or_else(|| panic!("no table `{header}` on the guide's page"));
    let lines: Vec<&str> = page[start..].lines().map(str::trim).take_while(|l| l.starts_with('|')).collect();
    lines.join("\n")
}

/// Study 1 (book/src/studies.md, `tacit report`): the full grid's bisection, cell for cell.
#[test]
fn the_guides_study_1_table_is_what_the_study_measures() {
    let text = std::fs::read_to_string(tacit_tests::scenario_path("a1-follower-manoeuvres")).unwrap();
    let grids = Grids::full();
    let cells = studies::rate_study(&text, "A1", &grids, || {}).unwrap();
    let want = studies::rate_table_markdown(&cells, &grids.k_f, &grids.rho_f_inf);
    let got = table(&tacit_tests::guide_page("studies.md"), "| k_f (m/s) | ρ_f,∞ = 0.1 N |");
    assert_eq!(got, want, "book/src/studies.md's Study 1 table (left) is not what the study measures (right)");
}

/// A rate-study cell: "2 kHz", "250 Hz", "2 kHz (10,966 samples)", "3 kHz (margin 0.05; 0.15 from 4 kHz)".
fn rate_hz(cell: &str) -> f64 {
    let head = cell.split(" (").next().unwrap().trim();
    let (v, unit) = head.split_once(' ').unwrap_or_else(|| panic!("no rate in `{cell}`"));
    let v: f64 = v.parse().unwrap_or_else(|_| panic!("no rate in `{cell}`"));
    match unit {
        "kHz" => v * 1000.0,
        "Hz" => v,
        _ => panic!("unit `{unit}` in `{cell}`"),
    }
}

/// The number before `word` in `cell` ("10,966 samples" → 10966).
fn count_before(cell: &str, word: &str) -> Option<u64> {
    let at = cell.find(word)?;
    let n = cell[..at].trim_end().rsplit(['(', ' ']).next()?;
    Some(n.replace(',', "").parse().unwrap())
}

/// "The sampled-data fact" (book/src/tuning.md): at the rate a row says the funnel breaks, `tacit rate-study` counts the
/// violations the row gives; at the rate it says the funnel holds, none, with the margins given.
#[test]
fn the_guides_rate_study_table_is_what_rate_study_prints() {
    let page = tacit_tests::guide_page("tuning.md");
    let t = table(&page, "| scenario (gains) | broken at | holds from | shipped at |");
    let files: [(&str, &[&str]); 5] = [
        ("A1, thesis", &["a1-follower-manoeuvres"]),
        ("A5, thesis", &["a5-closed-loop-backward-pos"]),
        ("A1-1khz", &["a1-follower-manoeuvres-1khz"]),
        ("A5-1khz", &["a5-closed-loop-backward-pos-1khz"]),
        ("A8/A9", &["a8-closed-loop-tracking", "a9-closed-loop-tracking-backward"]),
    ];
    let mut rows = 0;
    for line in t.lines().skip(2) {
        let cells: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        let (_, names) = files.iter().find(|(p, _)| cells[0].starts_with(p)).unwrap_or_else(|| panic!("row {line}"));
        for name in *names {
            let sc = tacit_tests::load(name);
            let at =
                |rate: f64| tacit_sim::mobile::run::metrics_in_memory(&sc.with_control_rate(rate).unwrap()).unwrap();
            let broken = at(rate_hz(cells[1]));
            assert!(broken.funnel_violations_after_first > 0, "{name} at {}: the funnel held", cells[1]);
            if let Some(n) = count_before(cells[1], "samples") {
                assert_eq!(broken.funnel_violations_after_first, n, "{name} at {}", cells[1]);
            }
            let holds = at(rate_hz(cells[2]));
            assert_eq!(holds.funnel_violations_after_first, 0, "{name} at {}", cells[2]);
            if let Some(m) = cells[2].split("margin ").nth(1) {
                let first: f64 = m.split([';', ')']).next().unwrap().trim().parse().unwrap();
                assert_eq!(format!("{:.2}", holds.min_funnel_margin), format!("{first:.2}"), "{name}: margin");
                if let Some(rest) = m.split("; ").nth(1) {
                    let (v, r) = rest.split_once(" from ").unwrap();
                    let later = at(rate_hz(r.trim_end_matches(')')));
                    assert_eq!(format!("{:.2}", later.min_funnel_margin), v, "{name}: margin at {r}");
                }
            }
            assert_eq!(rate_hz(cells[3]), sc.sim.control_rate_hz, "{name}: shipped rate");
        }
        rows += 1;
    }
    assert_eq!(rows, 5);
}
