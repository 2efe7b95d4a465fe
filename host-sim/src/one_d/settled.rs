//! The window a claim against an ultimate bound ρ_∞ is judged over: the last quarter of the run,
//! from the time ρ(t) is within [`SETTLED_TOLERANCE`] of ρ_∞. Before then the bound the theorem gives,
//! ρ(t) in (3.27) and Corollary 3.2 (or (N.7)–(N.8) for a team), is looser than ρ_∞: judged there a
//! slowly shrinking funnel would pass a run over the final bound, or fail one that keeps ρ(t).

use crate::output::claim::{settled_from_s, Window, SETTLED_TOLERANCE};
use serde::Serialize;
use tacit_controllers::manip::one_d::Estimator;

/// The maxima of a one-coordinate run over its settled window.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Settled {
    /// When ρ(t) comes within [`SETTLED_TOLERANCE`] of ρ_∞ (`None`: never, or a baseline estimator).
    pub rho_settled_s: Option<f64>,
    /// The window's first sample: the later of the last quarter's start and `rho_settled_s`.
    pub from_s: Option<f64>,
    /// Samples of the run in the window (0: the run never reached it).
    pub samples: u64,
    /// Over the window: max |p_dl − p_df| (the largest over followers), `None` with no sample.
    pub max_abs_e_est_m: Option<f64>,
    /// Over the window: max |p_o − p_dl|, `None` with no sample.
    pub max_abs_e_track_m: Option<f64>,
    #[serde(skip)]
    from_tick: Option<u64>,
    #[serde(skip)]
    end_s: f64,
    #[serde(skip)]
    quarter_s: f64,
}

impl Settled {
    /// The window of a run of `steps` ticks at `rate_hz` whose followers' estimator is `estimator`.
    pub fn new(estimator: &Estimator, steps: u64, rate_hz: f64) -> Self {
        let rho_settled_s = match *estimator {
            Estimator::Ppc { rho0_m, rho_inf_m, decay_per_s, .. } => {
                settled_from_s(rho0_m as f64, rho_inf_m as f64, decay_per_s as f64, SETTLED_TOLERANCE)
            }
            Estimator::Baseline { .. } => None,
        };
        let quarter = steps - steps / 4;
        let from_tick = rho_settled_s
            .map(|t| (t * rate_hz).ceil())
            .filter(|t| t.is_finite() && *t < steps as f64)
            .map(|t| (t as u64).max(quarter));
        Settled {
            rho_settled_s,
            from_s: from_tick.map(|k| k as f64 / rate_hz),
            from_tick,
            end_s: steps as f64 / rate_hz,
            quarter_s: quarter as f64 / rate_hz,
            ..Default::default()
        }
    }

    /// One sample at `tick`: |p_dl − p_df| (the largest over followers) and |p_o − p_dl|.
    pub fn observe(&mut self, tick: u64, abs_e_est_m: f64, abs_e_track_m: f64) {
        if self.from_tick.is_some_and(|k| tick >= k) {
            self.samples += 1;
            let max = |m: &mut Option<f64>, x: f64| *m = Some(m.map_or(x, |v| v.max(x)));
            max(&mut self.max_abs_e_est_m, abs_e_est_m);
            max(&mut self.max_abs_e_track_m, abs_e_track_m);
        }
    }

    /// The window as a claim sees it: reached, or why not ("too short to settle").
    pub fn window(&self) -> Window {
        Window::settled(self.samples, self.rho_settled_s, self.quarter_s, self.end_s)
    }

    /// How the window reads in a claim's measured value: "from t = 45 s, 15000 samples".
    pub fn describe(&self) -> String {
        match self.from_s {
            Some(t) => format!("from t = {} s ({} samples)", crate::output::claim::sig(t, 4), self.samples),
            None => "no window".into(),
        }
    }
}
