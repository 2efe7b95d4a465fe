//! A board's serial port as a byte stream (the `serialport` crate): opened exclusively, raw, 8N1 at
//! the given baud rate, each read and write bounded by the reply timeout. Opening fails with what
//! went wrong named (no such port, busy, no permission); an I/O failure is kept as a
//! [`PortFault`] for the link to say when and how the port failed.

use super::SerialOptions;
use crate::link::LinkError;
use serialport::SerialPort as _;
use std::io::{Read as _, Write as _};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// How the port failed, as the link reports it.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum PortFault {
    /// Nothing arrived within the timeout.
    TimedOut,
    /// The port went away or failed (a cable pulled, the board reset, the pty's other end closed).
    Failed(String),
}

/// An I/O error on the port. Its `Debug` is its message, as the link prints errors with `{:?}`.
pub struct SerialIoError {
    kind: embedded_io::ErrorKind,
    message: String,
}

impl std::fmt::Debug for SerialIoError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl embedded_io::Error for SerialIoError {
    fn kind(&self) -> embedded_io::ErrorKind {
        self.kind
    }
}

/// One robot's serial port.
pub struct SerialTransport {
    port: serialport::TTYPort,
    path: PathBuf,
    /// Bytes received so far (garbage included): a board that sends bytes but no valid frame is at
    /// another baud rate.
    received: u64,
    /// The last I/O failure, if any.
    fault: Option<PortFault>,
}

impl std::fmt::Debug for SerialTransport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SerialTransport").field("path", &self.path).field("received", &self.received).finish()
    }
}

impl SerialTransport {
    /// Opens `path` for `robot` (exclusively: a second opener is refused), any bytes already waiting
    /// in its input discarded.
    pub fn open(opts: &SerialOptions, path: &Path, robot: &'static str) -> Result<SerialTransport, LinkError> {
        let err = |detail: String| LinkError::Serial { robot, port: path.display().to_string(), detail };
        if !path.exists() {
            return Err(err("no such serial port (is the board plugged in? `ls /dev/ttyACM*`)".into()));
        }
        let name = path.to_str().ok_or_else(|| err("the port's path is not UTF-8".into()))?;
        let port = serialport::new(name, opts.baud)
            .data_bits(serialport::DataBits::Eight)
            .parity(serialport::Parity::None)
            .stop_bits(serialport::StopBits::One)
            .flow_control(serialport::FlowControl::None)
            .timeout(opts.timeout)
            .open_native()
            .map_err(|e| err(open_failure(&e)))?;
        port.clear(serialport::ClearBuffer::Input).map_err(|e| err(format!("cannot clear its input: {e}")))?;
        Ok(SerialTransport { port, path: path.to_path_buf(), received: 0, fault: None })
    }

    /// The port's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Bytes received so far.
    pub fn received(&self) -> u64 {
        self.received
    }

    /// The last I/O failure, taken.
    pub fn take_fault(&mut self) -> Option<PortFault> {
        self.fault.take()
    }

    fn failure(&mut self, e: std::io::Error) -> SerialIoError {
        let (kind, fault) = match e.kind() {
            std::io::ErrorKind::TimedOut | std::io::ErrorKind::WouldBlock => {
                (embedded_io::ErrorKind::TimedOut, PortFault::TimedOut)
            }
            _ => (embedded_io::ErrorKind::BrokenPipe, PortFault::Failed(e.to_string())),
        };
        let message = match &fault {
            PortFault::TimedOut => format!("{}: timed out", self.path.display()),
            PortFault::Failed(why) => format!("{}: {why}", self.path.display()),
        };
        self.fault = Some(fault);
        SerialIoError { kind, message }
    }
}

/// What went wrong opening a port, in words a user can act on.
fn open_failure(e: &serialport::Error) -> String {
    match e.kind() {
        // EBUSY (TIOCEXCL) and a held lock both come as NoDevice.
        serialport::ErrorKind::NoDevice => format!(
            "the port is busy: another program has it open (a serial terminal, another tacit, ModemManager?) ({e})"
        ),
        serialport::ErrorKind::Io(std::io::ErrorKind::NotFound) => {
            "no such serial port (is the board plugged in? `ls /dev/ttyACM*`)".into()
        }
        serialport::ErrorKind::Io(std::io::ErrorKind::PermissionDenied) => {
            format!("permission denied: add yourself to the port's group (`dialout` on Debian) ({e})")
        }
        _ => format!("cannot open it: {e}"),
    }
}

impl embedded_io::ErrorType for SerialTransport {
    type Error = SerialIoError;
}

impl embedded_io::Read for SerialTransport {
    fn read(&mut self, buf: &mut [u8]) -> Result<usize, SerialIoError> {
        match self.port.read(buf) {
            // A tty reads 0 only when its other end has gone.
            Ok(0) if !buf.is_empty() => {
                Err(self.failure(std::io::Error::new(std::io::ErrorKind::BrokenPipe, "the port closed")))
            }
            Ok(n) => {
                self.received += n as u64;
                Ok(n)
            }
            Err(e) => Err(self.failure(e)),
        }
    }
}

impl embedded_io::Write for SerialTransport {
    fn write(&mut self, buf: &[u8]) -> Result<usize, SerialIoError> {
        self.port.write(buf).map_err(|e| self.failure(e))
    }

    fn flush(&mut self) -> Result<(), SerialIoError> {
        self.port.flush().map_err(|e| self.failure(e))
    }
}

impl SerialTransport {
    /// From now on, reads and writes never wait: "nothing yet" is `WouldBlock` (free-running links).
    pub fn stop_waiting(&mut self) -> std::io::Result<()> {
        self.port.set_timeout(Duration::ZERO).map_err(std::io::Error::from)
    }

    /// What has arrived, without waiting once [`SerialTransport::stop_waiting`] was called.
    pub fn read_now(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        // With no timeout, "nothing yet" comes back as a timeout.
        match self.port.read(buf) {
            Err(e) if e.kind() == std::io::ErrorKind::TimedOut => Err(std::io::ErrorKind::WouldBlock.into()),
            r => r,
        }
    }

    /// All of `buf`; `WouldBlock` when the port's output buffer is full.
    pub fn write_now(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.port.write_all(buf).map_err(|e| {
            if e.kind() == std::io::ErrorKind::TimedOut {
                std::io::ErrorKind::WouldBlock.into()
            } else {
                e
            }
        })
    }
}

/// The reply timeout when none is given.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(3);
