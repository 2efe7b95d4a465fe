//! Byte-level helpers for the tests that talk to a firmware image in QEMU over its UART socket.

use std::io::Read;
use std::os::unix::net::UnixStream;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use tacit_controllers::protocol::wire::{encode, Decoder, FromRobot, SeqPolicy, MAX_FRAME};
use tacit_controllers::Command;
use tacit_sim::link::qemu::{self, QemuOptions};

/// `Frame { seq, msg }` encoded, delimiter included.
pub fn enc<M: serde::Serialize>(seq: u32, m: &M) -> Vec<u8> {
    let mut b = [0u8; MAX_FRAME];
    let n = encode(seq, m, &mut b).expect("a frame that fits");
    b[..n].to_vec()
}

/// Reads until `n` reply frames (delimiters) have arrived; returns their bytes.
pub fn read_frames(st: &mut UnixStream, n: usize) -> Vec<u8> {
    let mut got = Vec::new();
    let mut buf = [0u8; 256];
    while got.iter().filter(|&&b| b == 0).count() < n {
        let k = st.read(&mut buf).expect("a reply");
        assert!(k > 0, "UART closed");
        got.extend_from_slice(&buf[..k]);
    }
    got
}

/// Reads `n` replies and returns the commands among them.
pub fn read_replies(st: &mut UnixStream, n: usize) -> Vec<Command> {
    decode_all(&read_frames(st, n))
}

/// Every reply frame in `bytes`, decoded (a frame that does not decode fails the test).
pub fn decode_replies(bytes: &[u8]) -> Vec<FromRobot<Command>> {
    let mut d = Decoder::new(SeqPolicy::Any);
    bytes.iter().filter_map(|&b| d.push::<FromRobot<Command>>(b)).map(|r| r.expect("a valid reply frame").msg).collect()
}

/// The commands among the replies (`Rejected` and `Refused` answers are left out).
pub fn decode_all(bytes: &[u8]) -> Vec<Command> {
    decode_replies(bytes)
        .into_iter()
        .filter_map(|m| match m {
            FromRobot::Command(c) => Some(c),
            _ => None,
        })
        .collect()
}

/// A fresh log folder for one test (removed first if a previous run left it).
pub fn log_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("tacit-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The image's semihosting log, read until `done` says it holds what the test waits for (or 10 s).
pub fn wait_for_log(path: &Path, done: impl Fn(&str) -> bool) -> String {
    let start = Instant::now();
    let mut log = String::new();
    while start.elapsed() < Duration::from_secs(10) && !done(&log) {
        std::thread::sleep(Duration::from_millis(25));
        log = std::fs::read_to_string(path).unwrap_or_default();
    }
    log
}

/// The lockstep images on mps2-an386 over its UART (QEMU's default machine), logs into `log_dir`.
pub fn options(log_dir: Option<PathBuf>) -> QemuOptions {
    with_images(QemuOptions { log_dir, ..Default::default() })
}

/// The lockstep images on QEMU's `ast1030-evb` (16550 UART with a FIFO, `-icount shift=4`).
pub fn ast1030() -> QemuOptions {
    with_images(QemuOptions {
        machine: qemu::Machine::Ast1030Evb,
        images: qemu::default_ast1030_image_dir(),
        ..Default::default()
    })
}

/// The lockstep `mps2-an386` images with the link over semihosting (QEMU's standard input).
pub fn semihosting() -> QemuOptions {
    with_images(QemuOptions {
        channel: qemu::Channel::Semihosting,
        images: qemu::default_semihosting_image_dir(),
        ..Default::default()
    })
}

pub fn with_images(o: QemuOptions) -> QemuOptions {
    for img in [
        "leader",
        "follower",
        "manip-leader",
        "manip-follower",
        "arm-leader",
        "arm-follower",
        "arm6-leader",
        "arm6-follower",
    ] {
        assert!(
            o.images.join(img).is_file(),
            "firmware image {} missing: build it with `cargo xtask firmware`",
            o.images.join(img).display()
        );
    }
    o
}
