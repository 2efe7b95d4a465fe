//! `--link qemu`: each robot is its firmware image in its own `qemu-system-arm` (mps2-an386, or
//! ast1030-evb), its UART connected to the simulator through a Unix-domain socket chardev (a socket
//! file in the temporary directory, removed once QEMU has connected); semihosting carries the
//! firmware's log. With [`Channel::Semihosting`] the frames go over semihosting too: QEMU's
//! standard input is one end of a socket pair, which the image opens as the console and reads and
//! writes a chunk at a time. The simulator runs the same lockstep tick as over the other links.
//!
//! No QEMU outlives the simulator:
//! - a QEMU is killed when its link is dropped (on success and on every error path);
//! - SIGINT, SIGTERM and SIGHUP are caught (from the first QEMU started on): the handler kills every
//!   QEMU still registered, prints `interrupted: QEMU processes stopped` and exits with 128 + the
//!   signal's number (130, 143, 129);
//! - on Linux each QEMU gets a parent-death signal (`PR_SET_PDEATHSIG`, SIGKILL), so it dies with
//!   the simulator even when that is killed with SIGKILL. The kernel sends it when the *thread*
//!   that started QEMU ends, so a link must be used on (or within the life of) the thread that made it;
//! - each QEMU runs in its own process group, so a terminal's Ctrl-C reaches the simulator only,
//!   which then stops the emulators itself (instead of racing them to exit).
//!
//! When a QEMU exits or its UART closes, the link's error says so, with QEMU's exit status and what
//! it printed on stderr (its reason). A QEMU that fails to start leaves no empty log behind.

use crate::link::{Framed, LinkError};
use embedded_io_adapters::std::FromStd;
use std::io::Read as _;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::{Arc, Mutex, Once};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// The emulated board the images are built for. Both are QEMU's Cortex-M4 model (with its FPU), so
/// an image's commands are the same bit for bit on either; they differ in the UART.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Machine {
    /// `mps2-an386`: the CMSDK UART, one byte at a time (each a hand-over between QEMU's I/O and
    /// vCPU threads). The budget's board: SysTick counts instructions, the CMSDK watchdog runs.
    #[default]
    Mps2An386,
    /// `ast1030-evb`: a 16550 whose 16-byte receive FIFO takes up to 14 bytes per hand-over, run
    /// under `-icount shift=4,sleep=off` so that an idle core warps through the FIFO's timeout.
    /// PIL at speed: no watchdog, SysTick stopped (the images from `cargo xtask firmware`'s
    /// `ast1030` variant).
    Ast1030Evb,
}

impl Machine {
    /// QEMU's name for the board.
    pub fn qemu_name(self) -> &'static str {
        match self {
            Machine::Mps2An386 => "mps2-an386",
            Machine::Ast1030Evb => "ast1030-evb",
        }
    }

    /// The `-icount` shift used when none is asked for.
    pub fn default_icount_shift(self) -> Option<u32> {
        match self {
            Machine::Mps2An386 => None,
            Machine::Ast1030Evb => Some(4),
        }
    }
}

/// How the frames reach the image.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Channel {
    /// The board's UART, through a Unix-domain socket chardev: what a robot has.
    #[default]
    Uart,
    /// Semihosting (`mps2-an386` only, the images of `cargo xtask firmware`'s `semihosting`
    /// variant): QEMU's standard input is one end of a Unix socket pair, which the image opens as
    /// the semihosting console and reads and writes a whole chunk per call; the vCPU waits for a
    /// frame inside QEMU's host `read`, with no hand-over between QEMU's threads. PIL at speed on
    /// the budget's board; a debug probe's semihosting halts the core on every call, so a robot
    /// cannot use it.
    Semihosting,
}

