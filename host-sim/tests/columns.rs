//! `trace.columns.json`: every column of every kind's trace header has a unit and a meaning, in the
//! header's order, and each kind is named as its files are. (Here rather than in `output::columns`,
//! which knows no family: the kinds and headers come from the families.)

use tacit_sim::arms::columns::{PLANAR_TRACE, SPATIAL_TRACE, TEAM_TRACE as ARMS_TEAM_TRACE};
use tacit_sim::mobile::trace::TRACE as MOBILE_TRACE;
use tacit_sim::one_d::pair::PAIR_TRACE;
use tacit_sim::one_d::team::TEAM_TRACE;
use tacit_sim::output::columns::{column, sidecar, TraceKind};

/// Every header each kind writes, with its kind.
fn headers() -> Vec<(TraceKind, Vec<String>)> {
    let owned = |h: &[&str]| h.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    let mut out = vec![
        (MOBILE_TRACE, owned(&tacit_sim::mobile::trace::TRACE_COLUMNS)),
        (PAIR_TRACE, owned(&tacit_sim::one_d::pair::TRACE_COLUMNS)),
        (PLANAR_TRACE, tacit_sim::arms::trace_columns::<3>()),
        (SPATIAL_TRACE, tacit_sim::arms::trace_columns::<6>()),
        (ARMS_TEAM_TRACE, tacit_sim::arms::team_trace_columns()),
    ];
    for n in 1..=12 {
        out.push((TEAM_TRACE, tacit_sim::one_d::team::trace_columns(n)));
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

#[test]
fn units_are_the_si_units_of_what_the_columns_hold() {
    let unit = |k, n| column(k, n).unwrap().unit;
    assert_eq!(unit(MOBILE_TRACE, "F"), "N");
    assert_eq!(unit(MOBILE_TRACE, "T"), "N·m");
    assert_eq!(unit(MOBILE_TRACE, "r_f"), "rad/s");
    assert_eq!(unit(MOBILE_TRACE, "xi_f"), "1");
    assert_eq!(unit(PLANAR_TRACE, "p_o_rz"), "rad");
    assert_eq!(unit(SPATIAL_TRACE, "F_l_rx"), "N·m");
    assert_eq!(unit(SPATIAL_TRACE, "v_o_z"), "m/s");
    assert_eq!(unit(TEAM_TRACE, "rho3"), "m");
    assert_eq!(unit(TEAM_TRACE, "status_f2"), "bits");
    assert_eq!(unit(TEAM_TRACE, "m_hat"), "kg");
}

#[test]
fn a_name_a_kind_never_writes_has_no_entry() {
    assert!(column(MOBILE_TRACE, "p_o").is_none());
    assert!(column(PLANAR_TRACE, "p_o_z").is_none());
    assert!(column(PAIR_TRACE, "x_l").is_none());
    assert!(sidecar(MOBILE_TRACE, &["t".into(), "bogus".into()]).is_err());
}

#[test]
fn each_trace_kind_is_named_as_its_family_and_its_files() {
    use tacit_sim::dispatch::Kind;
    let kinds: [(TraceKind, Kind); 6] = [
        (MOBILE_TRACE, Kind::Mobile),
        (PAIR_TRACE, Kind::Pair),
        (TEAM_TRACE, Kind::Team),
        (PLANAR_TRACE, Kind::Planar),
        (SPATIAL_TRACE, Kind::Spatial),
        (ARMS_TEAM_TRACE, Kind::TeamArms),
    ];
    for (trace, family) in kinds {
        assert_eq!(trace.name(), family.name());
    }
    assert_eq!(TEAM_TRACE.name(), "manipulator-1d-team");
}

#[test]
fn the_sidecar_names_every_flag_bit_a_status_word_can_carry() {
    // `OVERRUN` included: the timer-driven images set it, and a free-run trace carries it.
    let s = sidecar(MOBILE_TRACE, &tacit_sim::mobile::trace::TRACE_COLUMNS.map(String::from)).unwrap();
    let named = s["status_word"]["flags"].as_object().unwrap();
    for (name, bit) in tacit_controllers::flags::ALL {
        assert_eq!(named[&bit.trailing_zeros().to_string()], *name, "{s}");
    }
    assert_eq!(named.len(), tacit_controllers::flags::ALL.len());
}
