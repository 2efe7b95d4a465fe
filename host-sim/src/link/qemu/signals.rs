//! No QEMU outlives the simulator: the QEMUs running now, the handler for SIGINT, SIGTERM and
//! SIGHUP that kills them, and each QEMU's parent-death signal, process group and CPU.

use std::process::Command;
use std::sync::atomic::{AtomicI32, Ordering};
use std::sync::Once;

/// The QEMUs running now, by pid (0: a free slot). The signal handler reads it, so it is a fixed
/// array of atomics rather than a locked `Vec`: a handler must not take a lock.
static CHILDREN: [AtomicI32; 64] = [const { AtomicI32::new(0) }; 64];
static HANDLER: Once = Once::new();
/// The signal caught (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);

/// True once SIGINT, SIGTERM or SIGHUP has been caught. Killing QEMU makes the run's link fail, so
/// the main thread may reach its error path before the handler exits: it checks this to exit as
/// interrupted too, with [`interrupt_exit_code`].
pub fn interrupted() -> bool {
    SIGNAL.load(Ordering::SeqCst) != 0
}

/// The exit code for the signal caught: 128 + its number (SIGINT 130, SIGTERM 143, SIGHUP 129);
/// 130 if none was.
pub fn interrupt_exit_code() -> u8 {
    match SIGNAL.load(Ordering::SeqCst) {
        s @ 1..=127 => 128 + s as u8,
        _ => 130,
    }
}

pub(super) fn register(pid: u32) {
    let Ok(pid) = i32::try_from(pid) else { return };
    // With every slot taken the QEMU still dies with us through its parent-death signal.
    let _ = CHILDREN.iter().find(|slot| slot.compare_exchange(0, pid, Ordering::SeqCst, Ordering::SeqCst).is_ok());
}

pub(super) fn unregister(pid: u32) {
    let Ok(pid) = i32::try_from(pid) else { return };
    for slot in &CHILDREN {
        let _ = slot.compare_exchange(pid, 0, Ordering::SeqCst, Ordering::SeqCst);
    }
}

/// SIGINT, SIGTERM, SIGHUP: kill every registered QEMU, say so, exit 128 + the signal's number.
/// Only async-signal-safe calls (atomics, kill, write, _exit).
extern "C" fn on_signal(sig: libc::c_int) {
    SIGNAL.store(sig, Ordering::SeqCst);
    for slot in &CHILDREN {
        let pid = slot.load(Ordering::SeqCst);
        if pid > 0 {
            // SAFETY: kill(2) is async-signal-safe; `pid` is a QEMU we started and have not reaped
            // (a QemuProcess unregisters its pid before it waits for it).
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
    let msg = b"\ninterrupted: QEMU processes stopped\n";
    // SAFETY: write(2) and _exit(2) are async-signal-safe; `msg` is a valid buffer of that length.
    unsafe {
        libc::write(libc::STDERR_FILENO, msg.as_ptr().cast(), msg.len());
        libc::_exit(128 + sig);
    }
}

/// For a program that handles SIGINT, SIGTERM and SIGHUP itself (the `tacit` CLI, which also
/// cleans up its output folders): this module then installs no handler of its own, and the
/// program calls [`stop_all`] when a signal comes.
pub fn handle_signals_elsewhere() {
    HANDLER.call_once(|| {});
}

/// Kills every QEMU still running (SIGKILL) and records `sig` as caught ([`interrupted`]).
pub fn stop_all(sig: i32) {
    SIGNAL.store(sig, Ordering::SeqCst);
    for slot in &CHILDREN {
        let pid = slot.swap(0, Ordering::SeqCst);
        if pid > 0 {
            // SAFETY: kill(2) on a QEMU we started and have not reaped (a QemuProcess unregisters
            // its pid before it waits for it).
            unsafe { libc::kill(pid, libc::SIGKILL) };
        }
    }
}

/// Installs (once) the handler for SIGINT, SIGTERM and SIGHUP.
pub(super) fn install_interrupt_handler() {
    HANDLER.call_once(|| {
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction is a valid value (empty mask, no flags) to fill in;
            // `on_signal` has the signature of a plain handler and only makes async-signal-safe
            // calls. A signal whose disposition is SIG_IGN (nohup) is left ignored.
            unsafe {
                let mut old: libc::sigaction = std::mem::zeroed();
                if libc::sigaction(sig, std::ptr::null(), &mut old) == 0 && old.sa_sigaction == libc::SIG_IGN {
                    continue;
                }
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
                libc::sigemptyset(&mut sa.sa_mask);
                libc::sigaction(sig, &sa, std::ptr::null_mut());
            }
        }
    });
}

/// The next QEMU's CPU, when QEMUs are pinned: the allowed CPUs in turn, over every QEMU this
/// process starts. `None` with fewer than two allowed (nothing to choose) or off Linux.
#[cfg(target_os = "linux")]
fn next_cpu() -> Option<libc::cpu_set_t> {
    static NEXT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
    // SAFETY: a zeroed cpu_set_t is an empty set; sched_getaffinity fills at most its size; the
    // CPU_* helpers only touch the set passed to them, with indices below CPU_SETSIZE.
    unsafe {
        let mut allowed: libc::cpu_set_t = std::mem::zeroed();
        if libc::sched_getaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &mut allowed) != 0 {
            return None;
        }
        let cpus: Vec<usize> = (0..libc::CPU_SETSIZE as usize).filter(|&c| libc::CPU_ISSET(c, &allowed)).collect();
        if cpus.len() < 2 {
            return None;
        }
        let cpu = cpus[NEXT.fetch_add(1, Ordering::Relaxed) % cpus.len()];
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        Some(set)
    }
}

/// Makes `cmd`'s process die with this one and keeps it out of the terminal's signals; with `pin`,
/// runs it on one CPU ([`QemuOptions::pin_cpus`](super::QemuOptions::pin_cpus)).
pub(super) fn tie_to_parent(cmd: &mut Command, pin: bool) {
    use std::os::unix::process::CommandExt;
    // Its own process group: a terminal's Ctrl-C reaches tacit only, which stops QEMU itself.
    cmd.process_group(0);
    #[cfg(not(target_os = "linux"))]
    let _ = pin;
    #[cfg(target_os = "linux")]
    {
        let parent = std::process::id() as libc::pid_t;
        let cpu = if pin { next_cpu() } else { None };
        // SAFETY: the closure runs in the forked child before exec and only makes async-signal-safe
        // calls (prctl, getppid, sched_setaffinity), allocating nothing.
        unsafe {
            cmd.pre_exec(move || {
                if let Some(set) = &cpu {
                    // Best effort: a refused pinning leaves QEMU where the scheduler puts it.
                    let _ = libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), set);
                }
                // SIGKILL when the thread that forked us ends (with its process, on SIGKILL too).
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong, 0, 0, 0) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                // The parent may have died before the prctl: then nobody would send the signal.
                if libc::getppid() != parent {
                    return Err(std::io::Error::other("the simulator exited while QEMU was starting"));
                }
                Ok(())
            });
        }
    }
}
