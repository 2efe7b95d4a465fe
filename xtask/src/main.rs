//! `cargo xtask <task>`: the project's tasks, in plain Rust so they run wherever cargo does.
//!
//! - `ci`: the whole suite: fmt, clippy, the thumbv7em builds, size snapshots, all tests (QEMU included),
//!   the Python client's tests (clients/python), the MCAP read-back (tests/python) and the Python
//!   package's tests (python/), and the sweep as a real Slurm array job on a one-node Slurm
//!   (tools/cluster/slurm-local.sh, tests/cluster/test_slurm.sh; needs root).
//! - `thumb`: build `tacit-controllers` for `thumbv7em-none-eabihf` (Cortex-M4F).
//! - `firmware`: build the images (plus the `bench`, `defmt`, `timer`, `ast1030` and `semihosting` variants).
//! - `size [--update]`: flash and RAM of each image against `boards/mps2-an386/size-snapshot.json`.
//! - `budget [--only WORD,...]`: instruction counts per step under QEMU `-icount`, into
//!   `boards/mps2-an386/BUDGET.md` and the guide's budgets page (with `--only`, just the matching scenarios, printed).
//! - `python`: the Python package's part of `ci` (fmt, clippy, the wheel built and installed, pytest).
//! - `layout`: no source file over 600 lines and no import cycle between a crate's top-level modules,
//!   beyond the known ones in `xtask/layout-known.txt` (which may only shrink).
//! - `book`: build the user guide (`book/`, mdBook, installed from crates.io if missing) and check
//!   that every relative link and anchor in it resolves.
//! - `setup`: install what the suite needs (Debian cross toolchain pieces, QEMU, fonts for plots, pip,
//!   chromium for the HTML player's test, GNU parallel for the sharded-sweep example).

mod book;
mod budget;
mod fuzz;
mod layout;
mod nucleo;
mod size;
mod slurm;

use std::env;
use std::path::{Path, PathBuf};
use std::process::{exit, Command};

pub(crate) const TARGET: &str = "thumbv7em-none-eabihf";
const DEB_TOOLCHAIN: &str = "deb-web";
const DEB_PACKAGES: [&str; 4] = ["rustc-web", "cargo-web", "rust-web-src", "lld"];
const FONT_PACKAGE: &str = "fonts-dejavu-core";
const QEMU_PACKAGE: &str = "qemu-system-arm";
const PIP_PACKAGE: &str = "python3-pip";
/// The headless browser of the HTML player's test (tests/tests/animation.rs).
const CHROMIUM_PACKAGE: &str = "chromium";

fn main() {
    let args: Vec<String> = env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("ci") => ci(),
        Some("thumb") => thumb(),
        Some("firmware") => firmware(&Variant::BUILT),
        Some("size") => size::check(args.iter().any(|a| a == "--update")),
        Some("nucleo") => nucleo::build(),
        Some("budget") => budget::only(&args[1..]).and_then(|o| budget::run(&o)),
        Some("setup") => setup(),
        Some("fuzz") => fuzz::fuzz(&args[1..]),
        Some("python") => python_package(),
        Some("layout") => layout::check(),
        Some("book") => book::build(),
        _ => {
            eprintln!("usage: cargo xtask <ci|thumb|firmware|size|nucleo|budget|setup|fuzz|python|layout|book>");
            eprintln!("  ci        fmt --check, clippy -D warnings, thumbv7em builds, size snapshots, all tests");
            eprintln!("  thumb     build tacit-controllers for {TARGET}");
            eprintln!("  firmware  build the images (release, bench, defmt, timer, ast1030 and semihosting variants)");
            eprintln!(
                "  size      flash/RAM per image against boards/mps2-an386/size-snapshot.json (--update rewrites it)"
            );
            eprintln!("  nucleo    build the NUCLEO-F446RE images (boards/nucleo-f446re) and check their sizes");
            eprintln!(
                "  budget    instruction counts per step under QEMU -icount: boards/mps2-an386/BUDGET.md, the guide's table"
            );
            eprintln!("            (--only b3,b2: just those scenarios, printed, nothing written)");
            eprintln!("  setup     install the Debian cross toolchain pieces, QEMU, a font and chromium (needs root)");
            eprintln!("  fuzz      the fuzz targets: --runs N (default 200000) or --seconds S, --seed K (default 1)");
            eprintln!("  python    the Python package (python/): fmt, clippy, its wheel built and installed, pytest");
            eprintln!("  layout    no source file over 600 lines, no import cycle between a crate's modules");
            eprintln!("            (beyond the known ones in xtask/layout-known.txt, which may only shrink)");
            eprintln!("  book      build the user guide (book/, installing mdBook if missing) and check its links");
            exit(2);
        }
    };
    if let Err(e) = result {
        eprintln!("xtask: {e}");
        exit(1);
    }
}

