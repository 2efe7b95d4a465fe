//! A robot's UART (or semihosting channel) as a byte stream: reads and writes with the reply
//! timeout, failures told with QEMU's side of the story, and the socket QEMU connects to.

use super::options::{default_semihosting_image_dir, Channel};
use super::process::QemuProcess;
use embedded_io_adapters::std::FromStd;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::PathBuf;
use std::sync::atomic::Ordering;
use std::time::Duration;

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
    pub(super) io: FromStd<UnixStream>,
    pub(super) process: QemuProcess,
    pub(super) timeout: Duration,
    pub(super) channel: Channel,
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
