//! `tacit run`: one scenario file of any kind, its figures printed, its claims judged, its outputs listed.

use anyhow::Result;
use std::path::{Path, PathBuf};
use tacit_sim::exit::{BadInput, NotStarted};
use tacit_sim::output::run::default_trace_every;
use tacit_sim::{LinkKind, RunOptions};

fn announce(name: &str, steps: u64, rate_hz: f64, link: LinkKind) {
    eprintln!("running {name} ({steps} ticks at {rate_hz} Hz, link {})", link.name());
}

/// What `tacit run` was asked for, beyond the scenario file.
pub(crate) struct RunArgs {
    pub(crate) link: LinkKind,
    /// The scenario file's stem: the default output folder is `out/<stem>`.
    pub(crate) stem: String,
    pub(crate) out: Option<PathBuf>,
    /// `None`: [`default_trace_every`].
    pub(crate) trace_every: Option<u64>,
    pub(crate) trace_format: tacit_sim::output::trace::TraceFormat,
    pub(crate) mcap: bool,
    pub(crate) no_plots: bool,
    pub(crate) animate: bool,
    pub(crate) images: Option<PathBuf>,
    pub(crate) qemu: PathBuf,
    pub(crate) machine: tacit_sim::link::qemu::Machine,
    pub(crate) channel: tacit_sim::link::qemu::Channel,
    pub(crate) icount_shift: Option<u32>,
    pub(crate) serial: tacit_sim::link::serial::SerialOptions,
}

impl RunArgs {
    /// The run's options, announced on stderr: output in `out/<file stem>` unless given (so that an
    /// edited copy of a file never overwrites the original's outputs), and the firmware's
    /// semihosting logs next to the trace.
    fn options(
        self,
        name: &str,
        steps: u64,
        rate_hz: f64,
        progress: bool,
        provenance: tacit_sim::output::run::Provenance,
    ) -> RunOptions {
        let out = self.out.unwrap_or_else(|| PathBuf::from("out").join(&self.stem));
        announce(name, steps, rate_hz, self.link);
        let trace_every = self.trace_every.unwrap_or_else(|| {
            let every = default_trace_every(rate_hz);
            if every > 1 {
                eprintln!(
                    "trace: one row every {every} ticks ({:.0} per simulated second); --trace-every 1 writes every tick",
                    rate_hz / every as f64
                );
            }
            every
        });
        let mut qemu = tacit_sim::link::qemu::QemuOptions {
            qemu: self.qemu,
            machine: self.machine,
            channel: self.channel,
            icount_shift: self.icount_shift,
            log_dir: Some(out.clone()),
            serial: self.serial,
            ..Default::default()
        };
        qemu.images = self.images.unwrap_or_else(|| tacit_sim::link::qemu::image_dir_for(self.machine, self.channel));
        RunOptions {
            link: self.link,
            out: Some(out),
            trace_every,
            trace_format: self.trace_format,
            mcap: self.mcap,
            plots: !self.no_plots,
            animate: self.animate,
            progress,
            qemu,
            provenance: Some(provenance),
        }
    }
}

/// Refuses a `[faults]` table the link cannot carry out (byte damage on inproc), with the loader's
/// kind of message: `tacit check` and `tacit run` give the same one.
pub(crate) fn check_faults(
    faults: Option<&tacit_sim::link::faults::Faults>,
    path: &Path,
    link: LinkKind,
) -> Result<(), tacit_sim::ScenarioError> {
    match faults {
        Some(f) => f.check_link(&path.display().to_string(), link),
        None => Ok(()),
    }
}

/// Ends a run that failed (it stopped early, a claim did not hold or was not evaluated): each
/// reason on stdout, then a non-zero exit.
fn fail_if(name: &str, failures: &[String]) -> Result<()> {
    if failures.is_empty() {
        return Ok(());
    }
    for f in failures {
        out!("  FAILED: {f}");
    }
    Err(tacit_sim::exit::ClaimsFailed(format!(
        "{name}: the run failed ({} reason{}; summary.json says \"status\": \"failed\")",
        failures.len(),
        if failures.len() == 1 { "" } else { "s" }
    ))
    .into())
}