pub(crate) type Result<T = ()> = std::result::Result<T, String>;

pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map(Path::to_path_buf).unwrap_or_else(|| PathBuf::from("."))
}

pub(crate) fn cargo() -> Command {
    let mut c = Command::new(env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(root());
    c
}

pub(crate) fn run(step: &str, mut c: Command) -> Result {
    eprintln!("\n==> {step}");
    let status = c.status().map_err(|e| format!("{step}: cannot start: {e}"))?;
    if status.success() {
        Ok(())
    } else {
        Err(format!("{step} failed ({status})"))
    }
}

fn ci() -> Result {
    setup_if_possible();
    let mut fmt = cargo();
    fmt.args(["fmt", "--all", "--", "--check"]);
    run("cargo fmt --check", fmt)?;
    let mut fmt = cargo();
    fmt.args(["fmt", "--all", "--manifest-path", "boards/mps2-an386/Cargo.toml", "--", "--check"]);
    run("cargo fmt --check (boards/mps2-an386)", fmt)?;
    let mut fmt = cargo();
    fmt.args(["fmt", "--all", "--manifest-path", "boards/nucleo-f446re/Cargo.toml", "--", "--check"]);
    run("cargo fmt --check (boards/nucleo-f446re)", fmt)?;
    eprintln!("\n==> cargo xtask layout");
    layout::check()?;
    book::build()?;
    let mut clippy = cargo();
    clippy.args(["clippy", "--workspace", "--all-targets", "--", "-D", "warnings"]);
    run("cargo clippy --all-targets -- -D warnings", clippy)?;
    // Every public item of the controllers documented (clippy above denies `missing_docs`), and no
    // broken intra-doc link.
    let mut doc = cargo();
    doc.env("RUSTDOCFLAGS", "-D rustdoc::broken_intra_doc_links -D missing_docs").args([
        "doc",
        "-p",
        "tacit-controllers",
        "--no-deps",
    ]);
    run("cargo doc -p tacit-controllers (missing docs, broken links)", doc)?;
    thumb()?;
    firmware(&Variant::BUILT)?;
    size::check(false)?;
    nucleo::build()?;
    let mut test = cargo();
    // The QEMU tests are #[ignore]d for a plain `cargo test` (they need the images and QEMU); here
    // both exist, so they run.
    test.args(["test", "--workspace", "--release", "--", "--include-ignored"]);
    // Under CI a test whose tool is missing (chromium, for the HTML player) fails instead of skipping.
    if env::var_os("CI").is_none() {
        test.env("CI", "true");
    }
    run("cargo test --workspace --release -- --include-ignored", test)?;
    // The second host, clients/python (written from docs/protocol.md alone): the test vectors, and the
    // follower image in QEMU checked byte for byte against `tacit replay`, which needs the binary.
    let mut build = cargo();
    build.args(["build", "--release", "-p", "tacit-sim"]);
    run("cargo build --release -p tacit-sim", build)?;
    slurm::array_job()?;
    python_client()?;
    mcap_readback()?;
    python_package()?;
    // The MuJoCo side of the report's comparison, 3 s of each file (the whole runs take about a minute).
    let mut mujoco = Command::new("python3");
    mujoco.current_dir(root()).args([
        "sims/mujoco/compare.py",
        "--seconds",
        "3",
        "--grid-starts",
        "1",
        "--grid-seconds",
        "1",
        "--grid-b2-shares",
        "0.7",
        "--grid-b2-masses",
        "4",
        "--grid-b2-stiffnesses",
        "20000",
        "--grid-b2-seconds",
        "1",
        "--out",
        "target/mujoco-ci",
    ]);
    run("python3 sims/mujoco/compare.py --seconds 3, grids of 1 start / 1 case of 1 s", mujoco)?;
    // The report as a user runs it, on the reduced grids: it fails if any claim in its table fails.
    let mut report = cargo();
    report.args(["run", "--release", "-p", "tacit-sim", "--", "report", "--quick", "--out", "target/report-ci"]);
    report.args(["--mujoco", "target/mujoco-ci"]);
    run("tacit report --quick --mujoco target/mujoco-ci", report)?;
    // A short fixed-seed fuzz pass over the frame codec, the endpoints and every controller.
    fuzz::fuzz(&["--runs".into(), "100000".into(), "--seed".into(), "1".into()])
}

/// `pip install` of `packages`, falling back to `--break-system-packages` as [`python_client`] does.
fn pip_install(packages: &[&str]) -> Result {
    let pip = |extra: &[&str]| {
        let mut c = Command::new("python3");
        c.current_dir(root()).args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"]).args(extra);
        c.args(packages);
        c
    };
    let step = format!("python3 -m pip install {}", packages.join(" "));
    if run(&step, pip(&[])).is_err() {
        run(&format!("{step} (--break-system-packages)"), pip(&["--break-system-packages"]))?;
    }
    Ok(())
}

/// The Python package (python/, its own cargo workspace): fmt and clippy, the wheel built by maturin
/// and installed, then its pytest suite (which compares `tacit check`'s messages with the binary's).
fn python_package() -> Result {
    pip_install(&["maturin>=1.9.4,<2", "numpy", "pytest", "matplotlib", "pandas", "pyarrow", "mujoco>=3.2,<4"])?;
    let manifest = "python/Cargo.toml";
    let mut fmt = cargo();
    fmt.args(["fmt", "--manifest-path", manifest, "--", "--check"]);
    run("cargo fmt --check (python)", fmt)?;
    // The workspace's target dir: the python crate's dependencies are the workspace's, already built.
    let target = root().join("target");
    let mut clippy = cargo();
    clippy.env("CARGO_TARGET_DIR", &target).args(["clippy", "--manifest-path", manifest, "--all-targets"]);
    clippy.args(["--", "-D", "warnings"]);
    run("cargo clippy (python) -- -D warnings", clippy)?;
    let wheels = target.join("wheels-python");
    let _ = std::fs::remove_dir_all(&wheels);
    let mut build = Command::new("python3");
    build.current_dir(root()).env("CARGO_TARGET_DIR", &target);
    build.args(["-m", "maturin", "build", "--release", "--quiet", "-m", manifest, "--out"]).arg(&wheels);
    run("maturin build --release -m python/Cargo.toml", build)?;
    let wheel = std::fs::read_dir(&wheels)
        .map_err(|e| format!("{}: {e}", wheels.display()))?
        .flatten()
        .map(|e| e.path())
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .ok_or_else(|| format!("maturin wrote no wheel into {}", wheels.display()))?;
    let wheel = wheel.to_string_lossy().into_owned();
    pip_install(&["--force-reinstall", "--no-deps", &wheel])?;
    let mut pytest = Command::new("python3");
    pytest.current_dir(root()).env("TACIT_BIN", target.join("release").join("tacit"));
    pytest.env("MPLBACKEND", "Agg").args(["-m", "pytest", "python/tests", "sims/mujoco/tests", "-q"]);
    run("python3 -m pytest python/tests sims/mujoco/tests -q", pytest)
}

/// `python3 -m pytest clients/python -q`, after installing pytest and pyserial (its serial
/// transport's test). Any non-zero exit fails, so pytest's 5 (no tests collected) does too.
fn python_client() -> Result {
    let pip = |extra: &[&str]| {
        let mut c = Command::new("python3");
        c.current_dir(root()).args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"]).args(extra);
        c.args(["pytest", "pyserial"]);
        c
    };
    if run("python3 -m pip install pytest pyserial", pip(&[])).is_err() {
        // A Debian python3 refuses to install next to its own packages (PEP 668) without this.
        run("python3 -m pip install --break-system-packages pytest pyserial", pip(&["--break-system-packages"]))?;
    }
    let mut pytest = Command::new("python3");
    pytest.current_dir(root()).args(["-m", "pytest", "clients/python", "-q"]);
    run("python3 -m pytest clients/python -q", pytest)
}

/// `python3 -m pytest tests/python -q`: `tacit run --mcap` read back with PyPI's `mcap` (installed
/// here with jsonschema, as [`python_client`] installs pytest), and `--trace-format both` read back
/// with pyarrow and pandas, each compared with trace.csv.
fn mcap_readback() -> Result {
    const PACKAGES: [&str; 6] = ["mcap", "jsonschema", "pytest", "numpy", "pandas", "pyarrow"];
    let pip = |extra: &[&str]| {
        let mut c = Command::new("python3");
        c.current_dir(root()).args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check"]).args(extra);
        c.args(PACKAGES);
        c
    };
    if run("python3 -m pip install mcap jsonschema pytest numpy pandas pyarrow", pip(&[])).is_err() {
        run(
            "python3 -m pip install --break-system-packages mcap jsonschema pytest numpy pandas pyarrow",
            pip(&["--break-system-packages"]),
        )?;
    }
    let mut pytest = Command::new("python3");
    pytest.current_dir(root()).args(["-m", "pytest", "tests/python", "-q"]);
    run("python3 -m pytest tests/python -q (trace.mcap and trace.parquet against trace.csv)", pytest)
}

fn has_rustup_target() -> bool {
    Command::new("rustup")
        .args(["target", "list", "--installed"])
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).lines().any(|l| l.trim() == TARGET))
        .unwrap_or(false)
}

