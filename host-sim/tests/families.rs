//! The one dispatcher: every shipped scenario file belongs to exactly one family (its `kind` names
//! it, and no other family's loader takes the file), every family has a shipped file, and each
//! command's question reaches the family the file belongs to.

use tacit_sim::dispatch::{self, Kind};

#[test]
fn each_shipped_file_maps_to_exactly_one_family_and_every_family_is_shipped() {
    let mut seen = Vec::new();
    for (rel, text) in tacit_sim::shipped_scenarios() {
        let kind = Kind::of(text, rel).unwrap_or_else(|e| panic!("{e}"));
        let taking: Vec<Kind> = Kind::ALL.iter().copied().filter(|k| k.parse(text, rel).is_ok()).collect();
        assert_eq!(taking, [kind], "{rel}: the families whose loader takes it");
        let sc = dispatch::parse(text, rel).unwrap();
        assert_eq!(sc.kind(), kind, "{rel}");
        assert!(!sc.facts().name.is_empty() && sc.facts().steps > 0, "{rel}");
        seen.push(kind);
    }
    for k in Kind::ALL {
        assert!(seen.contains(k), "no shipped file of the family {}", k.name());
    }
}

#[test]
fn the_studies_take_the_families_that_say_what_they_measure() {
    for (rel, text) in tacit_sim::shipped_scenarios() {
        let sc = dispatch::parse(text, rel).unwrap();
        let kind = sc.kind();
        // A sweep runs exactly the families with metric columns (A, B1, B2, B3).
        let sweepable = matches!(kind, Kind::Mobile | Kind::Pair | Kind::Planar | Kind::Spatial);
        assert_eq!(!kind.sweep_metrics().is_empty(), sweepable, "{rel}");
        // Robustness follows Scenario A's and B1's claims, and only theirs.
        assert_eq!(!sc.robust_claims().is_empty(), matches!(kind, Kind::Mobile | Kind::Pair), "{rel}");
        assert_eq!(kind.animated(), matches!(kind, Kind::Mobile | Kind::Planar | Kind::Spatial), "{rel}");
    }
}

#[test]
fn a_typed_load_refuses_another_family_naming_both() {
    let (rel, text) =
        tacit_sim::shipped_scenarios().iter().find(|(r, _)| r.ends_with("b2-planar-transport.toml")).unwrap();
    let e = dispatch::parse_as::<tacit_sim::Scenario>(text, rel).unwrap_err().to_string();
    assert!(e.contains("takes Scenario A files; this one is a `manipulator-planar` (B2) file"), "{e}");
    assert!(dispatch::parse_as::<tacit_sim::arms::PlanarScenario>(text, rel).is_ok());
}
