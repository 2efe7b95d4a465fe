//! Study 5 (the estimator's discretisation): the f64 reference is the law the controllers run, it
//! has converged, and the shipped default is the form the study measures closest to it.

use tacit_controllers::manip::one_d::{Estimator, Integration};
use tacit_sim::one_d::pair::ManipScenario;
use tacit_sim::report::discretisation::{self as d, FORMS};

fn b1() -> ManipScenario {
    let dir = tacit_sim::default_scenario_dir();
    ManipScenario::load(&dir.join("manipulator/b1-sinusoid-1d.toml")).unwrap()
}

/// The f64 law of the study is the controllers' law: at 1 kHz, with the same step (Taylor2, which
/// the f64 loop also takes), the f32 controllers stay within f32 rounding of it, on B1 and on the
/// study's most demanding setting; a form that differs (Euler) does not.
#[test]
fn the_f64_law_is_the_controllers_law() {
    let base = b1();
    let settings = d::settings(&base, false);
    let hardest = settings.iter().copied().fold(settings[0], |a, s| {
        if s.a_t(base.kappa(), 1e-3) * s.frequency_hz > a.a_t(base.kappa(), 1e-3) * a.frequency_hz {
            s
        } else {
            a
        }
    });
    for s in [settings[0], hardest] {
        let sc = d::scenario(&base, &s, Integration::Taylor2, 60.0);
        let f64_loop = d::run_f64(&sc, sc.sim.control_rate_hz, 1);
        let f32_run = d::run_controllers(&sc).unwrap();
        assert_eq!(f64_loop.p_df.len(), 60_000);
        let (dp_df, dp_o) = f32_run.distance(&f64_loop);
        assert!(dp_df < 2e-5 && dp_o < 2e-5, "{s:?}: |Δp_df| = {dp_df:.3e}, |Δp_o| = {dp_o:.3e}");
        let euler = d::run_controllers(&d::scenario(&base, &s, Integration::Euler, 60.0)).unwrap();
        assert!(euler.distance(&f64_loop).0 > 100.0 * dp_df.max(1e-6), "{s:?}: the check cannot tell forms apart");
    }
}

/// The study on its quick grid: the reference converges, every form runs, the default is the best
/// form, and with it the f32 controllers add under 5% to the f64 loop's own sampling error.
#[test]
fn the_default_is_the_form_closest_to_the_continuous_law() {
    let base = b1();
    assert!(
        matches!(base.follower.estimator, Estimator::Ppc { integration, .. } if integration == Integration::default())
    );
    let settings = d::settings(&base, true);
    assert_eq!(settings.len(), 2);
    assert!(settings[1].a_t(base.kappa(), 1e-3) > 0.7, "the unseen setting is at a·T ≈ 0.74");
    let cells = d::study(&base, &settings, 60.0, &|| {}).unwrap();
    let k = FORMS.iter().position(|f| *f == Integration::default()).unwrap();
    for c in &cells {
        let mine = c.errors[k].unwrap().0;
        assert!(c.reference_error < 0.2 * mine, "{:?}: reference {:.3e} vs {mine:.3e}", c.setting, c.reference_error);
        assert!(mine <= 1.05 * c.floor, "{:?}: {mine:.3e} vs the f64 loop's {:.3e}", c.setting, c.floor);
        for (j, e) in c.errors.iter().enumerate() {
            let e = e.unwrap_or_else(|| panic!("{:?}: {} diverged", c.setting, d::form_names()[j])).0;
            assert!(
                e >= mine * 0.97,
                "{:?}: {} ({e:.3e}) beats the default ({mine:.3e})",
                c.setting,
                d::form_names()[j]
            );
        }
        // Euler is the form B1 first shipped: the study's reason to move is a real, large difference.
        assert!(c.errors[0].unwrap().0 > 5.0 * mine, "{:?}", c.setting);
    }
    assert_eq!(d::best_form(&cells), Integration::default());
}

/// At 20 kHz the plain f32 sum of p_df loses its increments' low bits; the compensated sum keeps them.
#[test]
fn the_compensated_sum_removes_the_f32_drift_at_20_khz() {
    let base = b1();
    let e = d::high_rate(&base, 20_000.0, &[Integration::Euler, Integration::EulerCompensated], 60.0).unwrap();
    assert!(e[1] < e[0] / 3.0, "plain {:.3e} m, compensated {:.3e} m", e[0], e[1]);
}