fn deb_toolchain_ready() -> bool {
    Command::new("rustc")
        .args([&format!("+{DEB_TOOLCHAIN}"), "--version"])
        .output()
        .map(|o| o.status.success())
        .unwrap_or(false)
        && Path::new("/usr/lib/rustlib/src/rust/library/core").is_dir()
}

pub(crate) fn is_root() -> bool {
    Command::new("id").arg("-u").output().map(|o| String::from_utf8_lossy(&o.stdout).trim() == "0").unwrap_or(false)
}

fn font_present() -> bool {
    fn any_ttf(d: &Path, depth: u32) -> bool {
        let Ok(rd) = std::fs::read_dir(d) else { return false };
        rd.flatten().any(|e| {
            let p = e.path();
            p.extension().is_some_and(|x| x.eq_ignore_ascii_case("ttf"))
                || (depth > 0 && p.is_dir() && any_ttf(&p, depth - 1))
        })
    }
    any_ttf(Path::new("/usr/share/fonts"), 3)
}

fn python_has_pip() -> bool {
    Command::new("python3").args(["-m", "pip", "--version"]).output().is_ok_and(|o| o.status.success())
}

fn on_path(bin: &str) -> bool {
    env::var_os("PATH").is_some_and(|p| env::split_paths(&p).any(|d| d.join(bin).is_file()))
}

