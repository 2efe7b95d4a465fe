//! Timing and memory budgets of the firmware, measured in QEMU.
//!
//! The bench images time, in SysTick counts, (a) the controller's `step` alone and (b) the whole
//! tick: the endpoint's work on a frame once its delimiter arrives (decode, step, encode). Moving
//! bytes through the UART is outside both. Under `-icount shift=10` every
//! instruction advances virtual time by 1024 ns, so the 25 MHz SysTick moves 25.6 counts per
//! instruction: counts / 25.6 are instruction counts, exact and repeatable. The stack is painted at
//! boot and its high-water mark read every 1000 ticks.

use crate::size::{self, FLASH_GOAL, IMAGES, RAM_GOAL};
use crate::{cargo, firmware, root, run as run_step, Result, Variant};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::Command;

const ICOUNT_SHIFT: u32 = 10;
/// SysTick counts per instruction at `ICOUNT_SHIFT`: 25 MHz × 2^10 ns.
const COUNTS_PER_INSTRUCTION: f64 = 25.0e6 * 1024.0e-9;
const CPU_HZ: f64 = 168.0e6;
const RATES_HZ: [f64; 3] = [1_000.0, 5_000.0, 20_000.0];
const GOAL_FOLLOWER: f64 = 300.0;
const GOAL_CLOSED_LOOP: f64 = 800.0;
const GOAL_TICK: f64 = 2_500.0;
/// Scenario B's goal is a whole tick under 30,000 instructions (set for B2; B1 is one coordinate).
const GOAL_TICK_B: f64 = 30_000.0;
/// B3's (9 joints, 6 task coordinates): a whole tick under 40,000 instructions.
const GOAL_TICK_B3: f64 = 40_000.0;
/// The timer-driven rows' control rate: under `-icount shift=10` an instruction is 1.024 µs of
/// virtual time, so a period must hold the tick and the receiver's per-byte interrupts.
const TIMER_RATE_HZ: u32 = 100;
/// The guide's page that shows the budget table, between these markers.
const GUIDE_PAGE: &str = "book/src/budgets.md";
const TABLE_START: &str = "<!-- budget:start -->";
const TABLE_END: &str = "<!-- budget:end -->";
/// Where `boards/mps2-an386/BUDGET.md`'s hand-written notes begin; everything from it on is kept.
const NOTES_MARKER: &str = "<!-- notes: written by hand, kept by cargo xtask budget -->";

/// One measured run: a scenario, optionally at another control rate.
struct Spec {
    scenario: &'static str,
    rate_hz: Option<f64>,
    /// Which images' numbers this run reports (each log is named after its image), with the law's name.
    report: &'static [(&'static str, &'static str)],
    /// B1's follower with another discrete form of its estimator (`integration`), run this many
    /// seconds: the instruction cost of each form of study 5.
    form: Option<(&'static str, f64)>,
}

/// B1 with one discrete form of (3.18)–(3.19), for its row.
const fn b1_form(integration: &'static str, report: &'static [(&'static str, &'static str)]) -> Spec {
    Spec { scenario: "b1-sinusoid-1d", rate_hz: None, report, form: Some((integration, 10.0)) }
}

const SPECS: [Spec; 12] = [
    Spec {
        scenario: "a1-follower-manoeuvres-1khz",
        rate_hz: None,
        report: &[("follower", "follower (A1-1khz)"), ("leader", "scripted leader (A1-1khz)")],
        form: None,
    },
    Spec {
        scenario: "a5-closed-loop-backward-pos-1khz",
        rate_hz: None,
        report: &[("follower", "follower (A5-1khz)"), ("leader", "closed-loop leader (A5-1khz)")],
        form: None,
    },
    Spec {
        scenario: "a8-closed-loop-tracking",
        rate_hz: None,
        report: &[("leader", "closed-loop leader, path tracking (A8-1khz)")],
        form: None,
    },
    // The open-loop leader's arithmetic does not depend on the rate; 1 kHz keeps the run short.
    Spec {
        scenario: "a2-open-loop-forward",
        rate_hz: Some(1000.0),
        report: &[("leader", "open-loop leader (A2 at 1 kHz)")],
        form: None,
    },
    Spec {
        scenario: "b1-sinusoid-1d",
        rate_hz: None,
        report: &[
            ("manip-follower", "B1 follower, PPC estimator (taylor2, the default)"),
            ("manip-leader", "B1 leader (impedance)"),
        ],
        form: None,
    },
    b1_form("euler", &[("manip-follower", "B1 follower, euler (10 s)")]),
    b1_form("euler-previous", &[("manip-follower", "B1 follower, euler-previous (10 s)")]),
    b1_form("euler-compensated", &[("manip-follower", "B1 follower, euler-compensated (10 s)")]),
    b1_form("exponential", &[("manip-follower", "B1 follower, exponential (10 s)")]),
    Spec {
        scenario: "b5-unknown-mass-1d",
        rate_hz: None,
        report: &[("manip-leader", "B5 leader, impedance + adaptive mass")],
        form: None,
    },
    Spec {
        scenario: "b2-planar-transport",
        rate_hz: None,
        report: &[
            ("arm-follower", "B2 follower, 6-joint arm, PPC estimator ×3"),
            ("arm-leader", "B2 leader, 6-joint arm, waypoints"),
        ],
        form: None,
    },
    Spec {
        scenario: "b3-spatial-transport",
        rate_hz: None,
        report: &[
            ("arm6-follower", "B3 follower, 9-joint spatial arm, PPC estimator ×6"),
            ("arm6-leader", "B3 leader, 9-joint spatial arm, waypoints + field"),
        ],
        form: None,
    },
];

#[derive(Default)]
struct Samples {
    overhead: u32,
    step: Vec<f64>,
    tick: Vec<f64>,
    /// Frames each tick's work decoded (the log's third number).
    frames: Vec<u32>,
    stack_high_water: u64,
}

impl Samples {
    /// The ticks the tick goal is judged on. A lockstep tick decodes its sensor frame and its `Tick`;
    /// a timer period decodes what arrived in it, and the goal's tick is a period with one sensor
    /// frame: the periods into which the host's pacing put two frames are counted apart
    /// ([`Samples::multi_frame`]).
    fn judged(&self, timer: bool) -> Vec<f64> {
        if !timer {
            return self.tick.clone();
        }
        self.tick.iter().zip(&self.frames).filter(|(_, f)| **f == 1).map(|(t, _)| *t).collect()
    }

