//! `tacit run`: one scenario file of any kind, its figures printed, its claims judged, its outputs listed.

use anyhow::Result;
use std::path::{Path, PathBuf};
use tacit_sim::exit::{BadInput, NotStarted};
use tacit_sim::{run_scenario, LinkKind, RunOptions, Scenario};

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
    pub(crate) mcap: bool,
    pub(crate) no_plots: bool,
    pub(crate) animate: bool,
    pub(crate) images: Option<PathBuf>,
    pub(crate) qemu: PathBuf,
    pub(crate) machine: tacit_sim::link::qemu::Machine,
    pub(crate) channel: tacit_sim::link::qemu::Channel,
    pub(crate) icount_shift: Option<u32>,
}

/// The most trace rows per simulated second `tacit run` writes unless asked for more.
const DEFAULT_TRACE_RATE_HZ: f64 = 1000.0;

/// Without `--trace-every`: every ⌈rate / 1000⌉-th tick, at most 1,000 rows per simulated second
/// (A2–A7, 40 s at 20 kHz, would otherwise write 320 MB each).
pub(crate) fn default_trace_every(rate_hz: f64) -> u64 {
    let every = (rate_hz / DEFAULT_TRACE_RATE_HZ).ceil();
    if every.is_finite() && every >= 1.0 {
        every as u64
    } else {
        1
    }
}

impl RunArgs {
    /// The run's options, announced on stderr: output in `out/<file stem>` unless given (so that an
    /// edited copy of a file never overwrites the original's outputs), and the firmware's
    /// semihosting logs next to the trace.
    fn options(self, name: &str, steps: u64, rate_hz: f64, progress: bool) -> RunOptions {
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
            ..Default::default()
        };
        qemu.images = self.images.unwrap_or_else(|| tacit_sim::link::qemu::image_dir_for(self.machine, self.channel));
        RunOptions {
            link: self.link,
            out: Some(out),
            trace_every,
            mcap: self.mcap,
            plots: !self.no_plots,
            animate: self.animate,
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
    Err(tacit_sim::exit::ClaimsFailed(format!(
        "{name}: the run failed ({} reason{}; summary.json says \"status\": \"failed\")",
        failures.len(),
        if failures.len() == 1 { "" } else { "s" }
    ))
    .into())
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
    out!("{}", mass_line(&m.mass, sc.leader.mass_adaptation.is_some(), reached));
    for c in &r.claims {
        out!("  [{}] {}: {}", c.verdict.name(), c.text, c.measured);
    }
    print_files(&r.files)?;
    fail_if(&sc.name, &r.failures)
}

/// The leader's object mass over a run; `reached`: the run reached its last quarter.
fn mass_line(ms: &tacit_sim::manip_1d::team::MassMetrics, adapting: bool, reached: bool) -> String {
    if !adapting {
        return format!("  object mass: M̂_o = {:.4} kg fixed (true {:.4} kg)", ms.initial_kg, ms.true_kg);
    }
    format!(
        "  object mass: M̂_o {:.4} -> {:.4} kg (true {:.4} kg); last quarter {}; within 1% from {}; projection active on {} ticks",
        ms.initial_kg,
        ms.final_kg,
        ms.true_kg,
        if reached {
            format!("max |M̂_o − M_o| = {:.4} kg", ms.tail_max_abs_error_kg)
        } else {
            "not evaluated (never reached)".to_string()
        },
        ms.within_1pct_from_s.map_or("never".to_string(), |t| format!("t = {t:.2} s")),
        ms.projection_ticks
    )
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
    if sc.leader.mass_adaptation.is_some() || m.mass.initial_kg != m.mass.true_kg {
        out!("{}", mass_line(&m.mass, sc.leader.mass_adaptation.is_some(), m.tail_samples > 0));
    }
    for c in &r.claims {
        out!("  [{}] {}: {}", c.verdict.name(), c.text, c.measured);
    }
    print_files(&r.files)?;
    fail_if(&sc.name, &r.failures)
}

/// `tacit run` of a B6 scenario (three arms).
fn run_team_arms(sc: &tacit_sim::arms::TeamArmScenario, args: RunArgs) -> Result<()> {
    let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, false);
    let r = tacit_sim::run_team_arm_scenario(sc, &opts)?;
    let m = &r.metrics;
    out!("{}: {} ticks in {:.2} s, κ = {:.4}, w_l = {:.4}", sc.name, m.steps, r.wall_s, m.kappa, m.leader_weight);
    if let Some(t) = m.diverged_at_s {
        out!("  DIVERGED at t = {t:.3} s");
    }
    for (j, f) in m.followers.iter().enumerate() {
        out!("  follower {}: funnel violations {} (max |ξ| = {:.3})", j + 1, f.funnel_violations, f.max_abs_xi);
    }
    out!("  max |e_track| = {:.4?}; last quarter {:.4?}", m.max_abs_e_track, m.tail_max_abs_e_track);
    out!(
        "  load shares set {:.3?}, realised {:.4?}; internal-wrench error ≤ {:.3?} N",
        m.load_shares,
        m.realised_load_shares,
        m.max_internal_wrench_error_n
    );
    out!(
        "  max grasp force {:.2} N, moment {:.2} N·m; grasp constraint error ≤ {:.2e}; followers differ by ≤ {:.2e}",
        m.max_grasp_force_n,
        m.max_grasp_moment_nm,
        m.max_grasp_constraint_error,
        m.max_follower_disagreement
    );
    for c in &r.claims {
        out!("  [{}] {}: {}", c.verdict.name(), c.text, c.measured);
    }
    print_files(&r.files)?;
    fail_if(&sc.name, &r.failures)
}

