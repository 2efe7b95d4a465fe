//! `trace.columns.json`: every column of every kind's trace header has a unit and a meaning, in the
//! header's order. (Here rather than in `output::columns`, which the families' trace writers use: the
//! headers come from the families, and a test there would make the module graph circular.)

use tacit_sim::output::columns::{sidecar, TraceKind};

/// Every header each kind writes, with its kind.
fn headers() -> Vec<(TraceKind, Vec<String>)> {
    let owned = |h: &[&str]| h.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut out = vec![
        (TraceKind::Mobile, owned(&tacit_sim::output::metrics::TRACE_COLUMNS)),
        (TraceKind::Manip1d, owned(&tacit_sim::manip_1d::pair::TRACE_COLUMNS)),
        (TraceKind::ArmsPlanar, tacit_sim::arms::trace_columns::<3>()),
        (TraceKind::ArmsSpatial, tacit_sim::arms::trace_columns::<6>()),
        (TraceKind::ArmsTeam, tacit_sim::arms::team_trace_columns()),
    ];
    for n in 1..=12 {
        out.push((TraceKind::Team, tacit_sim::manip_1d::team::trace_columns(n)));
    }
    out
}

#[test]
fn every_column_of_every_kind_has_a_unit_and_the_sidecar_names_the_header() {
    for (kind, header) in headers() {
        let s = sidecar(kind, &header).unwrap_or_else(|e| panic!("{e:#}"));
        let cols = s["columns"].as_array().unwrap();
        let names: Vec<&str> = cols.iter().map(|c| c["name"].as_str().unwrap()).collect();
        assert_eq!(names, header.iter().map(String::as_str).collect::<Vec<_>>(), "{kind:?}");
        for c in cols {
            assert!(!c["unit"].as_str().unwrap().is_empty(), "{kind:?} {c}");
            assert!(c["meaning"].as_str().unwrap().len() > 5, "{kind:?} {c}");
        }
    }
}
