//! A robot's UART (or semihosting channel) as a byte stream ([`spawn`] boots it): reads and writes
//! with the reply timeout, failures told with QEMU's side of the story.

use super::options::QemuOptions;
use super::options::{default_semihosting_image_dir, Channel};
use super::process::{boot, QemuProcess};
use crate::link::LinkError;
use embedded_io_adapters::std::FromStd;
use std::os::unix::net::UnixStream;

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

/// Boots `robot`'s image in QEMU and connects to its UART (or its semihosting channel): the link's
/// transport. On failure it leaves no empty log (nor a log directory it made and left empty) behind.
pub fn spawn(opts: &QemuOptions, robot: &'static str) -> Result<QemuTransport, LinkError> {
    let (process, stream) = boot(opts, robot)?;
    stream.set_read_timeout(Some(opts.timeout)).map_err(|e| LinkError::Qemu { robot, detail: e.to_string() })?;
    Ok(QemuTransport { io: FromStd::new(stream), process, timeout: opts.timeout, channel: opts.channel })
}