    /// The periods that decoded more than one sensor frame: how many, and the most work of one.
    fn multi_frame(&self) -> (usize, f64) {
        let more: Vec<f64> = self.tick.iter().zip(&self.frames).filter(|(_, f)| **f > 1).map(|(t, _)| *t).collect();
        (more.len(), more.iter().copied().fold(0.0, f64::max))
    }
}

fn is_timer(image: &str) -> bool {
    image.ends_with("-timer")
}

fn parse_log(path: &Path) -> Result<Samples> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut s = Samples::default();
    let mut raw = Vec::new();
    // A free-running run ends by stopping QEMU, which can cut the line being printed: only lines
    // that reached their newline count.
    let complete = text.rfind('\n').map_or("", |i| &text[..=i]);
    for line in complete.lines() {
        let mut w = line.split_whitespace();
        match (w.next(), w.next(), w.next()) {
            (Some("C"), Some(c), None) => s.overhead = c.parse().map_err(|_| format!("bad line `{line}`"))?,
            (Some("B"), Some(a), Some(b)) => {
                let a: u32 = a.parse().map_err(|_| format!("bad line `{line}`"))?;
                let b: u32 = b.parse().map_err(|_| format!("bad line `{line}`"))?;
                let f: u32 = w.next().and_then(|f| f.parse().ok()).ok_or_else(|| format!("bad line `{line}`"))?;
                raw.push((a, b));
                s.frames.push(f);
            }
            (Some("S"), Some(h), Some(_)) => {
                s.stack_high_water = s.stack_high_water.max(h.parse().map_err(|_| format!("bad line `{line}`"))?)
            }
            _ => {}
        }
    }
    if raw.is_empty() {
        return Err(format!("{}: no bench samples (was the bench image run?)", path.display()));
    }
    let to_instr = |c: u32| (c.saturating_sub(s.overhead) as f64 / COUNTS_PER_INSTRUCTION).round();
    s.step = raw.iter().map(|&(a, _)| to_instr(a)).collect();
    s.tick = raw.iter().map(|&(_, b)| to_instr(b)).collect();
    Ok(s)
}

