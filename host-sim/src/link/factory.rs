//! The link factory: one robot's link of a [`LinkKind`] (in-process, bytes, its image in QEMU, or its
//! board on a serial port)
//! with that robot's `[faults]`, the robot (leader or follower) told by its controller's role.

use crate::link::faults::{wire, wrap, Channels, Counts, Faults};
use crate::link::qemu::QemuOptions;
use crate::link::{bytes, InProc, LinkError, LinkKind, RobotLink};
use serde::Serialize;
use tacit_controllers::protocol::identity::Role;
use tacit_controllers::Controller;

/// One robot's link of `kind` with its faults: `bytes`, `qemu` and `serial` get the faulty wire, any link the
/// faulty delivery. Byte damage on `inproc` is refused (there are no bytes to damage).
#[allow(clippy::too_many_arguments)]
pub fn make_link<C>(
    kind: LinkKind,
    ctrl: C,
    robot: &'static str,
    image: &'static str,
    faults: Option<&Faults>,
    rate_hz: f64,
    qemu: &QemuOptions,
    counts: &Counts,
) -> Result<Box<dyn RobotLink<C>>, LinkError>
where
    C: Controller + 'static,
    C::Params: Serialize + serde::de::DeserializeOwned + Clone,
    C::Sensors: Serialize + serde::de::DeserializeOwned + Channels,
    C::Command: Serialize + serde::de::DeserializeOwned,
{
    // The faults' robot (0 leader, 1 follower) is the controller's role, whatever its name.
    let index = match C::ROLE {
        Role::Leader => 0,
        Role::Follower => 1,
    };
    let rf = faults.map(|f| if index == 0 { &f.leader } else { &f.follower });
    let seed = faults.map_or(0, |f| f.seed);
    let w = rf.and_then(|f| wire(f, seed, index, counts.clone()));
    let inner: Box<dyn RobotLink<C>> = match kind {
        LinkKind::InProc => {
            if w.is_some() {
                return Err(LinkError::Unsupported {
                    robot,
                    detail:
                        "byte damage (bit_flip_per_byte, garbage_per_frame) needs a byte link: --link bytes or qemu"
                            .into(),
                });
            }
            Box::new(InProc::new(ctrl, robot))
        }
        LinkKind::Bytes => {
            let l = bytes(ctrl, robot);
            Box::new(match w {
                Some(w) => l.with_wire(w),
                None => l,
            })
        }
        LinkKind::Qemu => {
            let l = crate::link::qemu::link::<C>(qemu, image)?;
            Box::new(match w {
                Some(w) => l.with_wire(w),
                None => l,
            })
        }
        LinkKind::Serial => match qemu.serial.port_of(robot) {
            Some(port) => {
                let l = crate::link::serial::link::<C>(&qemu.serial, port, robot)?;
                Box::new(match w {
                    Some(w) => l.with_wire(w),
                    None => l,
                })
            }
            None => {
                eprintln!("{robot}: no serial port given for it, so it runs in-process (over bytes)");
                let l = bytes(ctrl, robot);
                Box::new(match w {
                    Some(w) => l.with_wire(w),
                    None => l,
                })
            }
        },
    };
    Ok(wrap(inner, faults, index, rate_hz, counts))
}
