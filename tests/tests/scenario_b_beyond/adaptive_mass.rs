//! An unknown object mass and the leader's adaptive law (`docs/adaptive-mass.md`): B5 from 30% low
//! and high, what it costs without adaptation, what the follower cannot see, the load split it
//! leaves, three robots, the projection flag, and B1 moved horizontally.

use tacit_sim::one_d::team;
use tacit_sim::LinkKind;

use super::{load_b1, load_team, rho_inf, run, vertical};

/// With every robot's object mass 30% low or high and gravity along the axis (B5), the leader's
/// adaptive law brings the tracking error over the last quarter inside B1's bound with the true mass,
/// 1.1·((c_f + 1)/3)ρ_∞ = 0.0055 m (the bound `scenario_b1.rs` checks), and M̂_o to within 1% of M_o
/// (measured: ≤ 0.4%), within 1% after less than 5 s, the projection never active.
#[test]
fn b5_adaptation_recovers_b1s_bound_from_30_percent_low_and_high() {
    let base = load_team("b5-unknown-mass-1d");
    assert!(base.leader.mass_adaptation.is_some());
    let c_f = base.followers[0].impedance.load_share as f64;
    let b1_bound = 1.1 * (c_f + 1.0) / 3.0 * rho_inf(&base);
    let m_o = base.plant.object_mass_kg;
    for m_hat in [0.7, 1.3] {
        let sc = base.clone().with_object_mass((m_hat * m_o) as f32);
        let m = run(&sc);
        assert!(m.diverged_at_s.is_none() && m.fault_ticks == 0);
        assert_eq!(m.followers[0].funnel_violations, 0, "M̂(0) = {m_hat} M_o");
        assert!(
            m.tail_max_abs_e_track_m < b1_bound,
            "M̂(0) = {m_hat} M_o: tail |p_o − p_dl| = {}",
            m.tail_max_abs_e_track_m
        );
        let ms = &m.mass;
        assert!((ms.initial_kg - m_hat * m_o).abs() < 1e-6);
        assert!(
            ms.tail_max_abs_error_kg < 0.01 * m_o,
            "M̂(0) = {m_hat} M_o: tail |M̂ − M_o| = {}",
            ms.tail_max_abs_error_kg
        );
        assert!((ms.final_kg - m_o).abs() < 0.01 * m_o, "final M̂ = {}", ms.final_kg);
        assert!(ms.within_1pct_from_s.is_some_and(|t| t < 5.0), "{ms:?}");
        assert_eq!(ms.projection_ticks, 0);
    }
}

/// Without adaptation the same wrong masses cost tens of centimetres: the leader's spring alone holds
/// the uncompensated weight (M̂ − M_o)g, since the follower's estimator absorbs it. The measured tail
/// error matches p_o − p_dl = (M̂ − M_o)g/(K(M_t + c_l M̂)) (docs/adaptive-mass.md §1) within 10%.
#[test]
fn b5_without_adaptation_the_wrong_mass_costs_tens_of_centimetres() {
    let mut base = load_team("b5-unknown-mass-1d");
    base.leader.mass_adaptation = None;
    let m_o = base.plant.object_mass_kg;
    let imp = base.leader.impedance;
    let truth = run(&base.clone().with_object_mass(m_o as f32));
    assert!(truth.tail_max_abs_e_track_m < 0.0055, "true mass: {}", truth.tail_max_abs_e_track_m);
    for m_hat in [0.7 * m_o, 1.3 * m_o] {
        let m = run(&base.clone().with_object_mass(m_hat as f32));
        let predicted = ((m_hat - m_o) * 9.81
            / (imp.stiffness_per_s2 as f64 * (imp.target_inertia_kg as f64 + imp.load_share as f64 * m_hat)))
            .abs();
        let e = m.tail_max_abs_e_track_m;
        assert!(e > 20.0 * truth.tail_max_abs_e_track_m, "M̂ = {m_hat}: {e}");
        assert!((e / predicted - 1.0).abs() < 0.1, "M̂ = {m_hat}: tail |p_o − p_dl| = {e}, predicted {predicted}");
        // The funnel still holds: the estimator follows a leader it believes is elsewhere.
        assert_eq!(m.followers[0].funnel_violations, 0);
    }
}

/// The follower cannot see the mass error (docs/adaptive-mass.md §2): its own tracking error
/// |p_o − p_df| is the same (within 5%) with the true mass and with 30% off, while the object's
/// error differs by more than 50×.
#[test]
fn b5_the_follower_cannot_see_the_mass_error() {
    let mut base = load_team("b5-unknown-mass-1d");
    base.leader.mass_adaptation = None;
    let m_o = base.plant.object_mass_kg as f32;
    let truth = run(&base.clone().with_object_mass(m_o));
    let own = truth.followers[0].tail_max_abs_e_track_m;
    for m_hat in [0.7 * m_o, 1.3 * m_o] {
        let m = run(&base.clone().with_object_mass(m_hat));
        let f = &m.followers[0];
        assert!((f.tail_max_abs_e_track_m / own - 1.0).abs() < 0.05, "{} vs {own}", f.tail_max_abs_e_track_m);
        assert!(m.tail_max_abs_e_track_m > 50.0 * truth.tail_max_abs_e_track_m);
    }
}

