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
