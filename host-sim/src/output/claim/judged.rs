//! A claim judged on a run that may not have reached what it judges (it stopped early, it was too
//! short for the window the claim is over, or its funnel had not settled there): the verdict, and a
//! measured value that names every reason a claim does not hold.

use super::{sig, Claim, Verdict};

/// How close to ρ_∞ the performance function ρ(t) must be before a claim against the ultimate bound
/// ρ_∞ is judged: ρ(t) ≤ (1 + tolerance)·ρ_∞.
pub const SETTLED_TOLERANCE: f64 = 0.01;

/// The first time the performance function ρ(t) = (ρ₀ − ρ_∞)e^{−λt} + ρ_∞ (thesis §2.2.3, the
/// function of (2.19) and (3.18)) is within `tolerance` of ρ_∞: t = ln((ρ₀ − ρ_∞)/(tolerance·ρ_∞))/λ,
/// 0 if ρ₀ already is; `None` if it never comes (λ ≤ 0, or non-finite parameters).
pub fn settled_from_s(rho0: f64, rho_inf: f64, decay_per_s: f64, tolerance: f64) -> Option<f64> {
    let excess = rho0 - rho_inf;
    let allowed = tolerance * rho_inf;
    if !(excess.is_finite() && allowed.is_finite() && decay_per_s.is_finite()) {
        return None;
    }
    if excess <= allowed {
        return Some(0.0);
    }
    if decay_per_s <= 0.0 || allowed <= 0.0 {
        return None;
    }
    Some((excess / allowed).ln() / decay_per_s)
}

/// One claim judged on one run: its text, its verdict and what was measured. A claim that is not
/// evaluated says why in `measured`, before whatever the run did measure.
#[derive(Clone, Debug, PartialEq)]
pub struct Judged {
    pub text: String,
    pub verdict: Verdict,
    pub measured: String,
}

impl Judged {
    pub fn new(text: impl Into<String>, verdict: Verdict, measured: impl Into<String>) -> Self {
        Judged { text: text.into(), verdict, measured: measured.into() }
    }

    pub fn holds(&self) -> bool {
        self.verdict == Verdict::Holds
    }

    /// As a two-valued [`Claim`]: a claim not evaluated does not hold, and its measured value starts
    /// with "not evaluated: " and why.
    pub fn to_claim(&self) -> Claim {
        Claim { text: self.text.clone(), holds: self.holds(), measured: self.measured.clone() }
    }

    /// The claim as `summary.json` holds it: `claim`, `holds`, `verdict` and `measured`.
    pub fn json(&self) -> serde_json::Value {
        serde_json::json!({
            "claim": self.text,
            "holds": self.holds(),
            "verdict": self.verdict,
            "measured": self.measured,
        })
    }
}

impl serde::Serialize for Judged {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.json().serialize(s)
    }
}

/// A window of the run a claim is over (its last quarter, the part of it where the funnel has
/// settled): reached, or not and why.
#[derive(Clone, Debug, PartialEq)]
pub struct Window(Option<String>);

impl Window {
    /// A window with at least one sample of the run in it.
    pub fn reached() -> Self {
        Window(None)
    }

    /// A window the run never reached, for the reason `why`.
    pub fn unreached(why: impl Into<String>) -> Self {
        Window(Some(why.into()))
    }

    /// The run's last quarter, from `from_s`, with `samples` samples of the run in it.
    pub fn last_quarter(samples: u64, from_s: f64) -> Self {
        Window::part(samples, "last quarter", from_s)
    }

    /// The part of the run called `name` ("last half"), from `from_s`, with `samples` samples in it.
    pub fn part(samples: u64, name: &str, from_s: f64) -> Self {
        if samples > 0 {
            Window::reached()
        } else {
            Window::unreached(format!("the run never reached its {name} (from t = {} s)", sig(from_s, 4)))
        }
    }

    /// The last sample of a run that ended at `end_s`, for a claim on the final state against a bound
    /// that holds once ρ(t) is within [`SETTLED_TOLERANCE`] of ρ_∞ (from `settled_s`).
    pub fn final_sample(end_s: f64, settled_s: Option<f64>) -> Self {
        let reached = settled_s.is_some_and(|t| end_s >= t);
        Window::settled(u64::from(reached), settled_s, 0.0, end_s)
    }

    /// The last quarter (from `quarter_s`) once ρ(t) is within [`SETTLED_TOLERANCE`] of ρ_∞ (from
    /// `settled_s`, `None` if it never is), with `samples` samples of the run in it; the run was
    /// planned to end at `end_s`.
    pub fn settled(samples: u64, settled_s: Option<f64>, quarter_s: f64, end_s: f64) -> Self {
        if samples > 0 {
            return Window::reached();
        }
        let pct = SETTLED_TOLERANCE * 100.0;
        match settled_s {
            Some(t) if t < end_s => Window::unreached(format!(
                "the run never reached its last quarter once ρ was within {pct}% of ρ_∞ (from t = {} s)",
                sig(t.max(quarter_s), 4)
            )),
            Some(t) => Window::unreached(format!(
                "too short to settle: ρ is within {pct}% of ρ_∞ from t = {} s, the run ends at t = {} s",
                sig(t, 4),
                sig(end_s, 4)
            )),
            None => Window::unreached(format!("too short to settle: ρ never comes within {pct}% of ρ_∞")),
        }
    }
}

