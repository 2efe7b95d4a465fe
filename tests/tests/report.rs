//! `tacit report` checked where it matters: in the data behind each regenerated thesis figure, not in
//! pixels. One reduced report (the grids CI runs) is built once and shared by the tests.
//!
//! The tests by concept: `report/thesis_figures.rs` (the thesis's figures and the formation
//! drawings), `report/beyond_figures.rs` (the figures beyond the thesis), `report/claims.rs` (the
//! claims, the page, and the guide's tables they back); here, the shared report, the figure count
//! and the legends.

#[path = "report/beyond_figures.rs"]
mod beyond_figures;
#[path = "report/claims.rs"]
mod claims;
#[path = "report/thesis_figures.rs"]
mod thesis_figures;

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
