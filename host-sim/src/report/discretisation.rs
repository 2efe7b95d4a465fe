//! Study 5: the estimator's discretisation. B1's follower runs (3.18)–(3.19) once per period; the
//! discrete forms of [`Integration`] differ in what ė uses and how p_df advances. Each is run through
//! the real f32 controllers (in-process) and compared with the continuous law: the same closed loop
//! with both laws written here in f64 and run at [`REFERENCE_HZ`], whose own error is measured
//! against a run at [`CHECK_HZ`].
//!
//! The f64 laws below are the impedance law (3.10)–(3.14) of both robots and the estimator
//! (3.18)–(3.19) with the exact derivative, as `tacit_controllers::manip::one_d` states them; a test
//! checks that at 1 kHz they agree with the f32 controllers to f32 rounding.

use crate::one_d::pair::{self, ManipScenario};
use crate::one_d::team::integration_name;
use crate::LinkKind;
use anyhow::Result;
use rayon::prelude::*;
use tacit_controllers::manip::one_d::{Estimator, ImpedanceParams, Integration};

/// The continuous law's stand-in: the closed loop in f64 at this rate.
pub const REFERENCE_HZ: f64 = 100_000.0;
/// The rate whose distance from [`REFERENCE_HZ`] bounds the reference's own error.
pub const CHECK_HZ: f64 = 20_000.0;
/// Every form the study compares, the first as shipped before it.
pub const FORMS: [Integration; 5] = [
    Integration::Euler,
    Integration::EulerPrevious,
    Integration::EulerCompensated,
    Integration::Taylor2,
    Integration::Exponential,
];

/// One setting of B1: the estimator gain k (m/s), ρ_∞ (m) and the leader's frequency (Hz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Setting {
    pub gain: f64,
    pub rho_inf: f64,
    pub frequency_hz: f64,
}

impl Setting {
    /// B1 as shipped.
    pub fn shipped(sc: &ManipScenario) -> Setting {
        let Estimator::Ppc { gain_mps, rho_inf_m, .. } = sc.follower.estimator else {
            return Setting { gain: 0.0, rho_inf: 0.0, frequency_hz: 0.0 };
        };
        Setting {
            gain: gain_mps as f64,
            rho_inf: rho_inf_m as f64,
            frequency_hz: sc.leader.trajectory.frequency_hz as f64,
        }
    }

    /// The same setting once written in the scenario's f32.
    pub fn same(&self, o: &Setting) -> bool {
        let f = |x: f64| x as f32;
        f(self.gain) == f(o.gain) && f(self.rho_inf) == f(o.rho_inf) && f(self.frequency_hz) == f(o.frequency_hz)
    }

    /// a·T = 2κk/ρ_∞ · T: the linearised estimator's pole, in periods, at the funnel's steady width.
    pub fn a_t(&self, kappa: f64, dt: f64) -> f64 {
        2.0 * kappa * self.gain / self.rho_inf * dt
    }
}

/// The settings: B1's, and a grid around it up to a·T ≈ 0.74 and a five times faster leader.
pub fn settings(sc: &ManipScenario, quick: bool) -> Vec<Setting> {
    let b1 = Setting::shipped(sc);
    let mut v = vec![b1];
    let gains: &[f64] = if quick { &[1.85] } else { &[0.5, 1.0, 1.85] };
    let rhos: &[f64] = if quick { &[0.01] } else { &[0.01, 0.005] };
    let freqs: &[f64] = if quick { &[0.2] } else { &[0.1, 0.2] };
    for &gain in gains {
        for &rho_inf in rhos {
            for &frequency_hz in freqs {
                let s = Setting { gain, rho_inf, frequency_hz };
                if !s.same(&b1) && s.a_t(sc.kappa(), 1.0 / sc.sim.control_rate_hz) < 1.0 {
                    v.push(s);
                }
            }
        }
    }
    v
}

/// B1 at `s`, with `form` and the study's duration.
pub fn scenario(base: &ManipScenario, s: &Setting, form: Integration, duration_s: f64) -> ManipScenario {
    let mut sc = base.clone();
    sc.sim.duration_s = duration_s;
    sc.leader.trajectory.frequency_hz = s.frequency_hz as f32;
    if let Estimator::Ppc { gain_mps, rho_inf_m, integration, .. } = &mut sc.follower.estimator {
        *gain_mps = s.gain as f32;
        *rho_inf_m = s.rho_inf as f32;
        *integration = form;
    }
    sc
}