fn stats(v: &[f64]) -> (f64, f64, f64) {
    if v.is_empty() {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    (v[0], v[v.len() / 2], v[v.len() - 1])
}

fn scenario_file(spec: &Spec, dir: &Path) -> Result<PathBuf> {
    let family = if spec.scenario.starts_with('b') { "scenarios/manipulator" } else { "scenarios/mobile" };
    let src = root().join(family).join(format!("{}.toml", spec.scenario));
    let mut text = std::fs::read_to_string(&src).map_err(|e| format!("{}: {e}", src.display()))?;
    if let Some(rate) = spec.rate_hz {
        let line = text.lines().find(|l| l.starts_with("control_rate_hz")).ok_or("no control_rate_hz")?.to_string();
        text = text.replace(&line, &format!("control_rate_hz = {rate:.1}"));
    }
    let mut name = spec.scenario.to_string();
    if let Some((integration, seconds)) = spec.form {
        let gain = text.lines().find(|l| l.starts_with("gain_mps")).ok_or("no gain_mps")?.to_string();
        text = text.replace(&gain, &format!("{gain}\nintegration = \"{integration}\""));
        let duration = text.lines().find(|l| l.starts_with("duration_s")).ok_or("no duration_s")?.to_string();
        text = text.replace(&duration, &format!("duration_s = {seconds:.1}"));
        name = format!("{name}-{integration}");
    }
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).map_err(|e| format!("{}: {e}", p.display()))?;
    Ok(p)
}

fn pct(instr: f64, rate: f64, cpi: f64) -> f64 {
    100.0 * instr * cpi * rate / CPU_HZ
}

