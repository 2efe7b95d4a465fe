//! The adaptive object mass on B2's arm leader (docs/adaptive-mass.md §5): B2 in a vertical plane,
//! every robot configured with a wrong mass. The leader learns the mass from its own impedance
//! error; the follower cannot see the error at all; the projection interval is enforced and
//! counted; in B2's horizontal plane the mass is barely observable.

use tacit_sim::arms::{self, ArmMetrics, PlanarScenario};
use tacit_sim::LinkKind;

const FILE: &str = "b2-unknown-mass-vertical";

fn text() -> String {
    let p = tacit_sim::default_scenario_dir().join("manipulator").join(format!("{FILE}.toml"));
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn scenario() -> PlanarScenario {
    PlanarScenario::parse(&text(), FILE).unwrap_or_else(|e| panic!("{e}"))
}

fn run(sc: &PlanarScenario) -> ArmMetrics {
    arms::run(sc, LinkKind::InProc, &Default::default(), |_| {}).unwrap_or_else(|e| panic!("{e:#}"))
}

fn claims_hold(sc: &PlanarScenario, m: &ArmMetrics) -> Vec<(String, bool)> {
    arms::claims(sc, m).into_iter().map(|c| (c.text, c.holds)).collect()
}

fn without_adaptation(mut sc: PlanarScenario) -> PlanarScenario {
    sc.leader.mass_adaptation = None;
    sc
}

/// From 30% low and 30% high, the leader's M̂_o settles within 1% of the bar's 4 kg, with no
/// projection, and every claim of the file holds: B2's tracking bounds over the last quarter.
#[test]
fn the_adaptive_leader_learns_the_mass_from_either_side() {
    let base = scenario();
    let m_o = base.plant.object_mass_kg;
    assert_eq!(base.leader.arm.object.mass_kg, 2.8, "the file starts 30% low");
    for (m_hat, settle_by_s) in [(0.7, 5.0), (1.3, 7.5)] {
        let sc = base.clone().with_assumed_mass((m_hat * m_o) as f32);
        let m = run(&sc);
        for (claim, ok) in claims_hold(&sc, &m) {
            assert!(ok, "M̂(0) = {m_hat} M_o: `{claim}` does not hold: {m:#?}");
        }
        assert_eq!(m.mass.projection_ticks, 0);
        let from = m.mass.within_1pct_from_s.expect("M̂_o settles within 1%");
        assert!(from < settle_by_s, "M̂(0) = {m_hat} M_o: within 1% only from {from} s");
        assert!((m.mass.final_kg - m_o).abs() < 0.005 * m_o, "M̂_o ends at {}", m.mass.final_kg);
        assert_eq!(m.funnel_violations, 0);
    }
}

/// Without adaptation the wrong mass is a constant force the team does not compensate: the bar
/// sits off the leader's path by (M̂ − M_o) g / (K (M_t + c_l M̂)), M_t = M̂ (the target inertia
/// follows the configured mass), within 3%: 7 to 14 times B2's bound.
#[test]
fn a_fixed_wrong_mass_sags_by_the_predicted_offset() {
    let base = without_adaptation(scenario());
    let m_o = base.plant.object_mass_kg;
    let k = base.leader.arm.impedance.stiffness_per_s2 as f64;
    let c_l = base.leader.arm.impedance.load_share as f64;
    let g = 9.81;
    for m_hat in [0.7 * m_o, 1.3 * m_o] {
        let sc = base.clone().with_assumed_mass(m_hat as f32);
        let m = run(&sc);
        let predicted = ((m_hat - m_o) * g / (k * (m_hat + c_l * m_hat))).abs();
        let measured = m.tail_max_abs_e_track[1];
        assert!(
            (measured - predicted).abs() < 0.03 * predicted,
            "M̂ = {m_hat} kg: tail |p_o − p_dl|_y = {measured}, predicted {predicted}"
        );
        let tail = sc.claims.tail_max_tracking_error.expect("the file states a tail bound")[1];
        assert!(measured > 7.0 * tail, "{measured} against the bound {tail}");
        let kept: Vec<_> = claims_hold(&sc, &m).into_iter().filter(|(c, _)| c.contains("last quarter")).collect();
        assert!(kept.iter().any(|(_, ok)| !ok), "the tail claim should fail without adaptation: {kept:?}");
    }
}

/// The follower cannot observe the mass error (docs §2, per coordinate): its own tracking error
/// |p_o − p_df| over the last quarter is the same (below 0.1 mm) with M̂ = 0.7, 1.0 and 1.3 M_o,
/// while the bar's distance from the leader's path differs by 0.15 m and more.
#[test]
fn the_follower_cannot_see_the_mass_error() {
    let base = without_adaptation(scenario());
    let m_o = base.plant.object_mass_kg;
    let mut own = Vec::new();
    let mut leader = Vec::new();
    for m_hat in [0.7, 1.0, 1.3] {
        let sc = base.clone().with_assumed_mass((m_hat * m_o) as f32);
        let mut worst: f64 = 0.0;
        let tail_from = sc.steps() - sc.steps() / 4;
        let m = arms::run(&sc, LinkKind::InProc, &Default::default(), |r| {
            if r.tick >= tail_from {
                worst = worst.max((r.pose - r.p_df()).abs().max());
            }
        })
        .unwrap_or_else(|e| panic!("{e:#}"));
        own.push(worst);
        leader.push(m.tail_max_abs_e_track[1]);
    }
    assert!(own.iter().all(|e| *e < 1e-4), "the follower's own |p_o − p_df|: {own:?}");
    assert!(leader[0] > 0.15 && leader[2] > 0.1 && leader[1] < 0.001, "|p_o − p_dl|_y: {leader:?}");
}

/// With an interval that excludes the true mass the estimate sits on its bound; every tick on which
/// the projection cut the step is flagged and counted, and the mass claim fails.
#[test]
fn mass_projection_is_flagged_and_counted() {
    let mut sc = scenario();
    sc.leader.mass_adaptation.as_mut().expect("the file adapts").max_kg = 3.5;
    let m = run(&sc);
    assert_eq!(m.mass.final_kg, 3.5);
    assert!(m.mass.projection_ticks > sc.steps() * 9 / 10, "{} projection ticks", m.mass.projection_ticks);
    let mass_claim =
        claims_hold(&sc, &m).into_iter().find(|(c, _)| c.starts_with("M̂_o settles")).expect("a mass claim");
    assert!(!mass_claim.1, "{mass_claim:?}");
}

/// In B2's horizontal plane the regressor φ = p̈_cmd is small (about 0.2 m/s²): the estimate barely
/// moves (less than 5% of the error in 12 s), as for B1 horizontal (docs §3).
#[test]
fn in_the_horizontal_plane_the_mass_is_barely_observable() {
    let flat = text().replace("gravity_mps2 = [0.0, -9.81, 0.0]", "gravity_mps2 = [0.0, 0.0, 0.0]");
    assert_ne!(flat, text(), "the file's gravity line changed");
    let sc = PlanarScenario::parse(&flat, "horizontal").unwrap_or_else(|e| panic!("{e}"));
    let m = run(&sc);
    let moved = m.mass.final_kg - m.mass.initial_kg;
    assert!(moved > 0.0 && moved < 0.05 * (m.mass.true_kg - m.mass.initial_kg), "M̂_o moved {moved} kg");
}

/// A starting mass outside the projection interval is refused at load, pointing at the key.
#[test]
fn a_starting_mass_outside_the_interval_is_refused() {
    let bad = text().replace("assumed_mass_kg = 2.8", "assumed_mass_kg = 0.5");
    let err = PlanarScenario::parse(&bad, FILE).expect_err("0.5 kg is below min_kg = 1").to_string();
    assert!(err.contains("object.assumed_mass_kg"), "{err}");
}
