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

mod options;
mod process;
mod signals;
mod transport;

pub use options::{
    default_ast1030_image_dir, default_image_dir, default_semihosting_image_dir, image_dir_for, image_path, Channel,
    Machine, QemuOptions,
};
pub use process::QemuProcess;
pub use signals::{handle_signals_elsewhere, interrupt_exit_code, interrupted, stop_all};
pub use transport::{spawn, QemuIoError, QemuTransport};

use crate::link::{Framed, LinkError};

/// A `qemu` link to `robot`'s firmware.
pub fn link<C>(opts: &QemuOptions, robot: &'static str) -> Result<Framed<C, QemuTransport>, LinkError> {
    Ok(Framed::new(spawn(opts, robot)?, robot))
}