/// p_o and p_df at each sample of one run.
#[derive(Clone, Debug, Default)]
pub struct Samples {
    pub p_o: Vec<f64>,
    pub p_df: Vec<f64>,
    /// max |ξ| over the run (the f64 law only).
    pub max_abs_xi: f64,
}

impl Samples {
    /// max |Δp_df| and max |Δp_o| against `r` over the samples both have (m).
    pub fn distance(&self, r: &Samples) -> (f64, f64) {
        let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
        (d(&self.p_df, &r.p_df), d(&self.p_o, &r.p_o))
    }
}

/// The f32 controllers in process, sampled at every tick.
pub fn run_controllers(sc: &ManipScenario) -> Result<Samples> {
    let mut s = Samples::default();
    pair::run(sc, LinkKind::InProc, |r| {
        s.p_o.push(r.p_o);
        s.p_df.push(r.p_df());
    })?;
    Ok(s)
}

/// The impedance law (3.10)–(3.14) in one coordinate, f64: U_i for the object at (p_o, ṗ_o), the
/// desired (p_d, ṗ_d, p̈_d) and the wrist force F_i.
fn impedance(p: &ImpedanceParams, po: f64, vo: f64, d: (f64, f64, f64), force: f64) -> f64 {
    let f = |x: f32| x as f64;
    // p̈_cmd = p̈_d − D(ṗ_o − ṗ_d) − K(p_o − p_d) (3.14).
    let a_cmd = d.2 - f(p.damping_per_s) * (vo - d.1) - f(p.stiffness_per_s2) * (po - d.0);
    // F_d = F_int − c_i(G_o + M_o p̈_cmd) (3.12).
    let f_d = f(p.internal_force_n) - f(p.load_share) * f(p.object_mass_kg) * (f(p.gravity_mps2) + a_cmd);
    // V = p̈_cmd + M_t⁻¹(F − F_d) (3.11), U = −F + M_i V + G_i (3.10).
    let v = a_cmd + (force - f_d) / f(p.target_inertia_kg);
    -force + f(p.robot_mass_kg) * (v + f(p.gravity_mps2))
}

/// The closed loop of B1 with both laws in f64 at `rate_hz`, sampled every `every` steps: the
/// plant of [`crate::one_d::team`] (rigid chain, zero-order hold, the wrists reading the force
/// under the previous command) and the estimator (3.18)–(3.19) with a second-order step (the loop's
/// error is O(Δt), from the force's one-period delay; [`CHECK_HZ`] measures it).
pub fn run_f64(sc: &ManipScenario, rate_hz: f64, every: usize) -> Samples {
    let Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, gain_mps, .. } = sc.follower.estimator else {
        return Samples::default();
    };
    let (rho0, rho_inf, l, k) = (rho0_m as f64, rho_inf_m as f64, decay_per_s as f64, gain_mps as f64);
    let pl = &sc.plant;
    let (ml, mf, g) = (pl.leader_mass_kg, pl.follower_mass_kg, pl.gravity_mps2);
    let total = ml + mf + pl.object_mass_kg;
    let kappa = sc.kappa();
    let tr = &sc.leader.trajectory;
    let (off, vel, amp, w) = (
        tr.offset_m as f64,
        tr.velocity_mps as f64,
        tr.amplitude_m as f64,
        std::f64::consts::TAU * tr.frequency_hz as f64,
    );
    let dt = 1.0 / rate_hz;
    let steps = (sc.sim.duration_s * rate_hz).round() as usize;
    let (mut p, mut v) = (sc.initial.object_position_m, sc.initial.object_velocity_mps);
    let (mut f_l, mut f_f) = (0.0, 0.0);
    let mut p_df = p;
    let mut out = Samples::default();
    for i in 0..steps {
        let t = i as f64 * dt;
        let d_l = (off + vel * t + amp * (w * t).sin(), vel + amp * w * (w * t).cos(), -amp * w * w * (w * t).sin());
        let u_l = impedance(&sc.leader.impedance, p, v, d_l, f_l);
        let decay = (-l * t).exp();
        let (rho, rho_dot) = ((rho0 - rho_inf) * decay + rho_inf, -l * (rho0 - rho_inf) * decay);
        let xi = kappa * (p - p_df) / rho;
        out.max_abs_xi = out.max_abs_xi.max(xi.abs());
        // (3.18) and its exact derivative (3.19), ė = κ(ṗ_o − ṗ_df).
        let v_df = k * ((1.0 + xi) / (1.0 - xi)).ln();
        let a_df = 2.0 * k / (1.0 - xi * xi) * (kappa * (v - v_df) / rho - xi * rho_dot / rho);
        let u_f = impedance(&sc.follower.impedance, p, v, (p_df, v_df, a_df), f_f);
        if i % every == 0 {
            out.p_o.push(p);
            out.p_df.push(p_df);
        }
        let a = (u_l + u_f) / total - g;
        f_l = ml * (a + g) - u_l;
        f_f = mf * (a + g) - u_f;
        p += v * dt + 0.5 * a * dt * dt;
        v += a * dt;
        p_df += dt * v_df + 0.5 * dt * dt * a_df;
    }
    out
}