/// Installs what is missing, when this is a Debian machine and we are root; otherwise says what to do.
fn setup_if_possible() {
    if let Err(e) = setup() {
        eprintln!("xtask: setup incomplete: {e}");
    }
}

fn setup() -> Result {
    let mut missing: Vec<&str> = Vec::new();
    if !has_rustup_target() && !deb_toolchain_ready() {
        missing.extend(DEB_PACKAGES);
    }
    if !font_present() {
        missing.push(FONT_PACKAGE);
    }
    if !on_path("qemu-system-arm") {
        missing.push(QEMU_PACKAGE);
    }
    if !python_has_pip() {
        missing.push(PIP_PACKAGE);
    }
    // GNU parallel: the guide's sharded-sweep example, which a test runs.
    if !on_path("parallel") {
        missing.push("parallel");
    }
    if !on_path("chromium") {
        missing.push(CHROMIUM_PACKAGE);
    }
    if !missing.is_empty() {
        if !is_root() || !Path::new("/usr/bin/apt-get").exists() {
            return Err(format!(
                "missing {}; install them (e.g. `sudo apt-get install {}`) or `rustup target add {TARGET}`",
                missing.join(", "),
                missing.join(" ")
            ));
        }
        let mut update = Command::new("apt-get");
        update.args(["update", "-qq"]);
        run("apt-get update", update)?;
        let mut install = Command::new("apt-get");
        install.env("DEBIAN_FRONTEND", "noninteractive").args(["install", "-y", "-qq"]).args(&missing);
        run(&format!("apt-get install {}", missing.join(" ")), install)?;
    }
    if !has_rustup_target() && !deb_toolchain_ready() && Path::new("/usr/bin/rustc").exists() {
        let mut link = Command::new("rustup");
        link.args(["toolchain", "link", DEB_TOOLCHAIN, "/usr"]);
        run("rustup toolchain link deb-web /usr", link)?;
    }
    Ok(())
}

