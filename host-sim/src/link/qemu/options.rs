//! Where the images and QEMU are, and how to run them: the board, the channel the frames take, and
//! the directories `cargo xtask firmware` puts the images in.

use crate::link::LinkError;
use std::path::PathBuf;
use std::time::Duration;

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
    /// For `--link serial` (the options every link reads travel here): each robot's port.
    pub serial: crate::link::serial::SerialOptions,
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
            serial: Default::default(),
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