/// Where the images and QEMU are, and how to run them.
#[derive(Clone, Debug)]
pub struct QemuOptions {
    /// The emulator binary.
    pub qemu: PathBuf,
    /// The board the images are built for.
    pub machine: Machine,
    /// How the frames reach the image (the images must be built for it).
    pub channel: Channel,
    /// Directory holding the `leader` and `follower` ELF images.
    pub images: PathBuf,
    /// `-icount shift=N`: deterministic virtual time (instruction counting); `None` runs free, or
    /// with the machine's [`Machine::default_icount_shift`].
    pub icount_shift: Option<u32>,
    /// Directory for each robot's semihosting log, named after its image (`leader.log`, `manip-follower.log`); `None` discards it.
    pub log_dir: Option<PathBuf>,
    /// The log's file name without `.log`, when the image's name would not be unique (two followers
    /// on the same image); `None` names it after the image.
    pub log_name: Option<String>,
    /// How long to wait for QEMU to connect, and for any one reply.
    pub timeout: Duration,
    /// Pin each QEMU (all its threads) to one CPU, the robots taking the allowed CPUs in turn (on
    /// Linux, with at least two allowed). QEMU's UART passes a byte at a time, each a hand-over
    /// between its I/O thread and its vCPU thread; on one CPU that is a plain switch, across two a
    /// cross-CPU wake-up, which on this machine made a lockstep tick about twice as slow.
    pub pin_cpus: bool,
}

impl Default for QemuOptions {
    fn default() -> Self {
        QemuOptions {
            qemu: PathBuf::from("qemu-system-arm"),
            machine: Machine::Mps2An386,
            channel: Channel::Uart,
            images: default_image_dir(),
            icount_shift: None,
            log_dir: None,
            log_name: None,
            timeout: Duration::from_secs(20),
            pin_cpus: true,
        }
    }
}

/// Where `cargo xtask firmware` puts the images in a source checkout (or `$TACIT_FIRMWARE_DIR`).
pub fn default_image_dir() -> PathBuf {
    match std::env::var_os("TACIT_FIRMWARE_DIR") {
        Some(d) => PathBuf::from(d),
        None => checkout_firmware_target().join("thumbv7em-none-eabihf/release"),
    }
}

/// Where `cargo xtask firmware` puts the `mps2-an386` images with the semihosting link.
pub fn default_semihosting_image_dir() -> PathBuf {
    checkout_firmware_target().join("semihosting/thumbv7em-none-eabihf/release")
}

/// Where `cargo xtask firmware` puts the `ast1030-evb` images in a source checkout.
pub fn default_ast1030_image_dir() -> PathBuf {
    checkout_firmware_target().join("ast1030/thumbv7em-none-eabihf/release")
}

/// Where `cargo xtask firmware` puts the images for `machine` and `channel` (the plain
/// `mps2-an386` UART images: [`default_image_dir`], which honours `$TACIT_FIRMWARE_DIR`).
pub fn image_dir_for(machine: Machine, channel: Channel) -> PathBuf {
    match (machine, channel) {
        (Machine::Mps2An386, Channel::Uart) => default_image_dir(),
        (Machine::Mps2An386, Channel::Semihosting) => default_semihosting_image_dir(),
        (Machine::Ast1030Evb, _) => default_ast1030_image_dir(),
    }
}

fn checkout_firmware_target() -> PathBuf {
    crate::input::checkout_dir().unwrap_or_else(|| PathBuf::from(".")).join("boards/mps2-an386/target")
}

/// The QEMUs running now, by pid (0: a free slot). The signal handler reads it, so it is a fixed
/// array of atomics rather than a locked `Vec`: a handler must not take a lock.
static CHILDREN: [AtomicI32; 64] = [const { AtomicI32::new(0) }; 64];
static HANDLER: Once = Once::new();
/// The signal caught (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// True once SIGINT, SIGTERM or SIGHUP has been caught. Killing QEMU makes the run's link fail, so
/// the main thread may reach its error path before the handler exits: it checks this to exit as
/// interrupted too, with [`interrupt_exit_code`].
pub fn interrupted() -> bool {
    SIGNAL.load(Ordering::SeqCst) != 0
}