/// Which way this machine builds for the Cortex-M4F.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Toolchain {
    /// `rustup target add thumbv7em-none-eabihf`: prebuilt `core`, rust-lld.
    Rustup,
    /// Debian's rustc-web 1.96 with its library source: `core` built from source, ld.lld.
    Debian,
}

pub(crate) fn toolchain() -> Result<Toolchain> {
    if has_rustup_target() {
        return Ok(Toolchain::Rustup);
    }
    if !deb_toolchain_ready() {
        setup()?;
    }
    if deb_toolchain_ready() {
        Ok(Toolchain::Debian)
    } else {
        Err(format!(
            "no {TARGET} toolchain: `rustup target add {TARGET}`, or install Debian's {} and run \
             `rustup toolchain link {DEB_TOOLCHAIN} /usr`",
            DEB_PACKAGES.join(" ")
        ))
    }
}

/// `cargo build --release --target thumbv7em-none-eabihf` in `dir`, the way `tc` needs it.
pub(crate) fn cross_build(dir: &Path, tc: Toolchain, target_dir: &Path) -> Command {
    let mut c = Command::new("cargo");
    c.current_dir(dir).env_remove("RUSTUP_TOOLCHAIN").env_remove("CARGO").env_remove("RUSTC");
    match tc {
        Toolchain::Rustup => {
            c.args(["build", "--release", "--target", TARGET]);
        }
        Toolchain::Debian => {
            // Only `core` (and compiler_builtins with its mem functions) is built: an `alloc`
            // anywhere in the crate graph would fail to build here.
            c.env("RUSTC_BOOTSTRAP", "1")
                .env("CARGO_TARGET_THUMBV7EM_NONE_EABIHF_LINKER", "ld.lld")
                .args([&format!("+{DEB_TOOLCHAIN}"), "build", "--release", "--target", TARGET])
                .args(["-Zbuild-std=core", "-Zbuild-std-features=compiler-builtins-mem"]);
        }
    }
    c.arg("--target-dir").arg(target_dir);
    c
}

/// Builds the controllers for the Cortex-M4F with whichever toolchain this machine has.
fn thumb() -> Result {
    let tc = toolchain()?;
    let target_dir = root().join("target/thumb");
    run(
        &format!("tacit-controllers for {TARGET} ({tc:?} toolchain)"),
        cross_build(&root().join("controllers"), tc, &target_dir),
    )?;
    let lib = target_dir.join(TARGET).join("release/libtacit_controllers.rlib");
    if !lib.is_file() {
        return Err(format!("build reported success but {} is missing", lib.display()));
    }
    eprintln!("built {}", lib.display());
    Ok(())
}

/// The firmware builds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Variant {
    /// The images `--link qemu` runs.
    Release,
    /// Per-tick instruction counts over semihosting.
    Bench,
    /// Logs as defmt frames.
    Defmt,
    /// The images, and the timer-driven `leader-timer` and `follower-timer` (RTIC 2).
    Timer,
    /// The timer-driven images with the bench counts (`cargo xtask budget` only).
    TimerBench,
    /// The lockstep images for QEMU's `ast1030-evb` (16550 UART with a FIFO): PIL at speed.
    Ast1030,
    /// The lockstep `mps2-an386` images with the link over semihosting: PIL at speed.
    Semihosting,
}