/// What adaptation leaves: the followers still carry c_f M̂_F (g + a), so each robot's load-share
/// residual is about c_f |M̂_F − M_o| g (1.47 N in B5), against under 1% of the weight with the true mass.
#[test]
fn b5_adaptation_fixes_the_motion_not_the_load_split() {
    let base = load_team("b5-unknown-mass-1d");
    let m_o = base.plant.object_mass_kg;
    let m = run(&base);
    let c_f = base.followers[0].impedance.load_share as f64;
    let m_f = base.followers[0].impedance.object_mass_kg as f64;
    let expected = c_f * (m_o - m_f).abs() * 9.81;
    let r = m.followers[0].tail_max_abs_load_residual_n;
    assert!((r / expected - 1.0).abs() < 0.1, "follower residual {r} N, expected {expected} N");
    let truth = run(&base.clone().with_object_mass(m_o as f32));
    assert!(truth.followers[0].tail_max_abs_load_residual_n < 0.01 * m_o * 9.81);
}

/// Three robots (B4 lifted vertically) with M̂_o(0) = 0.7 and 1.3 M_o: the leader's law keeps the
/// tracking error within (N.8)'s bound and M̂_o within 1% of M_o over the last quarter.
#[test]
fn b4_vertical_adaptation_with_three_robots() {
    let b5 = load_team("b5-unknown-mass-1d");
    let mut base = vertical(load_team("b4-three-robots-1d"));
    base.leader.mass_adaptation = b5.leader.mass_adaptation;
    let m_o = base.plant.object_mass_kg;
    for m_hat in [0.7, 1.3] {
        let sc = base.clone().with_object_mass((m_hat * m_o) as f32);
        let bound = sc.track_bound().unwrap();
        let m = run(&sc);
        assert!(m.followers.iter().all(|f| f.funnel_violations == 0));
        assert!(m.tail_max_abs_e_track_m < bound, "M̂(0) = {m_hat} M_o: {} vs {bound}", m.tail_max_abs_e_track_m);
        assert!(m.mass.tail_max_abs_error_kg < 0.01 * m_o, "M̂(0) = {m_hat} M_o: {:?}", m.mass);
    }
}

/// The projection interval is enforced and reported: with max_kg below the true mass the estimate
/// sits on the bound, `MASS_PROJECTED` is raised and counted, and the tracking error is not recovered.
#[test]
fn mass_projection_is_flagged_and_counted() {
    let mut sc = load_team("b5-unknown-mass-1d");
    sc.leader.mass_adaptation.as_mut().unwrap().max_kg = 0.9;
    let mut flagged = 0u64;
    let m = team::run(&sc, LinkKind::InProc, &Default::default(), |r| {
        if r.commands[0].status.flags & tacit_controllers::flags::MASS_PROJECTED != 0 {
            flagged += 1;
        }
    })
    .unwrap();
    assert_eq!(m.mass.projection_ticks, flagged);
    assert!(flagged > sc.steps() / 2, "flagged on {flagged} ticks");
    assert_eq!(m.mass.final_kg, 0.9f32 as f64);
    assert!(m.tail_max_abs_e_track_m > 0.01, "tail |p_o − p_dl| = {}", m.tail_max_abs_e_track_m);
}

/// B1 as shipped moves horizontally: there a wrong mass only rescales the loop gain. Measured honestly:
/// 1.3 and 0.7 M_o still keep B1's bound, 0.6 M_o loses it, and the adaptive law, with a regressor of
/// only the sinusoid's acceleration (≈ 0.2 m/s²), cannot fix that within the run.
#[test]
fn horizontal_wrong_mass_matters_only_when_low_and_adaptation_needs_gravity() {
    let b1 = load_b1("b1-sinusoid-1d");
    let bound = 1.1 * (b1.follower.impedance.load_share as f64 + 1.0) / 3.0 * 0.01;
    let mut base = load_team("b5-unknown-mass-1d");
    base.plant.gravity_mps2 = 0.0;
    base.leader.impedance.gravity_mps2 = 0.0;
    for f in &mut base.followers {
        f.impedance.gravity_mps2 = 0.0;
    }
    let adaptive = base.clone();
    base.leader.mass_adaptation = None;
    assert!(run(&base.clone().with_object_mass(1.3)).tail_max_abs_e_track_m < bound);
    // With the Euler step (before study 5) 0.7 M_o lost it (0.0069 m); with Taylor2 it holds and 0.6 loses it.
    assert!(run(&base.clone().with_object_mass(0.7)).tail_max_abs_e_track_m < bound);
    let low = run(&base.clone().with_object_mass(0.6));
    assert!(low.tail_max_abs_e_track_m > bound, "0.6 M_o horizontally: {}", low.tail_max_abs_e_track_m);
    let a = run(&adaptive.with_object_mass(0.6));
    assert!(a.mass.final_kg < 0.8, "M̂ moved to {} without gravity", a.mass.final_kg);
    assert!(a.tail_max_abs_e_track_m > bound);
}