/// The exit code for the signal caught: 128 + its number (SIGINT 130, SIGTERM 143, SIGHUP 129);
/// 130 if none was.
pub fn interrupt_exit_code() -> u8 {
    match SIGNAL.load(Ordering::SeqCst) {
        s @ 1..=127 => 128 + s as u8,
        _ => 130,
    }
}

fn register(pid: u32) {
    let Ok(pid) = i32::try_from(pid) else { return };
    // With every slot taken the QEMU still dies with us through its parent-death signal.
    let _ = CHILDREN.iter().find(|slot| slot.compare_exchange(0, pid, Ordering::SeqCst, Ordering::SeqCst).is_ok());
}

fn unregister(pid: u32) {
    let Ok(pid) = i32::try_from(pid) else { return };
    for slot in &CHILDREN {
        let _ = slot.compare_exchange(pid, 0, Ordering::SeqCst, Ordering::SeqCst);
    }
}

/// SIGINT, SIGTERM, SIGHUP: kill every registered QEMU, say so, exit 128 + the signal's number.
/// Only async-signal-safe calls (atomics, kill, write, _exit).
extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::SeqCst);
    for slot in &CHILDREN {
        let pid = slot.load(Ordering::SeqCst);
        if pid > 0 {
            // SAFETY: kill(2) is async-signal-safe; `pid` is a QEMU we started and have not reaped
            // (a QemuProcess unregisters its pid before it waits for it).
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
    let msg = b"\ninterrupted: QEMU processes stopped\n";
    // SAFETY: write(2) and _exit(2) are async-signal-safe; `msg` is a valid buffer of that length.
    unsafe {
        libc::write(libc::STDERR_FILENO, msg.as_ptr().cast(), msg.len());
        libc::_exit(128 + sig);
    }
}

/// For a program that handles SIGINT, SIGTERM and SIGHUP itself (the `tacit` CLI, which also
/// cleans up its output folders): this module then installs no handler of its own, and the
/// program calls [`stop_all`] when a signal comes.
pub fn handle_signals_elsewhere() {
    HANDLER.call_once(|| {});
}

/// Kills every QEMU still running (SIGKILL) and records `sig` as caught ([`interrupted`]).
pub fn stop_all(sig: i32) {
    SIGNAL.store(sig, Ordering::SeqCst);
    for slot in &CHILDREN {
        let pid = slot.swap(0, Ordering::SeqCst);
        if pid > 0 {
            // SAFETY: kill(2) on a QEMU we started and have not reaped (a QemuProcess unregisters
            // its pid before it waits for it).
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
}

/// Installs (once) the handler for SIGINT, SIGTERM and SIGHUP.
fn install_interrupt_handler() {
    HANDLER.call_once(|| {
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction is a valid value (empty mask, no flags) to fill in;
            // `on_signal` has the signature of a plain handler and only makes async-signal-safe
            // calls. A signal whose disposition is SIG_IGN (nohup) is left ignored.
            unsafe {
                let mut old: libc::sigaction = std::mem::zeroed();
                if libc::sigaction(sig, std::ptr::null(), &mut old) == 0 && old.sa_sigaction == libc::SIG_IGN {
                    continue;
                }
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
                libc::sigemptyset(&mut sa.sa_mask);
                libc::sigaction(sig, &sa, std::ptr::null_mut());
            }
        }
    });
}

/// The next QEMU's CPU, when QEMUs are pinned: the allowed CPUs in turn, over every QEMU this
/// process starts. `None` with fewer than two allowed (nothing to choose) or off Linux.
#[cfg(target_os = "linux")]
fn next_cpu() -> Option<libc::cpu_set_t> {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    // SAFETY: a zeroed cpu_set_t is an empty set; sched_getaffinity fills at most its size; the
    // CPU_* helpers only touch the set passed to them, with indices below CPU_SETSIZE.
    unsafe {
        let mut allowed: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut allowed) != 0 {
            return None;
        }
        let cpus: Vec<usize> = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &allowed)).collect();
        if cpus.len() < 2 {
            return None;
        }
        let cpu = cpus[NEXT.fetch_add(1, Ordering::Relaxed) % cpus.len()];
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        Some(set)
    }
}