impl Variant {
    /// What `cargo xtask firmware` (and so CI) builds; `TimerBench` is built by the budget only.
    const BUILT: [Variant; 6] =
        [Variant::Release, Variant::Bench, Variant::Defmt, Variant::Timer, Variant::Ast1030, Variant::Semihosting];

    fn target_dir(self) -> PathBuf {
        let fw = root().join("boards/mps2-an386/target");
        match self {
            Variant::Release => fw,
            Variant::Bench => fw.join("bench"),
            Variant::Defmt => fw.join("defmt"),
            Variant::Timer => fw.join("timer"),
            Variant::TimerBench => fw.join("timer-bench"),
            Variant::Ast1030 => fw.join("ast1030"),
            Variant::Semihosting => fw.join("semihosting"),
        }
    }

    /// Where this variant's `leader` and `follower` ELF files land.
    pub(crate) fn image_dir(self) -> PathBuf {
        self.target_dir().join(TARGET).join("release")
    }

    /// Where cargo builds it. The variants whose flags are the same share one folder, so that `core`
    /// (built from source here), nalgebra and the controllers build once for all of them, and their
    /// images are copied to [`Variant::image_dir`]; defmt's linker flag would rebuild every crate, so
    /// it keeps a folder of its own.
    fn build_dir(self) -> PathBuf {
        match self {
            Variant::Defmt => self.target_dir(),
            _ => root().join("boards/mps2-an386/target/build"),
        }
    }
}

/// Builds the firmware images.
pub(crate) fn firmware(variants: &[Variant]) -> Result {
    let tc = toolchain()?;
    for &v in variants {
        let timer = matches!(v, Variant::Timer | Variant::TimerBench);
        let timer_images = if timer { &["leader-timer", "follower-timer"][..] } else { &[] };
        let images: Vec<&str> = size::IMAGES.iter().copied().chain(timer_images.iter().copied()).collect();
        let built = v.build_dir().join(TARGET).join("release");
        if v.build_dir() != v.target_dir() {
            // An image left by another variant must not pass for this one's: cargo links again
            // what is missing.
            for img in &images {
                let _ = std::fs::remove_file(built.join(img));
            }
        }
        let mut c = cross_build(&root().join("boards/mps2-an386"), tc, &v.build_dir());
        match v {
            Variant::Release => {}
            Variant::Bench => {
                c.args(["--features", "bench"]);
            }
            Variant::Timer => {
                c.args(["--features", "timer"]);
            }
            Variant::TimerBench => {
                c.args(["--features", "timer bench"]);
            }
            Variant::Ast1030 => {
                c.args(["--features", "ast1030"]);
            }
            Variant::Semihosting => {
                c.args(["--features", "semihosting-link"]);
            }
            Variant::Defmt => {
                c.args(["--features", "defmt"]);
                // Merged with .cargo/config.toml's `-Tlink.x`.
                c.env("CARGO_TARGET_THUMBV7EM_NONE_EABIHF_RUSTFLAGS", "-C link-arg=-Tdefmt.x");
                // defmt compiles out every level below DEFMT_LOG (default: error only); the
                // session's lines are info.
                c.env("DEFMT_LOG", std::env::var("DEFMT_LOG").unwrap_or_else(|_| "info".into()));
            }
        }
        run(&format!("firmware images, {v:?} ({tc:?} toolchain)"), c)?;
        std::fs::create_dir_all(v.image_dir()).map_err(|e| format!("{}: {e}", v.image_dir().display()))?;
        for img in &images {
            let (from, to) = (built.join(img), v.image_dir().join(img));
            if !from.is_file() {
                return Err(format!("build reported success but {} is missing", from.display()));
            }
            if from != to {
                // Written beside, then renamed: a reader never sees half an image.
                let part = to.with_extension("part");
                std::fs::copy(&from, &part)
                    .and_then(|_| std::fs::rename(&part, &to))
                    .map_err(|e| format!("{} -> {}: {e}", from.display(), to.display()))?;
            }
        }
        eprintln!("images in {}", v.image_dir().display());
    }
    Ok(())
}
