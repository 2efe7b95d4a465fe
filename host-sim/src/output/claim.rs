//! One claim judged on one run, the unit of every verdict `tacit run`, `tacit sweep` and `tacit
//! report` print: its text, whether it holds, and what was measured.

/// One claim, judged on one run.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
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

    pub fn name(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Fails => "FAILS",
            Verdict::NotEvaluated => "not evaluated",
        }
    }
}

/// The failures of `tacit run` for judged claims: one line per claim that does not hold, with its
/// verdict (`FAILS` or `not evaluated`).
pub fn verdict_failures(claims: &[(String, Verdict)]) -> impl Iterator<Item = String> + '_ {
    claims.iter().filter(|(_, v)| *v != Verdict::Holds).map(|(c, v)| format!("{}: {c}", v.name()))
}

/// Judged claims as `summary.json` holds them: `claim`, `holds` and `verdict`.
pub fn verdicts_json(claims: &[(String, Verdict)]) -> Vec<serde_json::Value> {
    claims.iter().map(|(c, v)| serde_json::json!({"claim": c, "holds": *v == Verdict::Holds, "verdict": v})).collect()
}