/// Makes `cmd`'s process die with this one and keeps it out of the terminal's signals; with `pin`,
/// runs it on one CPU ([`QemuOptions::pin_cpus`]).
fn tie_to_parent(cmd: &mut Command, pin: bool) {
    use std::os::unix::process::CommandExt;
    // Its own process group: a terminal's Ctrl-C reaches tacit only, which stops QEMU itself.
    cmd.process_group(0);
    #[cfg(not(target_os = "linux"))]
    let _ = pin;
    #[cfg(target_os = "linux")]
    {
        let parent = std::process::id() as libc::pid_t;
        let cpu = if pin { next_cpu() } else { None };
        // SAFETY: the closure runs in the forked child before exec and only makes async-signal-safe
        // calls (prctl, getppid, sched_setaffinity), allocating nothing.
        unsafe {
            cmd.pre_exec(move || {
                if let Some(set) = &cpu {
                    // Best effort: a refused pinning leaves QEMU where the scheduler puts it.
                    let _ = libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set);
                }
                // SIGKILL when the thread that forked us ends (with its process, on SIGKILL too).
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The parent may have died before the prctl: then nobody would send the signal.
                if libc::getppid() != parent {
                    return Err(std::io::Error::other("the simulator exited while QEMU was starting"));
                }
                Ok(())
            });
        }
    }
}

/// What QEMU printed on stderr, collected by a thread (so a chatty QEMU never blocks on a full pipe).
#[derive(Debug)]
struct Stderr {
    text: Arc<Mutex<Vec<u8>>>,
    reader: Option<JoinHandle<()>>,
}

/// At most this much of QEMU's stderr is kept (the end of it, where its reason is).
const STDERR_KEPT: usize = 16 * 1024;

impl Stderr {
    fn collect(child: &mut Child) -> Stderr {
        let text = Arc::new(Mutex::new(Vec::new()));
        let reader = child.stderr.take().and_then(|mut pipe| {
            let sink = Arc::clone(&text);
            std::thread::Builder::new()
                .name("qemu-stderr".into())
                .spawn(move || {
                    let mut buf = [0u8; 4096];
                    while let Ok(n @ 1..) = pipe.read(&mut buf) {
                        if let Ok(mut t) = sink.lock() {
                            t.extend_from_slice(&buf[..n]);
                            if t.len() > STDERR_KEPT {
                                let cut = t.len() - STDERR_KEPT;
                                t.drain(..cut);
                            }
                        }
                    }
                })
                .ok()
        });
        Stderr { text, reader }
    }

    /// The text so far; once QEMU has exited, waits (briefly) for the rest of it.
    fn text(&mut self, exited: bool) -> String {
        if exited {
            if let Some(r) = self.reader.take() {
                let start = Instant::now();
                while !r.is_finished() && start.elapsed() < Duration::from_secs(1) {
                    std::thread::sleep(Duration::from_millis(5));
                }
                if r.is_finished() {
                    let _ = r.join();
                }
            }
        }
        let t = self.text.lock().map(|t| String::from_utf8_lossy(&t).into_owned()).unwrap_or_default();
        t.trim().to_string()
    }
}

/// One running QEMU, killed when dropped.
#[derive(Debug)]
pub struct QemuProcess {
    child: Child,
    robot: &'static str,
    stderr: Stderr,
    /// Its semihosting log, if it has one.
    log: Option<PathBuf>,
}

impl QemuProcess {
    /// Why the link failed, as far as QEMU can tell: its exit status (waiting up to `grace` for it
    /// to exit: the UART closes just before the process ends) and its stderr.
    fn reason(&mut self, grace: Duration) -> String {
        let start = Instant::now();
        let status = loop {
            match self.child.try_wait() {
                Ok(Some(s)) => break Some(s),
                Ok(None) if start.elapsed() < grace => std::thread::sleep(Duration::from_millis(5)),
                _ => break None,
            }
        };
        let said = self.stderr.text(status.is_some());
        let said = if said.is_empty() { String::new() } else { format!("; its stderr: {said}") };
        match status {
            Some(s) => {
                let last = self.log.as_deref().and_then(last_log_line);
                let last = last.map(|l| format!("; the image's log ends {l:?}")).unwrap_or_default();
                format!("QEMU exited ({s}){said}{last}")
            }
            None => format!("QEMU is still running{said}"),
        }
    }
}