/// What a run reached, against which each of its claims is judged.
#[derive(Clone, Debug, PartialEq)]
pub struct Reach {
    /// Why the run did not reach its planned end; `None` if it did.
    stopped: Option<String>,
}

impl Reach {
    /// A run of `steps` of its `planned` ticks, stopped at `diverged_at_s` if it diverged.
    pub fn of(diverged_at_s: Option<f64>, steps: u64, planned: u64) -> Self {
        let stopped = if steps == 0 {
            Some("the run has no sample (0 ticks)".to_string())
        } else if let Some(t) = diverged_at_s {
            Some(format!("the run diverged at t = {} s and stopped there ({steps} of {planned} ticks)", sig(t, 4)))
        } else if steps < planned {
            Some(format!("the run stopped after {steps} of {planned} ticks"))
        } else {
            None
        };
        Reach { stopped }
    }

    /// The run reached its planned end, with at least one sample.
    pub fn reached_end(&self) -> bool {
        self.stopped.is_none()
    }

    /// A claim over every sample of the run: failed by any sample that breaks it (`kept` false, with
    /// `measured` saying which, and why the run stopped if it did), held if the run reached its end,
    /// otherwise not evaluated.
    pub fn every(&self, text: impl Into<String>, kept: bool, measured: impl Into<String>) -> Judged {
        let measured = measured.into();
        match (&self.stopped, kept) {
            (None, false) => Judged::new(text, Verdict::Fails, measured),
            (Some(why), false) => Judged::new(text, Verdict::Fails, format!("{measured}; and {why}")),
            (None, true) => Judged::new(text, Verdict::Holds, measured),
            (Some(why), true) => {
                Judged::new(text, Verdict::NotEvaluated, format!("not evaluated: {why}; so far {measured}"))
            }
        }
    }

    /// A claim over `window`: judged by `kept` if the run reached its end and the window, otherwise
    /// not evaluated (what the run measured there, if anything, is not shown: it is not the window's).
    pub fn over(&self, window: &Window, text: impl Into<String>, kept: bool, measured: impl Into<String>) -> Judged {
        let why: Vec<&str> = [self.stopped.as_deref(), window.0.as_deref()].into_iter().flatten().collect();
        if why.is_empty() {
            Judged::new(text, if kept { Verdict::Holds } else { Verdict::Fails }, measured)
        } else {
            Judged::new(text, Verdict::NotEvaluated, format!("not evaluated: {}", why.join("; ")))
        }
    }

    /// The claim that the run reached its planned end; `ran` says how far it got when it did.
    pub fn to_end(&self, text: impl Into<String>, ran: impl Into<String>) -> Judged {
        match &self.stopped {
            None => Judged::new(text, Verdict::Holds, ran),
            Some(why) => Judged::new(text, Verdict::Fails, why.clone()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rho_settles_where_the_exponential_says() {
        // (0.5 − 0.01)e^{−t} = 10⁻⁴: t = ln 4900.
        let t = settled_from_s(0.5, 0.01, 1.0, 0.01).unwrap();
        assert!((t - 4900f64.ln()).abs() < 1e-12, "{t}");
        assert_eq!(settled_from_s(0.0101, 0.01, 1.0, 0.01), Some(0.0));
        assert_eq!(settled_from_s(0.5, 0.01, 0.0, 0.01), None);
    }

    #[test]
    fn a_claim_the_run_did_not_reach_is_not_evaluated_and_says_why() {
        let short = Reach::of(None, 0, 100);
        let c = short.every("no fault", true, "0 fault ticks");
        assert_eq!(c.verdict, Verdict::NotEvaluated);
        assert!(c.measured.starts_with("not evaluated: the run has no sample"), "{}", c.measured);
        assert!(!c.to_claim().holds);
        let end = Reach::of(None, 100, 100);
        let w = Window::settled(0, Some(170.0), 45.0, 60.0);
        let c = end.over(&w, "tracking", true, "0.001 m");
        assert_eq!(c.verdict, Verdict::NotEvaluated);
        assert!(c.measured.contains("too short to settle"), "{}", c.measured);
        assert_eq!(end.over(&Window::reached(), "t", false, "x").verdict, Verdict::Fails);
        assert_eq!(end.to_end("bounded", "ran").verdict, Verdict::Holds);
        assert_eq!(Reach::of(Some(0.4), 40, 100).to_end("bounded", "ran").verdict, Verdict::Fails);
    }
}
