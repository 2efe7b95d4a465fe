//! What the CLI's commands run beyond one scenario (which [`crate::dispatch`] runs): the studies over
//! many runs, [`sweep`] (a parameter grid) and [`robustness`] (fault intensity against the claims),
//! and [`free_run`] (the timer-driven images); and the exit code of every command's error.

pub mod free_run;
pub mod robustness;
pub mod sweep;

use crate::exit::{BadInput, ClaimsFailed, NotStarted, BAD_INPUT, CLAIM_FAILED, RUN_FAILED};

/// The exit code for `e` (the table in [`crate::exit`]): a failed claim 1; bad input 2 (the file,
/// a key, a value, and a configuration a robot image refused, which names the key and the rule); a
/// link, emulator or I/O failure 3, and anything else.
pub fn exit_code(e: &anyhow::Error) -> u8 {
    for c in e.chain() {
        if c.is::<ClaimsFailed>() {
            return CLAIM_FAILED;
        }
        if c.is::<BadInput>() || c.is::<crate::ScenarioError>() {
            return BAD_INPUT;
        }
        if let Some(n) = c.downcast_ref::<NotStarted>() {
            return exit_code(&n.0);
        }
        if let Some(l) = c.downcast_ref::<crate::link::LinkError>() {
            return if matches!(l, crate::link::LinkError::ConfigRejected { .. }) { BAD_INPUT } else { RUN_FAILED };
        }
    }
    RUN_FAILED
}

#[cfg(test)]
mod tests {
    use super::exit_code as code;
    use crate::exit::*;

    #[test]
    fn each_class_has_its_code() {
        assert_eq!(code(&ClaimsFailed("x".into()).into()), CLAIM_FAILED);
        assert_eq!(code(&anyhow::Error::from(BadInput("x".into())).context("while loading")), BAD_INPUT);
        let refused = crate::input::ScenarioError::Parse { path: "a.toml".into(), message: "m".into() };
        assert_eq!(code(&refused.into()), BAD_INPUT);
        let link = std::io::Error::other("leader: link closed before the reply");
        assert_eq!(code(&NotStarted(link.into()).into()), RUN_FAILED);
        assert_eq!(code(&NotStarted(BadInput("no images".into()).into()).into()), BAD_INPUT);
        assert_eq!(code(&std::io::Error::other("disk full").into()), RUN_FAILED);
        assert_eq!(code(&anyhow::anyhow!("anything else")), RUN_FAILED);
        let refused =
            crate::link::LinkError::ConfigRejected { robot: "follower", detail: "`k_f_mps` must be > 0".into() };
        assert_eq!(code(&anyhow::Error::from(refused).context("configuring")), BAD_INPUT);
        let closed = crate::link::LinkError::Closed { robot: "leader" };
        assert_eq!(code(&closed.into()), RUN_FAILED);
    }
}