/// The last line of a text log (an image's own reason for stopping), if it is printable text; a
/// defmt log is binary and gives `None`.
fn last_log_line(log: &Path) -> Option<String> {
    let text = String::from_utf8(std::fs::read(log).ok()?).ok()?;
    let line = text.lines().rev().find(|l| !l.trim().is_empty())?.trim();
    (!line.chars().any(char::is_control)).then(|| line.chars().take(200).collect())
}

impl Drop for QemuProcess {
    fn drop(&mut self) {
        // Unregistered first, so the signal handler never kills a pid that has been reaped (and
        // perhaps reused); the parent-death signal still covers the moments in between.
        unregister(self.child.id());
        let _ = self.child.kill();
        let _ = self.child.wait();
        // The firmware's first act is its banner: an empty log means it never ran (QEMU refused
        // its options, or was stopped before it booted), and it is not left behind.
        discard_empty_log(self.log.as_deref());
    }
}

/// An I/O error on a robot's UART, with QEMU's side of the story. Its `Debug` is its message, as the
/// link prints errors with `{:?}`.
pub struct QemuIoError {
    kind: embedded_io::ErrorKind,
    message: String,
}

impl std::fmt::Debug for QemuIoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::fmt::Display for QemuIoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for QemuIoError {}

impl embedded_io::Error for QemuIoError {
    fn kind(&self) -> embedded_io::ErrorKind {
        self.kind
    }
}

/// A robot's UART as a byte stream, with the QEMU that owns it.
pub struct QemuTransport {
    io: FromStd<UnixStream>,
    process: QemuProcess,
    timeout: Duration,
    channel: Channel,
}

impl std::fmt::Debug for QemuTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QemuTransport").field("process", &self.process).finish_non_exhaustive()
    }
}

impl QemuTransport {
    /// The raw stream to the robot's UART (tests use it to send bad bytes).
    pub fn stream(&mut self) -> &mut UnixStream {
        self.io.inner_mut()
    }

    /// The robot this is.
    pub fn robot(&self) -> &'static str {
        self.process.robot
    }

    /// `what` went wrong on the UART; adds what QEMU says.
    fn failure(&mut self, kind: embedded_io::ErrorKind, what: String) -> QemuIoError {
        let grace = if kind == embedded_io::ErrorKind::TimedOut { Duration::ZERO } else { Duration::from_secs(2) };
        QemuIoError { kind, message: format!("{what}; {}", self.process.reason(grace)) }
    }

    fn io_failure(&mut self, e: std::io::Error) -> QemuIoError {
        match e.kind() {
            std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut => {
                let what = match self.channel {
                    Channel::Uart => format!("no reply within {:?}", self.timeout),
                    // A UART image never reads the semihosting console: say where the right ones are.
                    Channel::Semihosting => format!(
                        "no reply within {:?} over the semihosting channel (an image built for the UART never \
                         answers there; `cargo xtask firmware` puts the semihosting images in {})",
                        self.timeout,
                        default_semihosting_image_dir().display()
                    ),
                };
                self.failure(embedded_io::ErrorKind::TimedOut, what)
            }
            _ => {
                let kind = embedded_io::Error::kind(&e);
                self.failure(kind, format!("UART I/O failed: {e}"))
            }
        }
    }
}

impl embedded_io::ErrorType for QemuTransport {
    type Error = QemuIoError;
}

impl embedded_io::Read for QemuTransport {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, QemuIoError> {
        match self.io.read(buf) {
            // End of stream: QEMU closed the UART, so it is exiting; say why.
            Ok(0) if !buf.is_empty() => Err(self.failure(embedded_io::ErrorKind::BrokenPipe, "the UART closed".into())),
            Ok(n) => Ok(n),
            Err(e) => Err(self.io_failure(e)),
        }
    }
}

