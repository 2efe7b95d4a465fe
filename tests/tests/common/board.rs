//! A board on a serial port, without a board: a lockstep image in QEMU with its UART on a
//! pseudo-terminal (`-chardev pty`), or a bare pseudo-terminal that the test answers on (or not);
//! and the `tacit` binary that drives them.

use std::io::{BufRead, BufReader};
use std::os::fd::{FromRawFd, OwnedFd};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

/// The `tacit` binary (see [`tacit_tests::tacit_binary`]).
pub fn tacit() -> &'static Path {
    tacit_tests::tacit_binary()
}

/// The lockstep mps2-an386 images (`cargo xtask firmware`, or `$TACIT_FIRMWARE_DIR`).
pub fn image(name: &str) -> PathBuf {
    let p = tacit_sim::link::qemu::default_image_dir().join(name);
    assert!(p.is_file(), "firmware image {} missing: build it with `cargo xtask firmware`", p.display());
    p
}

/// One lockstep image in QEMU, its UART on a pseudo-terminal; killed when dropped.
pub struct QemuBoard {
    child: Child,
    /// The pty's slave side: the board's "serial port".
    pub port: PathBuf,
}

impl QemuBoard {
    /// Boots `image` and waits (at most 20 s) for QEMU to say which pty its UART is on.
    pub fn boot(image: &Path) -> QemuBoard {
        let mut child = Command::new("qemu-system-arm")
            .args(["-cpu", "cortex-m4", "-machine", "mps2-an386", "-display", "none", "-monitor", "none"])
            .args(["-semihosting-config", "enable=on,target=native"])
            .args(["-chardev", "pty,id=u0", "-serial", "chardev:u0", "-kernel"])
            .arg(image)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("cannot start qemu-system-arm (Debian: apt-get install qemu-system-arm)");
        // QEMU prints `char device redirected to /dev/pts/N (label u0)`: on stdout (with the
        // image's semihosting log) in the versions seen here, on stderr in others; read both.
        let (tx, rx) = mpsc::channel();
        let out = child.stdout.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>);
        let err = child.stderr.take().map(|s| Box::new(s) as Box<dyn std::io::Read + Send>);
        for pipe in [out, err].into_iter().flatten() {
            let tx = tx.clone();
            std::thread::spawn(move || {
                for line in BufReader::new(pipe).lines().map_while(Result::ok) {
                    let _ = tx.send(line);
                }
            });
        }
        let mut seen = Vec::new();
        let port = loop {
            match rx.recv_timeout(Duration::from_secs(20)) {
                Ok(line) => {
                    if let Some(p) = line.split("redirected to ").nth(1).and_then(|r| r.split_whitespace().next()) {
                        break PathBuf::from(p);
                    }
                    seen.push(line);
                }
                Err(_) => {
                    let _ = child.kill();
                    panic!("QEMU named no pty within 20 s; it printed {seen:?}");
                }
            }
        };
        QemuBoard { child, port }
    }

    /// Kills QEMU now (the pty's master closes: a cable pulled).
    pub fn pull_the_cable(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for QemuBoard {
    fn drop(&mut self) {
        self.pull_the_cable();
    }
}

/// A bare pseudo-terminal: the master (the test's end: a "board" that answers, or not) and the
/// slave's path (the port tacit opens). The slave stays open here too, so that the master reads
/// (rather than failing with EIO) before and after tacit has it.
pub struct Pty {
    pub master: std::fs::File,
    _slave: OwnedFd,
    pub port: PathBuf,
}

impl Pty {
    pub fn open() -> Pty {
        let (mut m, mut s) = (-1, -1);
        // SAFETY: openpty writes the two descriptors it opens; no name buffer, termios or winsize.
        let r = unsafe { libc::openpty(&mut m, &mut s, std::ptr::null_mut(), std::ptr::null(), std::ptr::null()) };
        assert_eq!(r, 0, "openpty failed: {}", std::io::Error::last_os_error());
        // SAFETY: both descriptors were just opened by openpty and are owned by nothing else.
        let (master, slave) = unsafe { (std::fs::File::from_raw_fd(m), OwnedFd::from_raw_fd(s)) };
        let port = std::fs::read_link(format!("/proc/self/fd/{s}")).expect("the pty's slave has no path");
        Pty { master, _slave: slave, port }
    }
}
