//! The command line: every subcommand, its arguments and their help text.

use clap::{Args, Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use tacit_sim::link::replay;
use tacit_sim::LinkKind;

#[derive(Parser)]
#[command(
    name = "tacit",
    version,
    about = "Two robots carry one object and never exchange a message: simulate it",
    after_help = tacit_sim::exit::HELP
)]
pub(crate) struct Cli {
    #[command(subcommand)]
    pub(crate) cmd: Cmd,
}

/// `--set KEY=VALUE`, on every command that takes a scenario.
#[derive(Args, Clone, Default)]
pub(crate) struct Sets {
    /// Override one value of the scenario's TOML before it is loaded (repeatable): KEY is a dotted
    /// key (follower.k_f_mps, leader.eigenvalues_per_s.0), VALUE a TOML value (0.3, [-10,0,0],
    /// '"closed-loop"'). Validated as the file would be.
    #[arg(long = "set", value_name = "KEY=VALUE", value_parser = parse_override)]
    pub(crate) set: Vec<tacit_sim::overrides::Override>,
}

fn parse_override(s: &str) -> Result<tacit_sim::overrides::Override, String> {
    s.parse()
}

/// The boards' ports for `--link serial`.
#[derive(Args, Clone, Default)]
pub(crate) struct SerialArgs {
    /// With --link serial (or free-run): the follower's board; the leader in-process (free-run: in QEMU).
    #[arg(long, conflicts_with = "follower_port")]
    pub(crate) port: Option<PathBuf>,
    /// With --link serial (or free-run): the leader's board.
    #[arg(long)]
    pub(crate) leader_port: Option<PathBuf>,
    /// With --link serial (or free-run): a follower's board (repeatable: follower, follower 2, ... in order).
    #[arg(long)]
    pub(crate) follower_port: Vec<PathBuf>,
    /// With a port: the ports' baud rate (8N1).
    #[arg(long, default_value_t = tacit_sim::link::serial::DEFAULT_BAUD)]
    pub(crate) baud: u32,
    /// With a port: how long to wait for any one reply (free-run: for Hello and Configure), in milliseconds.
    #[arg(long, default_value_t = 3000, value_parser = clap::value_parser!(u64).range(1..))]
    pub(crate) reply_timeout_ms: u64,
}

impl SerialArgs {
    pub(crate) fn options(self) -> tacit_sim::link::serial::SerialOptions {
        let mut followers = self.follower_port;
        followers.extend(self.port);
        tacit_sim::link::serial::SerialOptions {
            leader: self.leader_port,
            followers,
            baud: self.baud,
            timeout: std::time::Duration::from_millis(self.reply_timeout_ms),
        }
    }
}

#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Link {
    /// Direct calls into the controllers.
    Inproc,
    /// Every frame encoded and decoded, both ways, through the firmware's endpoint code.
    Bytes,
    /// The firmware images in QEMU (mps2-an386, or --machine), one per robot, over an emulated UART.
    Qemu,
    /// Boards on serial ports (hardware in the loop, lockstep): --port, --leader-port, --follower-port;
    /// a robot without a port runs in-process over bytes.
    Serial,
}

/// The emulated board for `--link qemu`.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Board {
    /// The CMSDK UART, a byte per hand-over; the images the budgets measure.
    Mps2An386,
    /// A 16550 UART with a 16-byte FIFO, under `-icount shift=4,sleep=off`: about twice the rate
    /// (the `ast1030` images, boards/mps2-an386/target/ast1030/…).
    Ast1030Evb,
}

impl Board {
    pub(crate) fn machine(self) -> tacit_sim::link::qemu::Machine {
        match self {
            Board::Mps2An386 => tacit_sim::link::qemu::Machine::Mps2An386,
            Board::Ast1030Evb => tacit_sim::link::qemu::Machine::Ast1030Evb,
        }
    }
}

/// Which files a run's trace goes to.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Format {
    /// trace.csv.
    Csv,
    /// trace.parquet: the same columns and values, typed, with their units as field metadata.
    Parquet,
    /// trace.csv and trace.parquet.
    Both,
}

impl Format {
    pub(crate) fn format(self) -> tacit_sim::output::trace::TraceFormat {
        use tacit_sim::output::trace::TraceFormat;
        match self {
            Format::Csv => TraceFormat::Csv,
            Format::Parquet => TraceFormat::Parquet,
            Format::Both => TraceFormat::Both,
        }
    }
}

/// How the frames reach the images for `--link qemu`.
#[derive(Clone, Copy, ValueEnum)]
pub(crate) enum Wire {
    /// The board's UART: what a robot has.
    Uart,
    /// Semihosting on mps2-an386: a whole frame per host system call, for PIL at speed (the
    /// `semihosting` images, boards/mps2-an386/target/semihosting/…); a robot cannot use it.
    Semihosting,
}

impl Wire {
    pub(crate) fn channel(self) -> tacit_sim::link::qemu::Channel {
        match self {
            Wire::Uart => tacit_sim::link::qemu::Channel::Uart,
            Wire::Semihosting => tacit_sim::link::qemu::Channel::Semihosting,
        }
    }
}

