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
mod studies;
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

/// SIGINT, SIGTERM and SIGHUP, on a thread of their own: every QEMU is stopped, every claimed
/// output folder loses its partial files and lock and says `FAILED` ([`tacit_sim::output::outdir::interrupt_all`]),
/// and the process exits with 128 + the signal's number (130, 143, 129). A signal that was ignored
/// when tacit started (nohup) stays ignored.
fn handle_signals() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let ignored = |sig: i32| {
        // SAFETY: a zeroed sigaction is a valid place for sigaction(2) to write the current one.
        unsafe {
            let mut old: libc::sigaction = std::mem::zeroed();
            libc::sigaction(sig, std::ptr::null(), &mut old) == 0 && old.sa_sigaction == libc::SIG_IGN
        }
    };
    let caught: Vec<i32> = [SIGINT, SIGTERM, SIGHUP].into_iter().filter(|s| !ignored(*s)).collect();
    let Ok(mut signals) = signal_hook::iterator::Signals::new(&caught) else {
        return; // QEMU's own handler (link::qemu) stays in charge.
    };
    tacit_sim::link::qemu::handle_signals_elsewhere();
    let _ = std::thread::Builder::new().name("signals".into()).spawn(move || {
        if let Some(sig) = signals.forever().next() {
            tacit_sim::link::qemu::stop_all(sig);
            let name = match sig {
                SIGINT => "SIGINT",
                SIGTERM => "SIGTERM",
                _ => "SIGHUP",
            };
            tacit_sim::output::outdir::interrupt_all(&format!("interrupted by {name}"));
            // Not eprintln!, which panics when stderr has gone (a reader that stopped reading).
            use std::io::Write;
            let _ = writeln!(
                std::io::stderr(),
                "\ninterrupted by {name}: QEMU processes stopped, the run's output folder marked FAILED"
            );
            std::process::exit(128 + sig);
        }
    });
}

fn main() -> ExitCode {
    handle_signals();
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) if e.chain().any(|c| c.is::<StdoutClosed>()) => ExitCode::SUCCESS,
        Err(_) if tacit_sim::link::qemu::interrupted() => {
            // The signal thread stopped QEMU, so the run failed here: that thread is marking the
            // output folder FAILED and exits the process itself. Racing it to exit could cut its
            // cleanup short (and two threads in exit(3) at once is undefined): wait for it, and
            // exit here only if it never does.
            std::thread::sleep(std::time::Duration::from_secs(5));
            eprintln!("\ninterrupted: QEMU processes stopped");
            ExitCode::from(tacit_sim::link::qemu::interrupt_exit_code())
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(tacit_sim::commands::exit_code(&e))
        }
    }
}

/// A scenario argument that is not a file but names a shipped scenario ("a5-closed-loop-backward-pos",
/// or a checkout-relative path typed elsewhere) becomes that file, said on stderr; one that is
/// neither is refused with the nearest names.
fn shipped(p: &mut PathBuf) -> Result<()> {
    if p.exists() {
        return Ok(());
    }
    let found = tacit_sim::resolve_scenario(p)?;
    eprintln!("note: {} is not a file here; using the shipped {}", p.display(), found.display());
    *p = found;
    Ok(())
}

/// Every scenario argument of `cmd` through [`shipped`].
fn resolve_args(mut cmd: Cmd) -> Result<Cmd> {
    match &mut cmd {
        Cmd::Run { scenario, .. }
        | Cmd::RateStudy { scenario, .. }
        | Cmd::Sweep { scenario, .. }
        | Cmd::FreeRun { scenario, .. } => shipped(scenario)?,
        Cmd::Robustness { scenarios, .. } | Cmd::Check { scenarios, .. } => {
            scenarios.iter_mut().try_for_each(shipped)?
        }
        Cmd::Compare { first, second, .. } => {
            shipped(first)?;
            shipped(second)?;
        }
        Cmd::List { .. } | Cmd::Report { .. } | Cmd::Replay { .. } | Cmd::SweepMerge { .. } => {}
    }
    Ok(cmd)
}

/// A scenario file's stem, which names its default output folder in every command.
pub(crate) fn stem(p: &std::path::Path) -> String {
    p.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scenario".into())
}

fn real_main() -> Result<()> {
    match resolve_args(Cli::parse().cmd)? {
        Cmd::Run {
            scenario,
            link,
            out,
            trace_every,
            trace_format,
            mcap,
            no_plots,
            animate,
            images,
            qemu,
            machine,
            channel,
            icount_shift,
            serial,
            sets,
        } => {
            let args = run::RunArgs {
                link: link.kind(),
                stem: stem(&scenario),
                out,
                trace_every,
                trace_format: trace_format.format(),
                mcap,
                no_plots,
                animate,
                images,
                qemu,
                machine: machine.machine(),
                channel: channel.channel(),
                icount_shift,
                serial: serial.options(),
            };
            run::run(&scenario, args, &sets.set)
        }
        Cmd::List { dir } => tools::list(dir),
        Cmd::Robustness { scenarios, seed, out, sets } => studies::robustness(scenarios, seed, out, &sets.set),
        Cmd::RateStudy { scenario, rates_hz, sets } => studies::rate_study(&scenario, rates_hz, &sets.set),
        Cmd::Compare { first, second, out, sets } => tools::compare(&first, &second, &out, &sets.set),
        Cmd::Report { out, quick, mujoco } => studies::report(&out, quick, mujoco.as_deref()),
        Cmd::Sweep { scenario, params, seed, shard, metric, out, sets } => {
            studies::sweep(&scenario, params, seed, shard, metric, out, &sets.set)
        }
        Cmd::Replay { image, sent, replies } => {
            out!("{}", tacit_sim::link::replay::run(image, &sent, &replies)?);
            Ok(())
        }
        Cmd::FreeRun { scenario, seconds, rate_hz, images, qemu, logs, icount_shift, out, serial, sets } => {
            let opts = tacit_sim::link::qemu::QemuOptions {
                qemu,
                images: images.unwrap_or_else(tacit_sim::commands::free_run::default_images),
                log_dir: logs,
                icount_shift,
                serial: serial.options(),
                ..Default::default()
            };
            studies::free_run(&scenario, seconds, rate_hz, &opts, out, &sets.set)
        }
        Cmd::SweepMerge { shards, metric, out } => studies::sweep_merge(&shards, metric, out),
        Cmd::Check { scenarios, link, sets } => tools::check(&scenarios, link, &sets.set),
    }
}
