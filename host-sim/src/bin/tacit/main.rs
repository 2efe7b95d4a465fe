//! `tacit`: run and list the simulated scenarios. The command line is in [`cli`], `tacit run` in
//! [`run`], the other commands in [`tools`]; the work itself is the `tacit_sim` library's.

/// `println!` through [`emit`]: returns from the enclosing function when stdout has gone.
macro_rules! out {
    ($($t:tt)*) => {
        $crate::emit(format_args!($($t)*))?
    };
}

mod cli;
mod run;
mod tools;

use anyhow::{anyhow, Result};
use clap::Parser;
use cli::{Cli, Cmd};
use std::path::PathBuf;
use std::process::ExitCode;

/// Stdout went away (`tacit list | head -2`): the command ends quietly, as Unix tools do.
#[derive(Debug)]
struct StdoutClosed;

impl std::fmt::Display for StdoutClosed {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("stdout was closed")
    }
}

impl std::error::Error for StdoutClosed {}

/// Writes one line to stdout; a closed pipe becomes [`StdoutClosed`] (which `main` ends on quietly)
/// instead of the panic of `println!`.
pub(crate) fn emit(args: std::fmt::Arguments<'_>) -> Result<()> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_fmt(args).and_then(|()| out.write_all(b"\n")) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Err(StdoutClosed.into()),
        Err(e) => Err(anyhow!(e).context("cannot write to stdout")),
    }
}

/// `println!` through [`emit`]: returns from the enclosing function when stdout has gone.
macro_rules! out {
    ($($t:tt)*) => {
        emit(format_args!($($t)*))?
    };
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.chain().any(|c| c.is::<StdoutClosed>()) => ExitCode::SUCCESS,
        Err(_) if tacit_sim::link::qemu::interrupted() => {
            eprintln!("\ninterrupted: QEMU processes stopped");
            ExitCode::from(tacit_sim::link::qemu::interrupt_exit_code())
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// A scenario argument that is not a file but names a shipped scenario ("a5-closed-loop-backward-pos",
/// or a checkout-relative path typed elsewhere) becomes that file, said on stderr.
fn shipped(p: &mut PathBuf) {
    if p.exists() {
        return;
    }
    if let Some(found) = tacit_sim::resolve_scenario(p) {
        eprintln!("note: {} is not a file here; using the shipped {}", p.display(), found.display());
        *p = found;
    }
}

/// Every scenario argument of `cmd` through [`shipped`].
fn resolve_args(mut cmd: Cmd) -> Cmd {
    match &mut cmd {
        Cmd::Run { scenario, .. }
        | Cmd::RateStudy { scenario, .. }
        | Cmd::Sweep { scenario, .. }
        | Cmd::FreeRun { scenario, .. } => shipped(scenario),
        Cmd::Robustness { scenarios, .. } | Cmd::Check { scenarios, .. } => scenarios.iter_mut().for_each(shipped),
        Cmd::Compare { first, second, .. } => {
            shipped(first);
            shipped(second);
        }
        Cmd::List { .. } | Cmd::Report { .. } | Cmd::Replay { .. } | Cmd::SweepMerge { .. } => {}
    }
    cmd
}

fn real_main() -> Result<()> {
    match resolve_args(Cli::parse().cmd) {
        Cmd::Run {
            scenario,
            link,
            out,
            trace_every,
            mcap,
            no_plots,
            animate,
            images,
            qemu,
            machine,
            channel,
            icount_shift,
        } => {
            let args = run::RunArgs {
                link: link.kind(),
                out,
                trace_every,
                mcap,
                no_plots,
                animate,
                images,
                qemu,
                machine: machine.machine(),
                channel: channel.channel(),
                icount_shift,
            };
            run::run(&scenario, args)
        }
        Cmd::List { dir } => tools::list(dir),
        Cmd::Robustness { scenarios, seed, out } => tools::robustness(scenarios, seed, out),
        Cmd::RateStudy { scenario, rates_hz } => tools::rate_study(&scenario, rates_hz),
        Cmd::Compare { first, second, out } => tools::compare(&first, &second, &out),
        Cmd::Report { out, quick, mujoco } => tools::report(&out, quick, mujoco.as_deref()),
        Cmd::Sweep { scenario, params, seed, shard, metric, out } => {
            tools::sweep(&scenario, params, seed, shard, metric, out)
        }
        Cmd::Replay { image, sent, replies } => {
            out!("{}", tacit_sim::link::replay::run(image, &sent, &replies)?);
            Ok(())
        }
        Cmd::FreeRun { scenario, seconds, rate_hz, images, qemu, logs, icount_shift, out } => {
            let opts = tacit_sim::link::qemu::QemuOptions {
                qemu,
                images: images.unwrap_or_else(tacit_sim::commands::free_run::default_images),
                log_dir: logs,
                icount_shift,
                ..Default::default()
            };
            tools::free_run(&scenario, seconds, rate_hz, &opts, out)
        }
        Cmd::SweepMerge { shards, metric, out } => tools::sweep_merge(&shards, metric, out),
        Cmd::Check { scenarios, link } => tools::check(&scenarios, link),
    }
}