/// One-coordinate runs (B1, the N-robot team) have no animation: `--animate` says so and the run goes on.
fn warn_not_animated(args: &RunArgs) {
    if args.animate {
        eprintln!(
            "warning: --animate draws Scenario A and B2/B3 runs; a one-coordinate run (B1, B4, B5) writes no animation"
        );
    }
}

/// `tacit run`: loads the file (read once, its kind checked first) and runs it on the asked link.
pub(crate) fn run(scenario: &Path, args: RunArgs) -> Result<()> {
    use tacit_sim::commands::load::AnyScenario;
    let kind = args.link;
    match tacit_sim::commands::load::load(scenario)? {
        AnyScenario::Planar(sc) => {
            check_faults(sc.faults.as_ref(), scenario, kind)?;
            preflight(&args)?;
            run_arm(&sc, args)
        }
        AnyScenario::Spatial(sc) => {
            check_faults(sc.faults.as_ref(), scenario, kind)?;
            preflight(&args)?;
            run_arm(&sc, args)
        }
        AnyScenario::Team(sc) => {
            warn_not_animated(&args);
            preflight(&args)?;
            run_team(&sc, args)
        }
        AnyScenario::TeamArms(sc) => {
            if args.animate {
                eprintln!("warning: --animate does not draw B6 (three arms) yet; the run goes on");
            }
            preflight(&args)?;
            run_team_arms(&sc, args)
        }
        AnyScenario::Pair(sc) => {
            warn_not_animated(&args);
            check_faults(sc.faults.as_ref(), scenario, kind)?;
            preflight(&args)?;
            run_pair(&sc, args)
        }
        AnyScenario::Mobile(sc) => {
            check_faults(sc.faults.as_ref(), scenario, kind)?;
            preflight(&args)?;
            run_mobile(&sc, args)
        }
    }
}

/// With `--link qemu`, what must be there before a run starts (and before its output folder is
/// touched): the images' folder (bad input when missing, exit 2) and the emulator (exit 3).
fn preflight(args: &RunArgs) -> Result<()> {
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

/// `tacit run` of a B1 scenario (two robots, one coordinate).
fn run_pair(sc: &tacit_sim::manip_1d::pair::ManipScenario, args: RunArgs) -> Result<()> {
    let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, false);
    let r = tacit_sim::run_manip_scenario(sc, &opts)?;
    let m = &r.metrics;
    out!("{}: {} ticks in {:.2} s", sc.name, m.steps, r.wall_s);
    if let Some(t) = m.diverged_at_s {
        out!("  DIVERGED at t = {t:.3} s");
    }
    let tail = if m.tail_samples > 0 {
        format!("max |e_est| = {:.4} m, max |e_track| = {:.4} m", m.tail_max_abs_e_est_m, m.tail_max_abs_e_track_m)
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
    fail_if(&sc.name, &r.failures)
}

/// `tacit run` of a Scenario A file (two unicycles carrying the bar).
fn run_mobile(sc: &Scenario, args: RunArgs) -> Result<()> {
    let opts = args.options(&sc.name, sc.steps(), sc.sim.control_rate_hz, true);
    let r = run_scenario(sc, &opts)?;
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
