//! The file under a run's trace writers, which stops at its first failed write.

/// A file that, after its first failed write, refuses every later one at once, without a system
/// call: the buffers above it would otherwise try their contents again at every flush and on drop.
pub struct Stopping {
    file: std::fs::File,
    failed: bool,
}

impl Stopping {
    pub fn new(file: std::fs::File) -> Self {
        Stopping { file, failed: false }
    }
}

impl std::io::Write for Stopping {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.failed {
            return Err(std::io::Error::other("an earlier write to this file failed"));
        }
        self.file.write(buf).inspect_err(|_| self.failed = true)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        if self.failed {
            return Err(std::io::Error::other("an earlier write to this file failed"));
        }
        self.file.flush().inspect_err(|_| self.failed = true)
    }
}