impl embedded_io::Write for QemuTransport {
    fn write(&mut self, buf: &[u8]) -> Result<usize, QemuIoError> {
        self.io.write(buf).map_err(|e| self.io_failure(e))
    }
    fn flush(&mut self) -> Result<(), QemuIoError> {
        self.io.flush().map_err(|e| self.io_failure(e))
    }
}

/// The image for `robot` ("leader" or "follower"), or an error saying how to build it.
pub fn image_path(opts: &QemuOptions, robot: &'static str) -> Result<PathBuf, LinkError> {
    let p = opts.images.join(robot);
    if p.is_file() {
        Ok(p)
    } else {
        Err(LinkError::Qemu {
            robot,
            detail: format!(
                "firmware image {} not found; build the images with `cargo xtask firmware` (or point --images / \
                 TACIT_FIRMWARE_DIR at them)",
                p.display()
            ),
        })
    }
}

/// Removes the log `spawn` created for a QEMU that never got going, if nothing was written to it.
fn discard_empty_log(log: Option<&Path>) {
    if let Some(p) = log {
        if std::fs::metadata(p).is_ok_and(|m| m.len() == 0) {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// The listening end of a robot's UART: a Unix-domain socket, non-blocking, whose file is removed
/// when this is dropped (once QEMU has connected, or on failure). A Unix socket rather than TCP on
/// 127.0.0.1: QEMU's UART model passes one byte per write, and a byte costs less on it.
struct SocketFile {
    listener: UnixListener,
    path: PathBuf,
}

impl SocketFile {
    fn new(robot: &str) -> std::io::Result<SocketFile> {
        static NEXT: std::sync::atomic::AtomicU32 = std::sync::atomic::AtomicU32::new(0);
        let n = NEXT.fetch_add(1, Ordering::Relaxed);
        // Short: a socket's path is limited to 107 bytes. `robot` is an image name (letters, '-').
        let name = format!("tacit-{}-{n}-{robot}.sock", std::process::id());
        let path = std::env::temp_dir().join(name);
        let _ = std::fs::remove_file(&path);
        let listener = UnixListener::bind(&path)?;
        let socket = SocketFile { listener, path };
        socket.listener.set_nonblocking(true)?;
        Ok(socket)
    }

    /// QEMU's `-chardev` for it. A `,` in the path would end the option; QEMU doubles it to escape.
    fn chardev(&self) -> String {
        format!("socket,id=u0,path={},server=off", self.path.display().to_string().replace(',', ",,"))
    }
}

impl Drop for SocketFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Our end of a robot's link while QEMU starts.
enum End {
    /// The UART's socket, until QEMU connects to it.
    Listening(SocketFile),
    /// Our end of the semihosting channel's socket pair (QEMU's standard input is the other).
    Paired(UnixStream),
}

/// Boots `robot`'s image in QEMU and connects to its UART. On failure it leaves no empty log (nor a
/// log directory it made and left empty) behind.
pub fn spawn(opts: &QemuOptions, robot: &'static str) -> Result<QemuTransport, LinkError> {
    let made_dir = opts.log_dir.as_ref().filter(|d| !d.exists());
    let mut log = None;
    let r = start(opts, robot, &mut log);
    if r.is_err() {
        discard_empty_log(log.as_deref());
        if let Some(d) = made_dir {
            // Only an empty directory is removed.
            let _ = std::fs::remove_dir(d);
        }
    }
    r
}

fn start(opts: &QemuOptions, robot: &'static str, log: &mut Option<PathBuf>) -> Result<QemuTransport, LinkError> {
    let err = |detail: String| LinkError::Qemu { robot, detail };
    if opts.channel == Channel::Semihosting && opts.machine != Machine::Mps2An386 {
        return Err(err(format!(
            "the semihosting channel's images are built for mps2-an386, not {}",
            opts.machine.qemu_name()
        )));
    }
    let image = image_path(opts, robot)?;
    install_interrupt_handler();
    let mut cmd = Command::new(&opts.qemu);
    cmd.args(["-cpu", "cortex-m4", "-machine", opts.machine.qemu_name(), "-display", "none", "-monitor", "none"])
        .args(["-semihosting-config", "enable=on,target=native"])
        .stderr(Stdio::piped());
    // The UART's listening socket (until QEMU connects), or our end of the semihosting pair.
    let end = match opts.channel {
        Channel::Uart => {
            let socket = SocketFile::new(robot).map_err(|e| err(format!("cannot listen on a Unix socket: {e}")))?;
            cmd.arg("-chardev").arg(socket.chardev()).args(["-serial", "chardev:u0"]).stdin(Stdio::null());
            End::Listening(socket)
        }
        Channel::Semihosting => {
            let (ours, theirs) = UnixStream::pair().map_err(|e| err(format!("cannot make a socket pair: {e}")))?;
            cmd.args(["-serial", "null"]).stdin(Stdio::from(std::os::fd::OwnedFd::from(theirs)));
            End::Paired(ours)
        }
    };
    cmd.arg("-kernel").arg(&image);
    if let Some(n) = opts.icount_shift.or(opts.machine.default_icount_shift()) {
        cmd.arg("-icount").arg(format!("shift={n},align=off,sleep=off"));
    }
    tie_to_parent(&mut cmd, opts.pin_cpus);
    match &opts.log_dir {
        Some(dir) => {
            std::fs::create_dir_all(dir).map_err(|e| err(format!("cannot create {}: {e}", dir.display())))?;
            let p = dir.join(format!("{}.log", opts.log_name.as_deref().unwrap_or(robot)));
            let f = std::fs::File::create(&p).map_err(|e| err(format!("cannot create {}: {e}", p.display())))?;
            *log = Some(p);
            cmd.stdout(f);
        }
        None => {
            cmd.stdout(Stdio::null());
        }
    }
    let mut child = cmd.spawn().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            err(format!(
                "`{}` not found; install QEMU for Arm (Debian: `apt-get install qemu-system-arm`, or `cargo xtask setup`)",
                opts.qemu.display()
            ))
        } else {
            err(format!("cannot start {}: {e}", opts.qemu.display()))
        }
    })?;
    // `cmd` still holds our copy of QEMU's end of the semihosting pair: close it, so that QEMU's
    // exit ends the stream (a read sees it) instead of leaving it open.
    drop(cmd);
    register(child.id());
    let stderr = Stderr::collect(&mut child);
    let mut process = QemuProcess { child, robot, stderr, log: log.clone() };
    let stream = match end {
        End::Paired(ours) => ours,
        End::Listening(socket) => {
            let start = Instant::now();
            let stream = loop {
                match socket.listener.accept() {
                    Ok((s, _)) => break s,
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        if let Ok(Some(_)) = process.child.try_wait() {
                            return Err(err(format!("{} before connecting", process.reason(Duration::ZERO))));
                        }
                        if start.elapsed() > opts.timeout {
                            let why = process.reason(Duration::ZERO);
                            return Err(err(format!("QEMU did not connect within {:?} ({why})", opts.timeout)));
                        }
                        std::thread::sleep(Duration::from_millis(2));
                    }
                    Err(e) => return Err(err(format!("accept failed: {e}"))),
                }
            };
            drop(socket);
            stream.set_nonblocking(false).map_err(|e| err(e.to_string()))?;
            stream
        }
    };
    stream.set_read_timeout(Some(opts.timeout)).map_err(|e| err(e.to_string()))?;
    Ok(QemuTransport { io: FromStd::new(stream), process, timeout: opts.timeout, channel: opts.channel })
}

/// A `qemu` link to `robot`'s firmware.
pub fn link<C>(opts: &QemuOptions, robot: &'static str) -> Result<Framed<C, QemuTransport>, LinkError> {
    Ok(Framed::new(spawn(opts, robot)?, robot))
}