/// One setting's results.
#[derive(Clone, Debug)]
pub struct Cell {
    pub setting: Setting,
    pub a_t: f64,
    /// max |Δp_df| between the reference at [`CHECK_HZ`] and at [`REFERENCE_HZ`] (m).
    pub reference_error: f64,
    /// max |Δp_df| of the f64 law at the control rate from the reference (m): what sampling the
    /// loop costs before any f32 rounding or choice of form.
    pub floor: f64,
    /// max |ξ| of the reference: near 1 the estimator is stiff (h ∝ 1/(1 − ξ²)).
    pub max_abs_xi: f64,
    /// Per form of [`FORMS`]: (max |p_df − p_df,ref|, max |p_o − p_o,ref|) in m, or `None` when the
    /// run stopped early (diverged).
    pub errors: Vec<Option<(f64, f64)>>,
}

/// Runs the study over `settings` for `duration_s` each; `tick` after each setting.
pub fn study(
    base: &ManipScenario,
    settings: &[Setting],
    duration_s: f64,
    tick: &(dyn Fn() + Sync),
) -> Result<Vec<Cell>> {
    let rate = base.sim.control_rate_hz;
    settings
        .par_iter()
        .map(|s| {
            let sc = scenario(base, s, Integration::Euler, duration_s);
            let reference = run_f64(&sc, REFERENCE_HZ, (REFERENCE_HZ / rate).round() as usize);
            let check = run_f64(&sc, CHECK_HZ, (CHECK_HZ / rate).round() as usize);
            let mut errors = Vec::new();
            for form in FORMS {
                let run = run_controllers(&scenario(base, s, form, duration_s))?;
                errors.push((run.p_df.len() == reference.p_df.len()).then(|| run.distance(&reference)));
            }
            tick();
            Ok(Cell {
                setting: *s,
                a_t: s.a_t(sc.kappa(), 1.0 / rate),
                reference_error: check.distance(&reference).0,
                max_abs_xi: reference.max_abs_xi,
                floor: run_f64(&sc, rate, 1).distance(&reference).0,
                errors,
            })
        })
        .collect()
}

/// The form with the smallest worst p_df error over all cells (a diverged run counts as worst).
pub fn best_form(cells: &[Cell]) -> Integration {
    let worst = |k: usize| cells.iter().map(|c| c.errors[k].map_or(f64::INFINITY, |e| e.0)).fold(0.0, f64::max);
    let k = (0..FORMS.len()).min_by(|a, b| worst(*a).total_cmp(&worst(*b))).unwrap_or(0);
    FORMS[k]
}

/// The worst p_df error of form `k` over `cells` (m).
pub fn worst_error(cells: &[Cell], k: usize) -> f64 {
    cells.iter().map(|c| c.errors[k].map_or(f64::INFINITY, |e| e.0)).fold(0.0, f64::max)
}

/// The TOML names of [`FORMS`].
pub fn form_names() -> Vec<&'static str> {
    FORMS.iter().map(|f| integration_name(*f)).collect()
}

/// The f32 position update at a high rate: B1's setting at `rate_hz`, for `forms`; per form the
/// max |p_df − p_df,ref| (m), the reference sampled at the same instants.
pub fn high_rate(base: &ManipScenario, rate_hz: f64, forms: &[Integration], duration_s: f64) -> Result<Vec<f64>> {
    let mut sc = scenario(base, &Setting::shipped(base), Integration::Euler, duration_s);
    sc.sim.control_rate_hz = rate_hz;
    let reference = run_f64(&sc, REFERENCE_HZ, (REFERENCE_HZ / rate_hz).round() as usize);
    forms
        .par_iter()
        .map(|&form| {
            let run = run_controllers(&scenario(&sc, &Setting::shipped(&sc), form, duration_s))?;
            Ok(run.distance(&reference).0)
        })
        .collect()
}
