//! `tacit`: run and list the simulated scenarios.

use anyhow::{anyhow, bail, Result};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use tacit_sim::{default_scenario_dir, run_scenario, scenario_files, LinkKind, RunOptions, Scenario};

use tacit_sim::link::replay;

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
fn emit(args: std::fmt::Arguments<'_>) -> Result<()> {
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

#[derive(Parser)]
#[command(name = "tacit", version, about = "Two robots carry one object and never exchange a message: simulate it")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Clone, Copy, ValueEnum)]
enum Link {
    /// Direct calls into the controllers.
    Inproc,
    /// Every frame encoded and decoded, both ways, through the firmware's endpoint code.
    Bytes,
    /// The firmware images in QEMU (mps2-an386), one per robot, over an emulated UART.
    Qemu,
}

#[derive(Subcommand)]
enum Cmd {
    /// Run a scenario and write trace.csv, summary.json and plots.
    Run {
        /// The scenario file (see `tacit list`).
        scenario: PathBuf,
        /// How frames reach the controllers.
        #[arg(long, value_enum, default_value = "inproc")]
        link: Link,
        /// Output directory [default: out/<scenario name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write every N-th control tick to trace.csv.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u64).range(1..))]
        trace_every: u64,
        /// Skip the PNG plots.
        #[arg(long)]
        no_plots: bool,
        /// With --link qemu: directory holding the `leader` and `follower` images
        /// [default: firmware/target/thumbv7em-none-eabihf/release, or $TACIT_FIRMWARE_DIR].
        #[arg(long)]
        images: Option<PathBuf>,
        /// With --link qemu: the emulator to run.
        #[arg(long, default_value = "qemu-system-arm")]
        qemu: PathBuf,
        /// With --link qemu: run QEMU with `-icount shift=N` (deterministic instruction timing).
        #[arg(long)]
        icount_shift: Option<u32>,
    },
    /// List the shipped scenarios, one line each.
    List {
        /// Directory to search [default: the checkout's scenarios/].
        #[arg(long)]
        dir: Option<PathBuf>,
    },
    /// Sweep fault intensity (noise σ, latency, drop probability, corruption) on a Scenario A or B1
    /// file and report the largest at which each claim still holds (parallel, fixed seed).
    Robustness {
        /// One or more Scenario A or B1 files; each gets its own table.
        #[arg(required = true)]
        scenarios: Vec<PathBuf>,
        /// Seed of every fault draw.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Output directory [default: out/robustness]; each scenario writes into <dir>/<name>/.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run a scenario at several control rates and report where the follower's funnel holds.
    RateStudy {
        scenario: PathBuf,
        /// Control rates to try (Hz), comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1000.0, 2000.0, 5000.0, 10000.0, 20000.0, 50000.0])]
        rates_hz: Vec<f64>,
    },
    /// Superimpose the estimation errors of two one-coordinate manipulator scenarios in one PNG
    /// (e.g. B1 against its baseline, as the thesis's Figure 3.5).
    Compare {
        first: PathBuf,
        second: PathBuf,
        #[arg(long, default_value = "comparison.png")]
        out: PathBuf,
    },
    /// Validate scenario files without running them: everything `tacit run` refuses before a run
    /// on the same link.
    Check {
        scenarios: Vec<PathBuf>,
        /// The link the files are meant for (byte damage in `[faults]` needs bytes or qemu).
        #[arg(long, value_enum, default_value = "inproc")]
        link: Link,
    },
    /// Run the shipped scenarios and the studies, regenerate the thesis's figures, judge every claim,
    /// and write one self-contained HTML page (index.html) with the PNG/SVG figures beside it.
    Report {
        /// Output directory.
        #[arg(long, default_value = "out/report")]
        out: PathBuf,
        /// Reduced study grids (what CI runs): the same figures and claims, coarser studies.
        #[arg(long)]
        quick: bool,
    },
    /// A parameter study of one scenario file: the cartesian product of the grids, run in parallel.
    ///
    /// KEY is a dotted key of the scenario's TOML, e.g. follower.k_f_mps or leader.eigenvalues_per_s.0.
    /// Writes sweep.csv, sweep.json (the study) and sweep.png; with --shard, sweep-i-of-N.* to merge later.
    Sweep {
        scenario: PathBuf,
        /// KEY=a..b:n (n values from a to b), KEY=a..b:n:log (geometric), or KEY=v1,v2,… (repeatable).
        #[arg(long = "param", required = true, value_parser = parse_param)]
        params: Vec<tacit_sim::commands::sweep::Param>,
        /// Seed of every fault draw ([faults] seed), fixed so that a study is reproducible.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Run only shard i of N (1 ≤ i ≤ N): the points whose index is i − 1 modulo N.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<tacit_sim::commands::sweep::Shard>,
        /// The metric to plot against the first parameter [default: the scenario kind's first].
        #[arg(long)]
        metric: Option<String>,
        /// Output directory [default: out/sweep/<scenario file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Feed a recorded host byte stream to one image's in-process endpoint and write its replies.
    Replay {
        /// Whose endpoint: the firmware image's name.
        #[arg(long, value_enum)]
        image: replay::Image,
        /// The bytes a host sent.
        sent: PathBuf,
        /// Where the endpoint's replies go.
        replies: PathBuf,
    },
    /// Join the shards of one `tacit sweep` (their CSV files) into sweep.csv and sweep.png.
    SweepMerge {
        /// The shard CSV files (each with its .json sidecar beside it).
        #[arg(required = true)]
        shards: Vec<PathBuf>,
        #[arg(long)]
        metric: Option<String>,
        /// Output directory [default: the first shard's directory].
        #[arg(long)]
        out: Option<PathBuf>,
    },
}

fn parse_param(s: &str) -> Result<tacit_sim::commands::sweep::Param, String> {
    s.parse()
}

fn parse_shard(s: &str) -> Result<tacit_sim::commands::sweep::Shard, String> {
    s.parse()
}

/// Writes the merged or unsharded study's CSV and plot, and prints where.
fn finish_sweep(
    dir: &Path,
    spec: &tacit_sim::commands::sweep::Spec,
    rows: &[tacit_sim::commands::sweep::Row],
    metric: Option<String>,
) -> Result<()> {
    use tacit_sim::commands::sweep;
    let kind = sweep::Kind::of_text(&spec.text);
    let metric = metric.unwrap_or_else(|| kind.metrics()[0].to_string());
    let mut files = sweep::write(dir, spec, sweep::Shard::ALL, rows)?;
    let fig = sweep::figure(spec, rows, &metric)?;
    files.extend(tacit_sim::output::figure::render(&fig, dir)?);
    let failed = rows.iter().filter(|r| r.outcome.is_err()).count();
    let held = rows.iter().filter(|r| r.outcome.as_ref().is_ok_and(|o| o.claims_hold)).count();
    out!(
        "{} points: claims hold at {held}, fail at {}, {failed} could not run",
        rows.len(),
        rows.len() - held - failed
    );
    for f in files {
        out!("wrote {}", f.display());
    }
    Ok(())
}

fn study_bar(len: u64, msg: &str) -> indicatif::ProgressBar {
    let bar = tacit_sim::progress_bar(len, msg, true);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{msg} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    bar
}

impl Link {
    fn kind(self) -> LinkKind {
        match self {
            Link::Inproc => LinkKind::InProc,
            Link::Bytes => LinkKind::Bytes,
            Link::Qemu => LinkKind::Qemu,
        }
    }
}

fn announce(name: &str, steps: u64, rate_hz: f64, link: LinkKind) {
    eprintln!("running {name} ({steps} ticks at {rate_hz} Hz, link {})", link.name());
}

/// What `tacit run` was asked for, beyond the scenario file.
struct RunArgs {
    link: LinkKind,
    out: Option<PathBuf>,
    trace_every: u64,
    no_plots: bool,
    images: Option<PathBuf>,
    qemu: PathBuf,
    icount_shift: Option<u32>,
}

impl RunArgs {
    /// The run's options, announced on stderr: output in `out/<name>` unless given, and the
    /// firmware's semihosting logs next to the trace.
    fn options(self, name: &str, steps: u64, rate_hz: f64, progress: bool) -> RunOptions {
        let out = self.out.unwrap_or_else(|| PathBuf::from("out").join(name));
        announce(name, steps, rate_hz, self.link);
        let mut qemu = tacit_sim::link::qemu::QemuOptions {
            qemu: self.qemu,
            icount_shift: self.icount_shift,
            log_dir: Some(out.clone()),
            ..Default::default()
        };
        if let Some(d) = self.images {
            qemu.images = d;
        }
        RunOptions {
            link: self.link,
            out: Some(out),
            trace_every: self.trace_every,
            plots: !self.no_plots,
            progress,
            qemu,
        }
    }
}

/// The files a run wrote, one line each.
fn print_files(files: &[PathBuf]) -> Result<()> {
    for p in files {
        out!("  wrote {}", p.display());
    }
    Ok(())
}

/// Refuses a `[faults]` table the link cannot carry out (byte damage on inproc), with the loader's
/// kind of message: `tacit check` and `tacit run` give the same one.
fn check_faults(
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
/// Each claim judged on a Scenario A or B1 run, `[holds]` or `[FAILS]`, with what was measured.
fn print_claims(claims: &[tacit_sim::output::claim::Claim]) -> Result<()> {
    for c in claims {
        out!("  [{}] {}: {}", if c.holds { "holds" } else { "FAILS" }, c.text, c.measured);
    }
    Ok(())
}

fn fail_if(name: &str, failures: &[String]) -> Result<()> {
    if failures.is_empty() {
        return Ok(());
    }
    for f in failures {
        out!("  FAILED: {f}");
    }
    bail!(
        "{name}: the run failed ({} reason{}; summary.json says \"status\": \"failed\")",
        failures.len(),
        if failures.len() == 1 { "" } else { "s" }
    );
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

/// What `list` and `check` show of any scenario file.
struct Loaded {
    name: String,
    description: String,
    sim: tacit_sim::input::SimSection,
    steps: u64,
    faults: Option<tacit_sim::link::faults::Faults>,
}

/// Loads a scenario file of any kind.
fn load_any(p: &Path) -> Result<Loaded, tacit_sim::ScenarioError> {
    use tacit_sim::arms::{PlanarScenario, SpatialScenario, PLANAR_KIND, SPATIAL_KIND};
    Ok(match tacit_sim::arms::file_kind(p).as_deref() {
        Some(PLANAR_KIND) => {
            let s = PlanarScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(SPATIAL_KIND) => {
            let s = SpatialScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(tacit_sim::manip_1d::pair::KIND) => {
            let s = tacit_sim::manip_1d::pair::ManipScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        Some(tacit_sim::manip_1d::team::KIND) => {
            let s = tacit_sim::manip_1d::team::TeamScenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
        _ => {
            let s = Scenario::load(p)?;
            Loaded { steps: s.steps(), name: s.name, description: s.description, sim: s.sim, faults: s.faults }
        }
    })
}

/// `tacit run` of an N-robot one-coordinate scenario: the team's figures, then each follower's.
fn run_team(sc: &tacit_sim::manip_1d::team::TeamScenario, args: RunArgs) -> Result<()> {
    let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, false);
    let r = tacit_sim::run_team_scenario(sc, &opts)?;
    let m = &r.metrics;
    let reached = m.tail_samples > 0;
    out!("{}: {} robots, {} ticks in {:.2} s", sc.name, m.robots, m.steps, r.wall_s);
    if let Some(t) = m.diverged_at_s {
        out!("  DIVERGED at t = {t:.3} s");
    }
    if m.fault_ticks > 0 {
        out!("  fault ticks: {} (first at {:.3} s)", m.fault_ticks, m.first_fault_s.unwrap_or(f64::NAN));
    }
    let bound = m.track_bound_m.map_or("-".to_string(), |b| format!("{b:.4} m"));
    let tail = |text: String| if reached { text } else { "not evaluated (never reached)".to_string() };
    out!(
        "  κ = {:.4}, w_l = {:.4}; last quarter: {} (bound (1 − w_l)ρ_∞ = {bound})",
        m.kappa,
        m.leader_weight,
        tail(format!("max |p_o − p_dl| = {:.4} m", m.tail_max_abs_e_track_m))
    );
    out!(
        "  leader: load-share residual {}; max follower disagreement |p_df,j − p_df,1| = {:.2e} m",
        tail(format!("{:.4} N", m.leader_tail_max_abs_load_residual_n)),
        m.max_follower_disagreement_m
    );
    for (k, f) in m.followers.iter().enumerate() {
        out!(
            "  follower {}: funnel violations {} ({} after the first sample, max |ξ| = {:.3}); last quarter: {}",
            k + 1,
            f.funnel_violations,
            f.funnel_violations_after_first,
            f.max_abs_xi,
            tail(format!(
                "max |e_est| = {:.4} m, max |p_o − p_df| = {:.4} m, load-share residual {:.4} N",
                f.tail_max_abs_e_est_m, f.tail_max_abs_e_track_m, f.tail_max_abs_load_residual_n
            ))
        );
    }
    let ms = &m.mass;
    if sc.leader.mass_adaptation.is_some() {
        out!(
            "  object mass: M̂_o {:.4} -> {:.4} kg (true {:.4} kg); last quarter {}; within 1% from {}; projection active on {} ticks",
            ms.initial_kg,
            ms.final_kg,
            ms.true_kg,
            tail(format!("max |M̂_o − M_o| = {:.4} kg", ms.tail_max_abs_error_kg)),
            ms.within_1pct_from_s.map_or("never".to_string(), |t| format!("t = {t:.2} s")),
            ms.projection_ticks
        );
    } else {
        out!("  object mass: M̂_o = {:.4} kg fixed (true {:.4} kg)", ms.initial_kg, ms.true_kg);
    }
    for (claim, verdict) in &r.claims {
        out!("  [{}] {claim}", verdict.name());
    }
    print_files(&r.files)?;
    fail_if(&sc.name, &r.failures)
}

/// `tacit run` of a B2/B3 scenario.
fn run_arm<const R: usize, const N: usize>(sc: &tacit_sim::arms::ArmScenario<R, N>, args: RunArgs) -> Result<()> {
    let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, true);
    let r = tacit_sim::run_arm_scenario(sc, &opts)?;
    let m = &r.metrics;
    out!("{}: {} ticks in {:.2} s", sc.name, m.steps, r.wall_s);
    if let Some(t) = m.diverged_at_s {
        out!("  DIVERGED at t = {t:.3} s");
    }
    out!(
        "  estimator funnel violations: {} (max |ξ| = {:.3}); max |e_track| = {:.4?}",
        m.funnel_violations,
        m.max_abs_xi,
        m.max_abs_e_track
    );
    if m.tail_samples > 0 {
        out!(
            "  last quarter: max |e_est| = {:.4?}, max |e_track| = {:.4?}",
            m.tail_max_abs_e_est,
            m.tail_max_abs_e_track
        );
    } else {
        out!("  last quarter: not evaluated (never reached)");
    }
    out!(
        "  max grasp force {:.2} N, moment {:.2} N·m; grasp constraint error ≤ {:.2e}",
        m.max_grasp_force_n,
        m.max_grasp_moment_nm,
        m.max_grasp_constraint_error
    );
    if let Some(c) = m.min_obstacle_clearance_m {
        out!("  least obstacle clearance {c:.3} m");
    }
    for (claim, verdict) in &r.claims {
        out!("  [{}] {claim}", verdict.name());
    }
    print_files(&r.files)?;
    fail_if(&sc.name, &r.failures)
}

fn real_main() -> Result<()> {
    match Cli::parse().cmd {
        Cmd::Run { scenario, link, out, trace_every, no_plots, images, qemu, icount_shift } => {
            let args = RunArgs { link: link.kind(), out, trace_every, no_plots, images, qemu, icount_shift };
            let kind = args.link;
            match tacit_sim::arms::file_kind(&scenario).as_deref() {
                Some(tacit_sim::arms::PLANAR_KIND) => {
                    let sc = tacit_sim::arms::PlanarScenario::load(&scenario)?;
                    check_faults(sc.faults.as_ref(), &scenario, kind)?;
                    return run_arm(&sc, args);
                }
                Some(tacit_sim::arms::SPATIAL_KIND) => {
                    let sc = tacit_sim::arms::SpatialScenario::load(&scenario)?;
                    check_faults(sc.faults.as_ref(), &scenario, kind)?;
                    return run_arm(&sc, args);
                }
                Some(tacit_sim::manip_1d::team::KIND) => {
                    return run_team(&tacit_sim::manip_1d::team::TeamScenario::load(&scenario)?, args)
                }
                _ => {}
            }
            if tacit_sim::manip_1d::pair::is_manip_file(&scenario) {
                let sc = tacit_sim::manip_1d::pair::ManipScenario::load(&scenario)?;
                check_faults(sc.faults.as_ref(), &scenario, kind)?;
                let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, false);
                let r = tacit_sim::run_manip_scenario(&sc, &opts)?;
                let m = &r.metrics;
                out!("{}: {} ticks in {:.2} s", sc.name, m.steps, r.wall_s);
                if let Some(t) = m.diverged_at_s {
                    out!("  DIVERGED at t = {t:.3} s");
                }
                let tail = if m.tail_samples > 0 {
                    format!(
                        "max |e_est| = {:.4} m, max |e_track| = {:.4} m",
                        m.tail_max_abs_e_est_m, m.tail_max_abs_e_track_m
                    )
                } else {
                    "not evaluated (never reached)".to_string()
                };
                out!(
                    "  estimator funnel violations: {} (max |ξ| = {:.3}); last quarter: {tail}",
                    m.funnel_violations,
                    m.max_abs_xi
                );
                print_claims(&r.claims)?;
                print_files(&r.files)?;
                return fail_if(&sc.name, &r.failures);
            }
            let sc = Scenario::load(&scenario)?;
            check_faults(sc.faults.as_ref(), &scenario, kind)?;
            let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, true);
            let r = run_scenario(&sc, &opts)?;
            let s = &r.summary;
            let m = &s.metrics;
            out!("{}: {} ticks in {:.2} s ({:.0} ticks/s)", s.scenario, s.steps, s.wall_s, s.steps_per_s);
            out!(
                "  funnel violations: {} ({} after the first sample), min margin {:.3}",
                s.funnel_violations,
                s.funnel_violations_after_first,
                m.min_funnel_margin
            );
            out!("  max |φ_l| = {:.3} rad, max |φ_f| = {:.3} rad", s.max_abs_phi_l, m.max_abs_phi_f_rad);
            let f = &m.final_state;
            out!(
                "  final: leader at ({:.3}, {:.3}) m, θ = {:.4} rad, φ_l = {:.4} rad, L − L_d = {:.4} m",
                f.x_l_m,
                f.y_l_m,
                f.theta_rad,
                f.phi_l_rad,
                f.length_error_m
            );
            if let Some(t) = &m.tracking {
                out!(
                    "  tracking: position error {:.4} m at t = 0, max {:.4} m; last half: max {:.4} m, rms {:.4} m, \
                     max |heading error| {:.4} rad; final {:.4} m",
                    t.initial_position_error_m,
                    t.max_position_error_m,
                    t.tail_max_position_error_m,
                    t.tail_rms_position_error_m,
                    t.tail_max_abs_heading_error_rad,
                    t.final_position_error_m
                );
            }
            if m.contact_failure_ticks > 0 {
                out!("  CONTACT FAILURE: compressed past its maximum on {} ticks", m.contact_failure_ticks);
            }
            print_claims(&s.claims)?;
            print_files(&r.files)?;
            fail_if(&s.scenario, &s.failures)
        }
        Cmd::List { dir } => {
            let dir = dir.unwrap_or_else(default_scenario_dir);
            let files = scenario_files(&dir);
            if files.is_empty() {
                bail!("no scenario files under {}", dir.display());
            }
            let cwd = std::env::current_dir().unwrap_or_default();
            for f in files {
                let shown = f.canonicalize().unwrap_or(f.clone());
                let shown = shown.strip_prefix(&cwd).map(|p| p.to_path_buf()).unwrap_or(shown);
                let loaded = load_any(&f).map(|s| (s.sim, s.description));
                match loaded {
                    Ok((sim, description)) => out!(
                        "{:<56} {:>7} Hz {:>5} s  {}",
                        shown.display(),
                        sim.control_rate_hz,
                        sim.duration_s,
                        description
                    ),
                    Err(e) => out!("{:<56} INVALID: {e}", shown.display()),
                }
            }
            Ok(())
        }
        Cmd::Robustness { scenarios, seed, out } => {
            let out = out.unwrap_or_else(|| PathBuf::from("out/robustness"));
            for scenario in scenarios {
                let subject = tacit_sim::commands::robustness::Subject::load(&scenario)?;
                let total: u64 = tacit_sim::commands::robustness::Axis::ALL.iter().map(|a| a.grid().len() as u64).sum();
                let bar = tacit_sim::progress_bar(total, &format!("{} robustness", subject.name()), true);
                bar.set_style(
                    indicatif::ProgressStyle::with_template(
                        "{msg} [{bar:40}] {pos}/{len} runs, {elapsed} elapsed, eta {eta}",
                    )
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar())
                    .progress_chars("=> "),
                );
                let points = tacit_sim::commands::robustness::study(&subject, seed, || bar.inc(1));
                bar.finish_and_clear();
                for p in points.iter().filter(|p| p.error.is_some()) {
                    eprintln!("warning: {:?} = {}: {}", p.axis, p.value, p.error.as_deref().unwrap_or(""));
                }
                out!("{}", tacit_sim::commands::robustness::table(&subject, &points));
                for f in tacit_sim::commands::robustness::write(&out.join(subject.name()), &subject, &points)? {
                    out!("wrote {}", f.display());
                }
            }
            Ok(())
        }
        Cmd::RateStudy { scenario, rates_hz } => {
            let sc = Scenario::load(&scenario)?;
            out!("{}: funnel violations after the first sample, by control rate", sc.name);
            out!("{:>10} {:>10} {:>12} {:>10} {:>12}", "rate_hz", "ticks", "violations", "first_s", "min_margin");
            for rate in rates_hz {
                let m = tacit_sim::commands::sweep::mobile_metrics(&sc.with_control_rate(rate)?)?;
                out!(
                    "{:>10} {:>10} {:>12} {:>10} {:>12.4}",
                    rate,
                    m.steps,
                    m.funnel_violations_after_first,
                    m.first_violation_s.map_or("-".to_string(), |t| format!("{t:.4}")),
                    m.min_funnel_margin
                );
            }
            Ok(())
        }
        Cmd::Compare { first, second, out } => {
            let a = tacit_sim::manip_1d::pair::ManipScenario::load(&first)?;
            let b = tacit_sim::manip_1d::pair::ManipScenario::load(&second)?;
            let pa = tacit_sim::manip_points(&a, LinkKind::InProc)?;
            let pb = tacit_sim::manip_points(&b, LinkKind::InProc)?;
            tacit_sim::output::plot::write_comparison(&out, (&a.name, &pa), (&b.name, &pb))?;
            out!("wrote {}", out.display());
            Ok(())
        }
        Cmd::Report { out, quick } => {
            let grids = if quick {
                tacit_sim::report::studies::Grids::quick()
            } else {
                tacit_sim::report::studies::Grids::full()
            };
            let bar = study_bar(tacit_sim::report::THESIS_RUNS + grids.runs(), "report");
            let start = std::time::Instant::now();
            let report = tacit_sim::report::build(&grids, &|| bar.inc(1))?;
            bar.set_message("report: drawing");
            let files = tacit_sim::report::write(&report, &out, start.elapsed().as_secs_f64())?;
            bar.finish_and_clear();
            let failed: Vec<_> = report.claims.iter().filter(|c| !c.holds).collect();
            out!(
                "{} figures, {} of {} claims hold, in {:.0} s",
                report.figures().count(),
                report.claims.len() - failed.len(),
                report.claims.len(),
                start.elapsed().as_secs_f64()
            );
            for c in &failed {
                out!("  FAILS: {}: {} ({})", c.scenario, c.claim, c.measured);
            }
            for f in files {
                out!("wrote {}", f.display());
            }
            if !failed.is_empty() {
                bail!("{} claims do not hold", failed.len());
            }
            Ok(())
        }
        Cmd::Sweep { scenario, params, seed, shard, metric, out } => {
            use tacit_sim::commands::sweep;
            let spec = sweep::Spec::new(&scenario, params, seed)?;
            let shard = shard.unwrap_or(sweep::Shard::ALL);
            let stem = scenario.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            let dir = out.unwrap_or_else(|| PathBuf::from("out/sweep").join(stem));
            let n = (0..spec.total()).filter(|i| shard.contains(*i)).count();
            let bar = study_bar(n as u64, &format!("sweep {shard}"));
            let rows = sweep::run(&spec, shard, || bar.inc(1));
            bar.finish_and_clear();
            for r in rows.iter().filter(|r| r.outcome.is_err()) {
                eprintln!("warning: point {} {:?}: {}", r.index, r.values, r.outcome.as_ref().err().map_or("", |e| e));
            }
            if shard.count > 1 {
                for f in sweep::write(&dir, &spec, shard, &rows)? {
                    out!("wrote {}", f.display());
                }
                out!("shard {shard}: {n} of {} points; join the shards with `tacit sweep-merge`", spec.total());
                return Ok(());
            }
            finish_sweep(&dir, &spec, &rows, metric)
        }
        Cmd::Replay { image, sent, replies } => {
            out!("{}", replay::run(image, &sent, &replies)?);
            Ok(())
        }
        Cmd::SweepMerge { shards, metric, out } => {
            let (spec, rows) = tacit_sim::commands::sweep::merge(&shards)?;
            let dir =
                out.unwrap_or_else(|| shards[0].parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from(".")));
            finish_sweep(&dir, &spec, &rows, metric)
        }
        Cmd::Check { scenarios, link } => {
            let mut bad = 0;
            for p in &scenarios {
                let loaded = load_any(p).and_then(|s| {
                    check_faults(s.faults.as_ref(), p, link.kind())?;
                    Ok((s.name, s.steps))
                });
                match loaded {
                    Ok((name, steps)) => out!("{}: ok ({name}, {steps} ticks)", p.display()),
                    Err(e) => {
                        out!("{e}");
                        bad += 1;
                    }
                }
            }
            if bad > 0 {
                bail!("{bad} of {} scenario files are invalid", scenarios.len());
            }
            Ok(())
        }
    }
}
