//! The sweep as a real Slurm array job: a one-node Slurm started on this machine
//! (`tools/cluster/slurm-local.sh`), `tests/cluster/test_slurm.sh` run on it, the daemons stopped
//! whatever the test did.

use std::env;
use std::process::{Command, Stdio};

use crate::{is_root, root, run, Result};

/// Needs root (the script installs slurm-wlm and munge if missing and starts munged, slurmctld and
/// slurmd): elsewhere it is skipped with a message, unless `CI` is set, where that is a failure.
/// Expects `target/release/tacit` built.
pub(crate) fn array_job() -> Result {
    if !is_root() {
        let why = "the one-node Slurm (tools/cluster/slurm-local.sh) needs root";
        if env::var_os("CI").is_some() {
            return Err(format!("Slurm array job: {why}"));
        }
        eprintln!("\n==> Slurm array job: skipped ({why})");
        return Ok(());
    }
    let local = |what: &str| {
        let mut c = Command::new("bash");
        c.current_dir(root()).args(["tools/cluster/slurm-local.sh", what]).stdin(Stdio::null());
        c
    };
    let tested = run("tools/cluster/slurm-local.sh start", local("start")).and_then(|()| {
        let mut test = Command::new("bash");
        test.current_dir(root())
            .arg("tests/cluster/test_slurm.sh")
            .env("TACIT", root().join("target/release/tacit"))
            .stdin(Stdio::null());
        run("tests/cluster/test_slurm.sh (a 3-task Slurm array of tacit sweep, merged)", test)
    });
    // Stopped even when start or the test failed; the first failure is the one reported.
    let stopped = run("tools/cluster/slurm-local.sh stop", local("stop"));
    tested.and(stopped)
}
