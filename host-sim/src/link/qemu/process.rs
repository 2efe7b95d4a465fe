//! One QEMU process: booted with its image ([`boot`]) and connected (the socket file its UART
//! chardev connects to, or the semihosting pair), its stderr and semihosting log kept for the
//! link's errors, killed when dropped.

use super::options::{image_path, Channel, Machine, QemuOptions};
use super::signals::{install_interrupt_handler, register, tie_to_parent, unregister};
use crate::link::LinkError;
use std::io::Read as _;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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
    pub(super) robot: &'static str,
    stderr: Stderr,
    /// Its semihosting log, if it has one.
    log: Option<PathBuf>,
}

impl QemuProcess {
    /// Why the link failed, as far as QEMU can tell: its exit status (waiting up to `grace` for it
    /// to exit: the UART closes just before the process ends) and its stderr.
    pub(super) fn reason(&mut self, grace: Duration) -> String {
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

/// Removes the log `spawn` created for a QEMU that never got going, if nothing was written to it.
fn discard_empty_log(log: Option<&Path>) {
    if let Some(p) = log {
        if std::fs::metadata(p).is_ok_and(|m| m.len() == 0) {
            let _ = std::fs::remove_file(p);
        }
    }
}

/// Boots `robot`'s image in QEMU and connects to its UART (or takes our end of the semihosting
/// pair): the process and the stream to it. On failure it leaves no empty log (nor a log directory
/// it made and left empty) behind.
pub(super) fn boot(opts: &QemuOptions, robot: &'static str) -> Result<(QemuProcess, UnixStream), LinkError> {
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

fn start(
    opts: &QemuOptions,
    robot: &'static str,
    log: &mut Option<PathBuf>,
) -> Result<(QemuProcess, UnixStream), LinkError> {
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
    Ok((process, stream))
}

/// The listening end of a robot's UART: a Unix-domain socket, non-blocking, whose file is removed
/// when this is dropped (once QEMU has connected, or on failure). A Unix socket rather than TCP on
/// 127.0.0.1: QEMU's UART model passes one byte per write, and a byte costs less on it.
pub(super) struct SocketFile {
    pub(super) listener: UnixListener,
    path: PathBuf,
}

impl SocketFile {
    pub(super) fn new(robot: &str) -> std::io::Result<SocketFile> {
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
    pub(super) fn chardev(&self) -> String {
        format!("socket,id=u0,path={},server=off", self.path.display().to_string().replace(',', ",,"))
    }
}

impl Drop for SocketFile {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

/// Our end of a robot's link while QEMU starts.
pub(super) enum End {
    /// The UART's socket, until QEMU connects to it.
    Listening(SocketFile),
    /// Our end of the semihosting channel's socket pair (QEMU's standard input is the other).
    Paired(UnixStream),
}