/// `tacit run`: loads the file (read once, its kind checked first) and runs it on the asked link,
/// whatever its family: the run's figures, each claim's verdict, the files it wrote.
/// `sets` are applied to the file's TOML before it loads; the output folder records them (and with
/// any, the effective scenario as scenario.toml).
pub(crate) fn run(scenario: &Path, args: RunArgs, sets: &[tacit_sim::overrides::Override]) -> Result<()> {
    let (src, sc) = tacit_sim::dispatch::load_with(scenario, sets)?;
    let facts = sc.facts();
    check_faults(facts.faults, scenario, args.link)?;
    if args.animate && !sc.kind().animated() {
        eprintln!(
            "warning: --animate draws Scenario A and B2/B3 runs; a {} run writes no animation",
            sc.kind().describe()
        );
    }
    preflight(&args)?;
    for o in sets {
        eprintln!("set {o}");
    }
    let provenance = tacit_sim::output::run::Provenance { text: src.text, overrides: sets.to_vec() };
    let opts = args.options(facts.name, facts.steps, facts.sim.control_rate_hz, true, provenance);
    let r = sc.run(&opts)?;
    for line in &r.lines {
        out!("{line}");
    }
    for c in &r.claims {
        out!("  [{}] {}: {}", c.verdict.name(), c.text, c.measured);
    }
    for p in &r.files {
        out!("  wrote {}", p.display());
    }
    fail_if(facts.name, &r.failures)
}

/// With `--link serial`, at least one port, each of them there (bad input, exit 2, naming it); without
/// it, no port at all.
fn preflight_serial(args: &RunArgs) -> Result<()> {
    let ports: Vec<&Path> = args.serial.ports().collect();
    if args.link != LinkKind::Serial {
        return match ports.first() {
            Some(p) => Err(BadInput(format!(
                "a serial port ({}) was given, but the link is {}: add --link serial",
                p.display(),
                args.link.name()
            ))
            .into()),
            None => Ok(()),
        };
    }
    if ports.is_empty() {
        return Err(BadInput(
            "--link serial needs a board's port: --port PATH (the follower's board), or --leader-port / \
             --follower-port"
                .into(),
        )
        .into());
    }
    for (i, p) in ports.iter().enumerate() {
        if ports[..i].contains(p) {
            return Err(
                BadInput(format!("serial port {} is given to two robots: each needs its own", p.display())).into()
            );
        }
        if !p.exists() {
            return Err(BadInput(format!(
                "serial port {} not found (is the board plugged in? `ls /dev/ttyACM*`)",
                p.display()
            ))
            .into());
        }
    }
    Ok(())
}

/// With `--link qemu`, what must be there before a run starts (and before its output folder is
/// touched): the images' folder (bad input when missing, exit 2) and the emulator (exit 3).
fn preflight(args: &RunArgs) -> Result<()> {
    preflight_serial(args)?;
    if args.link != LinkKind::Qemu {
        return Ok(());
    }
    let images =
        args.images.clone().unwrap_or_else(|| tacit_sim::link::qemu::image_dir_for(args.machine, args.channel));
    if !images.is_dir() {
        return Err(BadInput(format!(
            "the firmware image folder {} is not found; build the images with `cargo xtask firmware` (or point \
             --images / TACIT_FIRMWARE_DIR at them)",
            images.display()
        ))
        .into());
    }
    if !on_path(&args.qemu) {
        return Err(NotStarted(anyhow::anyhow!(
            "`{}` not found; install QEMU for Arm (Debian: `apt-get install qemu-system-arm`, or `cargo xtask setup`)",
            args.qemu.display()
        ))
        .into());
    }
    Ok(())
}

/// Whether `program` names a file: a path as given, or a name found on `$PATH`.
fn on_path(program: &Path) -> bool {
    if program.components().count() > 1 {
        return program.is_file();
    }
    std::env::var_os("PATH").is_some_and(|paths| std::env::split_paths(&paths).any(|d| d.join(program).is_file()))
}
