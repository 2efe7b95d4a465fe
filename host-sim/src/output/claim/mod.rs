//! One claim judged on one run, the unit of every verdict `tacit run`, `tacit sweep` and `tacit
//! report` print: its text, whether it holds, and what was measured.

/// One claim, judged on one run.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Claim {
    #[serde(rename = "claim")]
    pub text: String,
    pub holds: bool,
    /// What was measured, in words and figures.
    pub measured: String,
}

/// A claim from its text, verdict and measured value.
pub fn claim(text: impl Into<String>, holds: bool, measured: impl Into<String>) -> Claim {
    Claim { text: text.into(), holds, measured: measured.into() }
}

/// `x` with `digits` significant digits, for a measured value: scientific below 10⁻³ and from 10⁵,
/// never a negative zero, `0` for zero.
pub fn sig(x: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if a == 0.0 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        return format!("{:.*e}", digits - 1, x);
    }
    let exponent = a.log10().floor() as i32;
    let mut decimals = (digits as i32 - 1 - exponent).max(0) as usize;
    // Rounding can carry into the next decade (0.00999… → 0.0100): one decimal fewer then.
    let rounded: f64 = format!("{a:.decimals$}").parse().unwrap_or(a);
    if rounded >= 10f64.powi(exponent + 1) && decimals > 0 {
        decimals -= 1;
    }
    fixed(x, decimals)
}

/// `x` with `decimals` decimals, never a negative zero ("-0.0000" reads as "0.0000").
pub fn fixed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// The failures of `tacit run` for these claims: one line per claim that does not hold.
pub fn failures(claims: &[Claim]) -> Vec<String> {
    claims.iter().filter(|c| !c.holds).map(|c| format!("{} ({})", c.text, c.measured)).collect()
}

/// The verdict on a claim of a run that may have stopped before its end (B2/B3, N-robot teams).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Verdict {
    Holds,
    Fails,
    /// The claim is over samples the run never reached (it stopped early), and what it did reach
    /// does not break it: neither held nor failed.
    #[serde(rename = "not evaluated")]
    NotEvaluated,
}

impl Verdict {
    /// A claim over every sample of the run: broken by any sample that breaks it, kept only if the
    /// run reached its end.
    pub fn every_sample(kept_so_far: bool, reached_end: bool) -> Verdict {
        match (kept_so_far, reached_end) {
            (false, _) => Verdict::Fails,
            (true, true) => Verdict::Holds,
            (true, false) => Verdict::NotEvaluated,
        }
    }

    /// A claim over the run's last quarter: judged only if the run reached its end with samples
    /// there (`judged`), otherwise not evaluated.
    pub fn over_tail(kept: bool, judged: bool) -> Verdict {
        match (judged, kept) {
            (false, _) => Verdict::NotEvaluated,
            (true, true) => Verdict::Holds,
            (true, false) => Verdict::Fails,
        }
    }

    pub fn name(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "FAILS",
            Verdict::NotEvaluated => "not evaluated",
        }
    }
}

mod judged;
pub use judged::{settled_from_s, Judged, Reach, Window, SETTLED_TOLERANCE};

/// The failures of `tacit run` for judged claims: one line per claim that does not hold, with its
/// verdict (`FAILS` or `not evaluated`) and what was measured.
pub fn verdict_failures(claims: &[Judged]) -> impl Iterator<Item = String> + '_ {
    claims.iter().filter(|c| !c.holds()).map(|c| match c.verdict {
        // Its measured value starts with "not evaluated: " and why.
        Verdict::NotEvaluated => format!("{} ({})", c.text, c.measured),
        _ => format!("{}: {} ({})", c.verdict.name(), c.text, c.measured),
    })
}

/// Judged claims as `summary.json` holds them: `claim`, `holds`, `verdict` and `measured`.
pub fn verdicts_json(claims: &[Judged]) -> Vec<serde_json::Value> {
    claims.iter().map(Judged::json).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_values_read_cleanly() {
        assert_eq!(sig(2720.4332439064015, 4), "2720");
        assert_eq!(sig(1.00289, 4), "1.003");
        assert_eq!(sig(0.009999999776482582, 3), "0.0100");
        assert_eq!(sig(-402.559, 3), "-403");
        assert_eq!(sig(15.2610, 3), "15.3");
        assert_eq!(sig(3.4e-7, 3), "3.40e-7");
        assert_eq!(sig(0.0, 3), "0");
        assert_eq!(fixed(-0.00001, 4), "0.0000");
        assert_eq!(fixed(-0.0001, 4), "-0.0001");
    }
}