#[derive(Subcommand)]
pub(crate) enum Cmd {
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
        /// Write every N-th control tick to trace.csv (and trace.mcap); 1 writes every tick
        /// [default: at most 1,000 rows per simulated second, ⌈rate / 1000⌉].
        #[arg(long, value_parser = clap::value_parser!(u64).range(1..))]
        trace_every: Option<u64>,
        /// The trace's file: trace.csv, trace.parquet (typed columns, units as field metadata;
        /// for pandas, polars, DuckDB) or both.
        #[arg(long, value_enum, default_value = "csv")]
        trace_format: Format,
        /// Also write trace.mcap: the trace as typed channels for Foxglove (poses, scene, signals).
        #[arg(long)]
        mcap: bool,
        /// Skip the PNG plots.
        #[arg(long)]
        no_plots: bool,
        /// Also write animation.html (a self-contained player: scrub, play, speed) and animation.gif.
        #[arg(long)]
        animate: bool,
        /// With --link qemu: directory holding the `leader` and `follower` images
        /// [default: boards/mps2-an386/target/thumbv7em-none-eabihf/release, or $TACIT_FIRMWARE_DIR;
        /// with --machine ast1030-evb, boards/mps2-an386/target/ast1030/thumbv7em-none-eabihf/release; with
        /// --channel semihosting, boards/mps2-an386/target/semihosting/thumbv7em-none-eabihf/release].
        #[arg(long)]
        images: Option<PathBuf>,
        /// With --link qemu: the emulator to run.
        #[arg(long, default_value = "qemu-system-arm")]
        qemu: PathBuf,
        /// With --link qemu: the emulated board the images are built for.
        #[arg(long, value_enum, default_value = "mps2-an386")]
        machine: Board,
        /// With --link qemu: how the frames reach the images.
        #[arg(long, value_enum, default_value = "uart")]
        channel: Wire,
        /// With --link qemu: run QEMU with `-icount shift=N` (deterministic instruction timing;
        /// ast1030-evb runs with 4 unless told).
        #[arg(long)]
        icount_shift: Option<u32>,
        #[command(flatten)]
        serial: SerialArgs,
        #[command(flatten)]
        sets: Sets,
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
        #[command(flatten)]
        sets: Sets,
    },
    /// Run a scenario at several control rates and report where the follower's funnel holds.
    RateStudy {
        scenario: PathBuf,
        /// Control rates to try (Hz), comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = vec![1000.0, 2000.0, 5000.0, 10000.0, 20000.0, 50000.0])]
        rates_hz: Vec<f64>,
        #[command(flatten)]
        sets: Sets,
    },
    /// Superimpose the estimation errors of two one-coordinate manipulator scenarios in one PNG
    /// (e.g. B1 against its baseline, as the thesis's Figure 3.5).
    Compare {
        first: PathBuf,
        second: PathBuf,
        #[arg(long, default_value = "comparison.png")]
        out: PathBuf,
        #[command(flatten)]
        sets: Sets,
    },
    /// Validate scenario files without running them: everything `tacit run` refuses before a run
    /// on the same link.
    Check {
        scenarios: Vec<PathBuf>,
        /// The link the files are meant for (byte damage in `[faults]` needs bytes or qemu).
        #[arg(long, value_enum, default_value = "inproc")]
        link: Link,
        #[command(flatten)]
        sets: Sets,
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
        /// Set each claim of A1-1khz, A5-1khz, A8 and B2 beside MuJoCo's: the folder that
        /// `python3 sims/mujoco/compare.py --out DIR` wrote.
        #[arg(long, value_name = "DIR")]
        mujoco: Option<PathBuf>,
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
        /// Run only shard i of N (1 ≤ i ≤ N): the points whose index is i − 1 modulo N. `env` takes
        /// i and N from a batch scheduler's array task: TACIT_SHARD=i/N, Slurm's
        /// SLURM_ARRAY_TASK_ID/_COUNT (_MIN, _STEP), or Grid Engine's SGE_TASK_ID/_FIRST/_LAST.
        #[arg(long, value_parser = parse_shard)]
        shard: Option<tacit_sim::commands::sweep::Shard>,
        /// The metric to plot against the first parameter [default: funnel_violation_fraction, the
        /// fraction of ticks outside the funnel, which compares across control rates].
        #[arg(long)]
        metric: Option<String>,
        /// Output directory [default: out/sweep/<scenario file stem>].
        #[arg(long)]
        out: Option<PathBuf>,
        #[command(flatten)]
        sets: Sets,
    },
    /// Run a Scenario A file free-running against the timer-driven images in QEMU (each robot's
    /// timer clocks its law; the host paces the plant in real time, sends a sensor frame every period
    /// and no Tick) and report the commands' jitter and the sensor frames' age. Not deterministic.
    FreeRun {
        scenario: PathBuf,
        /// Seconds to run (at most the scenario's duration).
        #[arg(long, default_value_t = 5.0)]
        seconds: f64,
        /// Run at this control rate instead of the file's (Hz).
        #[arg(long)]
        rate_hz: Option<f64>,
        /// The directory holding `leader-timer` and `follower-timer`
        /// [default: boards/mps2-an386/target/timer/thumbv7em-none-eabihf/release].
        #[arg(long)]
        images: Option<PathBuf>,
        /// The emulator to run.
        #[arg(long, default_value = "qemu-system-arm")]
        qemu: PathBuf,
        /// Directory for the images' semihosting logs (none by default).
        #[arg(long)]
        logs: Option<PathBuf>,
        /// Run QEMU with `-icount shift=N` (the budget's instruction counts; virtual time then
        /// follows the instructions, and idle time the wall clock).
        #[arg(long)]
        icount_shift: Option<u32>,
        /// Where summary.json goes [default: out/<scenario name>-free-run].
        #[arg(long)]
        out: Option<PathBuf>,
        /// A robot given a port (--port: the follower) runs its timer-driven image on that board.
        #[command(flatten)]
        serial: SerialArgs,
        #[command(flatten)]
        sets: Sets,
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

impl Link {
    pub(crate) fn kind(self) -> LinkKind {
        match self {
            Link::Inproc => LinkKind::InProc,
            Link::Bytes => LinkKind::Bytes,
            Link::Qemu => LinkKind::Qemu,
            Link::Serial => LinkKind::Serial,
        }
    }
}