/// Builds the bench images, runs the scenarios in QEMU, writes `boards/mps2-an386/BUDGET.md` and the guide's table (book/src/budgets.md).
///
/// With `only` (`cargo xtask budget --only b3`), runs just the scenarios whose names contain one of
/// those words, skips the timer-driven rows, and prints the tables without writing either file: for
/// measuring new rows while developing.
pub(crate) fn run(only: &[String]) -> Result {
    let selected = |spec: &Spec| only.is_empty() || only.iter().any(|w| spec.scenario.contains(w.as_str()));
    if !SPECS.iter().any(selected) {
        let names: Vec<&str> = SPECS.iter().map(|s| s.scenario).collect();
        return Err(format!("--only {}: no such scenario among {}", only.join(","), names.join(", ")));
    }
    if only.is_empty() {
        firmware(&[Variant::Release, Variant::Bench, Variant::TimerBench, Variant::Defmt])?;
    } else {
        firmware(&[Variant::Release, Variant::Bench, Variant::Defmt])?;
    }
    let mut build = cargo();
    build.args(["build", "--release", "-p", "tacit-sim"]);
    run_step("cargo build --release -p tacit-sim", build)?;
    let tacit = root().join("target/release/tacit");
    let work = root().join("target/budget");
    std::fs::create_dir_all(&work).map_err(|e| format!("{}: {e}", work.display()))?;

    // label, image, samples
    let mut rows: Vec<(String, &'static str, Samples)> = Vec::new();
    let mut stack: BTreeMap<&str, u64> = BTreeMap::new();
    for spec in SPECS.iter().filter(|s| selected(s)) {
        let file = scenario_file(spec, &work)?;
        let out = work.join(file.file_stem().ok_or("no scenario name")?);
        let mut c = Command::new(&tacit);
        c.arg("run")
            .arg(&file)
            .args(["--link", "qemu", "--no-plots", "--trace-every", "1000", "--icount-shift"])
            .arg(ICOUNT_SHIFT.to_string())
            .arg("--images")
            .arg(Variant::Bench.image_dir())
            .arg("--out")
            .arg(&out);
        let step = format!("{} in QEMU -icount shift={ICOUNT_SHIFT}", spec.scenario);
        if spec.rate_hz.is_none() {
            run_step(&step, c)?;
        } else {
            // At a rate its file was not tuned for, the run's claims need not hold (it exits 1 after
            // writing its outputs): only its instruction counts are used. It must still have run.
            eprintln!("\n==> {step} (claims not judged at this rate: only the counts are used)");
            let status = c.status().map_err(|e| format!("{step}: cannot start: {e}"))?;
            if !status.success() && !out.join("summary.json").is_file() {
                return Err(format!("{step} failed ({status}) before writing its outputs"));
            }
        }
        for &(image, label) in spec.report {
            let s = parse_log(&out.join(format!("{image}.log")))?;
            let e = stack.entry(image).or_insert(0);
            *e = (*e).max(s.stack_high_water);
            rows.push((label.to_string(), image, s));
        }
    }

    // The timer-driven images, free-running (`tacit free-run`) under the same -icount: a tick is the
    // receiver's work on the period's sensor frame plus the period itself (no Tick frame to decode).
    if only.is_empty() {
        timer_rows(&tacit, &work, &mut rows)?;
    }
    let md = tables(&rows, &stack, only.is_empty())?;
    if !only.is_empty() {
        eprintln!("\n{md}");
        eprintln!("(--only: boards/mps2-an386/BUDGET.md and book/src/budgets.md left as they are)");
        return Ok(());
    }
    let budget_md = root().join("boards/mps2-an386/BUDGET.md");
    // The notes below the tables (why a goal is missed, what was measured to find out) are written by
    // hand: kept as they are, from their marker on.
    let notes = std::fs::read_to_string(&budget_md)
        .ok()
        .and_then(|t| t.find(NOTES_MARKER).map(|i| format!("\n{}", &t[i..])))
        .unwrap_or_default();
    std::fs::write(&budget_md, format!("# Firmware budgets\n\n{md}{notes}"))
        .map_err(|e| format!("{}: {e}", budget_md.display()))?;
    let page = root().join(GUIDE_PAGE);
    let text = std::fs::read_to_string(&page).map_err(|e| format!("{}: {e}", page.display()))?;
    let (Some(a), Some(b)) = (text.find(TABLE_START), text.find(TABLE_END)) else {
        return Err(format!(
            "{}: no `{TABLE_START}` … `{TABLE_END}` markers, so the budget table has nowhere to go \
             (boards/mps2-an386/BUDGET.md was written)",
            page.display()
        ));
    };
    let new = format!("{}{TABLE_START}\n{md}{}", &text[..a], &text[b..]);
    std::fs::write(&page, new).map_err(|e| format!("{}: {e}", page.display()))?;
    eprintln!("updated the budget table in {GUIDE_PAGE}");
    eprintln!("\n{md}");
    eprintln!("wrote {}", budget_md.display());
    Ok(())
}

/// The timer-driven images' rows, from a free run of A5 (`tacit free-run`) under the bench -icount.
fn timer_rows(tacit: &Path, work: &Path, rows: &mut Vec<(String, &'static str, Samples)>) -> Result {
    let timer_out = work.join("a5-timer-driven");
    let mut c = Command::new(tacit);
    c.arg("free-run")
        .arg(root().join("scenarios/mobile/a5-closed-loop-backward-pos-1khz.toml"))
        .args(["--rate-hz", &TIMER_RATE_HZ.to_string(), "--seconds", "3", "--icount-shift"])
        .arg(ICOUNT_SHIFT.to_string())
        .arg("--images")
        .arg(Variant::TimerBench.image_dir())
        .arg("--logs")
        .arg(&timer_out);
    run_step(&format!("A5, timer-driven at {TIMER_RATE_HZ} Hz, in QEMU -icount shift={ICOUNT_SHIFT}"), c)?;
    for (image, label) in [
        ("follower-timer", format!("follower (A5, timer-driven at {TIMER_RATE_HZ} Hz)")),
        ("leader-timer", format!("closed-loop leader (A5, timer-driven at {TIMER_RATE_HZ} Hz)")),
    ] {
        let s = parse_log(&timer_out.join(format!("{image}.log")))?;
        rows.push((label, image, s));
    }
    Ok(())
}

/// The three tables (instructions, share of the period, memory). `all_images`: the memory table lists
/// every image; otherwise only those with rows.
fn tables(rows: &[(String, &'static str, Samples)], stack: &BTreeMap<&str, u64>, all_images: bool) -> Result<String> {
    let mut md = String::new();
    let _ = writeln!(
        md,
        "Measured by `cargo xtask budget`: the bench images in QEMU (mps2-an386, Cortex-M4F) under \
         `-icount shift={ICOUNT_SHIFT}`, over whole scenarios. Instructions, not cycles: QEMU has no \
         cycle model. *step* is the controller's `step` alone; *tick* is the endpoint's whole work on a \
         frame once its delimiter arrives: COBS + CRC + postcard decode, the step, and the reply's \
         encode (the UART's byte I/O is outside it). For the timer-driven images, *tick* is the \
         receiver's work on the period's sensor frame plus the period's step and encode: no `Tick` \
         frame is decoded.\n"
    );
    let _ = writeln!(md, "| role | ticks | step min / median / max | tick min / median / max | goal |");
    let _ = writeln!(md, "|---|---:|---:|---:|---|");
    for (label, image, s) in rows {
        let (a, b, c) = stats(&s.step);
        let (d, e, f) = stats(&s.judged(is_timer(image)));
        let goal = if image.starts_with("follower") {
            format!("step ≤ {GOAL_FOLLOWER:.0}: {}", if c <= GOAL_FOLLOWER { "met" } else { "**not met**" })
        } else if label.starts_with("closed-loop") {
            format!("step ≤ {GOAL_CLOSED_LOOP:.0}: {}", if c <= GOAL_CLOSED_LOOP { "met" } else { "**not met**" })
        } else {
            "—".to_string()
        };
        let tick_limit = if image.starts_with("arm6") {
            GOAL_TICK_B3
        } else if image.starts_with("manip") || image.starts_with("arm") {
            GOAL_TICK_B
        } else {
            GOAL_TICK
        };
        let tick_goal = if f <= tick_limit { "met" } else { "**not met**" };
        let _ = writeln!(
            md,
            "| {label} | {} | {a:.0} / {b:.0} / {c:.0} | {d:.0} / {e:.0} / {f:.0} | {goal}; tick ≤ {tick_limit:.0}: {tick_goal} |",
            s.step.len()
        );
    }
    for (label, _, s) in rows.iter().filter(|(_, image, _)| is_timer(image)) {
        let (n, worst) = s.multi_frame();
        let _ = if n == 0 {
            writeln!(md, "\n{label}: each of the {} periods got one sensor frame.", s.tick.len())
        } else {
            writeln!(
                md,
                "\n{label}: the tick column is over the {} periods that got one sensor frame; in {n} of {} the \
                 free-running host's pacing put two or more in one period (each is decoded as it completes, and \
                 the period uses the newest), their work at most {worst:.0} instructions.",
                s.judged(true).len(),
                s.tick.len()
            )
        };
    }
    let _ = writeln!(
        md,
        "\nShare of the control period used by the worst tick on a 168 MHz Cortex-M4F, for 1.0 and 2.0 \
         cycles per instruction (the M4F's CPI on this code lies in that range: flash wait states, \
         divides and FPU latencies push it above 1):\n"
    );
    let _ = write!(md, "| role |");
    for r in RATES_HZ {
        let _ = write!(md, " {} kHz |", r / 1000.0);
    }
    let _ = writeln!(md);
    let _ = write!(md, "|---|");
    for _ in RATES_HZ {
        let _ = write!(md, "---:|");
    }
    let _ = writeln!(md);
    for (label, image, s) in rows {
        let (_, _, worst) = stats(&s.judged(is_timer(image)));
        let _ = write!(md, "| {label} |");
        for r in RATES_HZ {
            let _ = write!(md, " {:.2}–{:.2}% |", pct(worst, r, 1.0), pct(worst, r, 2.0));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(
        md,
        "\nMemory per image (flash = vector table + text + rodata + data; RAM = data + bss + measured peak stack). \
         Two builds of each: with text logs over semihosting (`core::fmt`, float formatting above all: the \
         images the tests run) and with defmt logs (`--features defmt`: what a robot flashes, the goal's). \
         The peak stack is measured on the bench image (text logs) and counted for both:\n"
    );
    let _ = writeln!(
        md,
        "| image | flash, text logs | flash, defmt | static RAM (defmt) | peak stack | RAM total | goal (64 KiB flash, 16 KiB RAM), defmt |"
    );
    let _ = writeln!(md, "|---|---:|---:|---:|---:|---:|---|");
    for img in IMAGES.into_iter().filter(|i| all_images || stack.contains_key(i)) {
        let text = size::measure(img)?;
        let sz = size::measure_elf(&Variant::Defmt.image_dir().join(img))?;
        let st = stack.get(img).copied().unwrap_or(0);
        let total = sz.ram + st;
        let ok = sz.flash <= FLASH_GOAL && total <= RAM_GOAL;
        let _ = writeln!(
            md,
            "| {img} | {} B | {} B | {} B | {st} B | {total} B | {} |",
            text.flash,
            sz.flash,
            sz.ram,
            if ok { "met" } else { "**not met**" }
        );
    }
    Ok(md)
}

/// `budget`'s arguments: nothing, or `--only WORD[,WORD…]` (repeatable).
pub(crate) fn only(args: &[String]) -> Result<Vec<String>> {
    let mut words = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--only" => {
                let v = it.next().ok_or("--only needs a scenario name (or part of one)")?;
                words.extend(v.split(',').filter(|w| !w.is_empty()).map(str::to_string));
            }
            other => return Err(format!("budget: unknown argument `{other}` (only --only WORD[,WORD...])")),
        }
    }
    Ok(words)
}
