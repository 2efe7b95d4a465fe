//! Processor-in-the-loop: the lockstep firmware images in QEMU (mps2-an386's UART, the ast1030-evb,
//! semihosting) run every scenario family bit for bit as the host's `bytes` link does.
//!
//! These need `qemu-system-arm` and the images (`cargo xtask firmware`), so a plain `cargo test`
//! skips them (ignored); `cargo xtask ci` builds the images and runs them with `--include-ignored`.

use std::time::Duration;
use tacit_controllers::{Follower, Leader};
use tacit_sim::link::qemu::{self, QemuOptions};
use tacit_sim::link::{bytes, Tap};
use tacit_sim::{Scenario, Simulation};
use tacit_tests::qemu_io::{ast1030, options, semihosting};
use tacit_tests::{first_difference, load};

/// Runs `sc` over QEMU and over `bytes` side by side: identical records every tick, and identical
/// reply bytes from the firmware and from the host's endpoint. The callers run whole scenarios
/// (A5-1khz and A8 40,000 ticks, A1-1khz 25,000).
fn pil_matches_bytes(sc: &Scenario) {
    pil_matches_bytes_on(sc, &options(None));
}

fn pil_matches_bytes_on(sc: &Scenario, opts: &QemuOptions) {
    let opts = opts.clone();
    let (ql, qf, bl, bf) = (Tap::default(), Tap::default(), Tap::default(), Tap::default());
    let mut on_chip = Simulation::with_links(
        sc,
        Box::new(qemu::link::<Leader>(&opts, "leader").unwrap().with_tap(ql.clone())),
        Box::new(qemu::link::<Follower>(&opts, "follower").unwrap().with_tap(qf.clone())),
    )
    .unwrap();
    let mut on_host = Simulation::with_links(
        sc,
        Box::new(bytes(Leader::new(), "leader").with_tap(bl.clone())),
        Box::new(bytes(Follower::new(), "follower").with_tap(bf.clone())),
    )
    .unwrap();
    assert!(sc.steps() >= 5000, "at least 5 s of simulated time at 1 kHz");
    if let Some((tick, diff)) = first_difference(&mut on_chip, &mut on_host) {
        panic!("{}: QEMU and bytes traces differ at tick {tick}:\n{diff}", sc.name);
    }
    for (robot, chip, host) in [("leader", &ql, &bl), ("follower", &qf, &bf)] {
        let (chip, host) = (chip.borrow(), host.borrow());
        let frames = chip.iter().filter(|&&b| b == 0).count() as u64;
        assert_eq!(
            frames,
            sc.steps() + 2,
            "{robot}: one reply per tick, the Identity and the Configure acknowledgement"
        );
        assert!(*chip == *host, "{robot}: command bytes from the firmware differ from the host's");
    }
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_closed_loop_is_bit_exact_with_the_host() {
    pil_matches_bytes(&load("a5-closed-loop-backward-pos-1khz"));
}

/// The same whole A5-1khz run on the `ast1030-evb` images (PIL at speed): the same controllers on
/// the same Cortex-M4 model behind another UART give the same bytes.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_on_ast1030_is_bit_exact_with_the_host() {
    pil_matches_bytes_on(&load("a5-closed-loop-backward-pos-1khz"), &ast1030());
}

/// The whole of A5-1khz over the semihosting channel (mps2-an386, the same controllers, core and
/// endpoint; a whole chunk of bytes per host system call).
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_over_semihosting_is_bit_exact_with_the_host() {
    pil_matches_bytes_on(&load("a5-closed-loop-backward-pos-1khz"), &semihosting());
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_tracking_is_bit_exact_with_the_host() {
    pil_matches_bytes(&load("a8-closed-loop-tracking"));
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_follower_only_is_bit_exact_with_the_host() {
    pil_matches_bytes(&load("a1-follower-manoeuvres-1khz"));
}

/// Scenario B1 on the `manip-leader`/`manip-follower` images: identical to `bytes`, tick by tick.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b1_is_bit_exact_with_the_host() {
    use tacit_sim::one_d::pair::{ManipScenario, ManipSim};
    let p = tacit_sim::default_scenario_dir().join("manipulator/b1-sinusoid-1d.toml");
    let mut sc = ManipScenario::load(&p).unwrap();
    sc.sim.duration_s = 5.0;
    let opts = options(None);
    let mut on_chip = ManipSim::new_qemu(&sc, &opts).unwrap();
    let mut on_host = ManipSim::new(&sc, tacit_sim::LinkKind::Bytes).unwrap();
    let mut ticks = 0;
    loop {
        match (on_chip.step().unwrap().copied(), on_host.step().unwrap().copied()) {
            (None, None) => break,
            (Some(a), Some(b)) => {
                let bits = |r: &tacit_sim::one_d::pair::ManipRecord| {
                    (r.p_o.to_bits(), r.f_l.to_bits(), r.f_f.to_bits(), r.cmd_l, r.cmd_f)
                };
                assert!(
                    bits(&a) == bits(&b) && a.cmd_l.force_n.to_bits() == b.cmd_l.force_n.to_bits(),
                    "tick {}: {a:?} vs {b:?}",
                    a.tick
                );
                assert_eq!(a.cmd_f.force_n.to_bits(), b.cmd_f.force_n.to_bits(), "tick {}", a.tick);
                ticks += 1;
            }
            _ => panic!("runs of different length"),
        }
    }
    assert_eq!(ticks, 5000);
}

/// B4 (three robots, three `manip-*` images) and B5 (the leader's adaptive mass on the chip): every
/// record identical to `bytes`, tick by tick, over 2 s. B4's two followers run the same image, and
/// each keeps its own log.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_team_b4_b5_are_bit_exact_with_the_host() {
    use tacit_sim::one_d::team::{TeamScenario, TeamSim};
    use tacit_tests::team_record_bits;
    for name in ["b4-three-robots-1d", "b5-unknown-mass-1d"] {
        let p = tacit_sim::default_scenario_dir().join(format!("manipulator/{name}.toml"));
        let mut sc = TeamScenario::load(&p).unwrap();
        sc.sim.duration_s = 2.0;
        let logs = std::env::temp_dir().join(format!("tacit-team-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&logs);
        let mut on_chip = TeamSim::new_qemu(&sc, &options(Some(logs.clone()))).unwrap();
        let mut on_host = TeamSim::new(&sc, tacit_sim::LinkKind::Bytes).unwrap();
        let mut ticks = 0;
        loop {
            match (on_chip.step().unwrap().map(team_record_bits), on_host.step().unwrap().map(team_record_bits)) {
                (None, None) => break,
                (a, b) => assert_eq!(a, b, "{name}: tick {ticks}"),
            }
            ticks += 1;
        }
        assert_eq!(ticks, 2000, "{name}");
        drop(on_chip);
        let mut want = vec!["manip-leader", "manip-follower"];
        if sc.followers.len() == 2 {
            want.push("manip-follower-2");
        }
        let mut names: Vec<String> =
            std::fs::read_dir(&logs).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        names.sort();
        let mut expect: Vec<String> = want.iter().map(|w| format!("{w}.log")).collect();
        expect.sort();
        assert_eq!(names, expect, "{name}: one log per robot");
        for w in want {
            let log = std::fs::read_to_string(logs.join(format!("{w}.log"))).unwrap();
            assert_eq!(log.matches("configured; ready").count(), 1, "{name}: {w}.log:\n{log}");
        }
        let _ = std::fs::remove_dir_all(&logs);
    }
}

/// Runs an arm scenario over QEMU and over `bytes` side by side for `seconds`: every record (the
/// object's pose, both wrist wrenches, both commands and status words) bit-identical, tick by tick.
/// Returns the number of ticks compared.
fn pil_arms_match_bytes<const R: usize, const N: usize>(sc: tacit_sim::arms::ArmScenario<R, N>, seconds: f64) -> u64 {
    pil_arms_match_bytes_on(sc, seconds, &options(None))
}

fn pil_arms_match_bytes_on<const R: usize, const N: usize>(
    mut sc: tacit_sim::arms::ArmScenario<R, N>,
    seconds: f64,
    opts: &QemuOptions,
) -> u64 {
    use tacit_sim::arms::{ArmRecord, ArmSim};
    sc.sim.duration_s = seconds;
    let mut on_chip = ArmSim::new_qemu(&sc, opts).unwrap();
    let mut on_host = ArmSim::new(&sc, tacit_sim::LinkKind::Bytes).unwrap();
    let bits = |r: &ArmRecord<R, N>| {
        let mut v: Vec<u64> =
            r.pose.iter().chain(r.wrench[0].iter()).chain(r.wrench[1].iter()).map(|x| x.to_bits()).collect();
        for c in [&r.cmd_l, &r.cmd_f] {
            v.extend(c.torque.iter().chain(c.task_force.iter()).chain(c.desired.iter()).map(|x| x.to_bits() as u64));
            v.push(c.status.word() as u64);
        }
        v
    };
    let mut ticks = 0;
    loop {
        match (on_chip.step().unwrap().copied(), on_host.step().unwrap().copied()) {
            (None, None) => break,
            (Some(a), Some(b)) => {
                assert!(bits(&a) == bits(&b), "tick {}: {a:?} vs {b:?}", a.tick);
                ticks += 1;
            }
            _ => panic!("runs of different length"),
        }
    }
    ticks
}

/// Scenario B2 on the `arm-leader`/`arm-follower` images (each computing its own arm dynamics from
/// the DH table in its Configure frame): every command bit-identical to `bytes`, tick by tick.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b2_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b2-planar-transport.toml");
    let sc = tacit_sim::arms::PlanarScenario::load(&p).unwrap();
    assert_eq!(pil_arms_match_bytes(sc, 3.0), 3000);
}

/// B2 on the `ast1030-evb` arm images for its whole 12 s: bit-identical to `bytes`.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b2_on_ast1030_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b2-planar-transport.toml");
    let sc = tacit_sim::arms::PlanarScenario::load(&p).unwrap();
    let whole = sc.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(sc, whole, &ast1030()), (whole * 1000.0).round() as u64);
}

/// Scenario B3 on the `arm6-leader`/`arm6-follower` images (9 joints, 6 task coordinates, each image
/// computing its own spatial arm dynamics from its Configure frame's DH table) for its first 2.5 s,
/// the lift under way: every command bit-identical to `bytes`, tick by tick.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b3_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b3-spatial-transport.toml");
    let sc = tacit_sim::arms::SpatialScenario::load(&p).unwrap();
    assert_eq!(sc.sim.control_rate_hz, 1000.0);
    assert_eq!(pil_arms_match_bytes(sc, 2.5), 2500);
}

/// B3 on the `ast1030-evb` `arm6-*` images for its whole 20 s (the lift, the obstacle, the goal):
/// every command bit-identical to `bytes`.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b3_on_ast1030_is_bit_exact_with_the_host() {
    let p = tacit_sim::default_scenario_dir().join("manipulator/b3-spatial-transport.toml");
    let sc = tacit_sim::arms::SpatialScenario::load(&p).unwrap();
    let whole = sc.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(sc, whole, &ast1030()), (whole * 1000.0).round() as u64);
}

/// Images and channel mismatched, either way, are named: a UART image never answers on the
/// semihosting channel (the timeout says where the semihosting images are), and a semihosting
/// image on the UART channel stops at once, its log saying why.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn images_on_the_wrong_channel_are_named() {
    let hello = |opts: &QemuOptions| {
        let opts = QemuOptions { timeout: Duration::from_secs(2), ..opts.clone() };
        // QEMU may stop before or after the host connects: the error says so either way.
        match qemu::link::<Follower>(&opts, "follower") {
            Ok(mut link) => link.hello().unwrap_err().to_string(),
            Err(e) => e.to_string(),
        }
    };
    let uart_images = QemuOptions { channel: qemu::Channel::Semihosting, ..options(None) };
    let e = hello(&uart_images);
    assert!(e.contains("over the semihosting channel") && e.contains("boards/mps2-an386/target/semihosting"), "{e}");
    let dir = std::env::temp_dir().join(format!("tacit-wrong-channel-{}", std::process::id()));
    let semihosting_images = QemuOptions { channel: qemu::Channel::Uart, log_dir: Some(dir.clone()), ..semihosting() };
    let e = hello(&semihosting_images);
    assert!(e.contains("QEMU exited") && e.contains("the semihosting link closed"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// B2 and B3, whole (12,000 and 20,000 ticks), on the semihosting channel's `arm-*` and `arm6-*`
/// images: every command bit-identical to `bytes`.
#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn pil_b2_b3_over_semihosting_are_bit_exact_with_the_host() {
    let dir = tacit_sim::default_scenario_dir().join("manipulator");
    let b2 = tacit_sim::arms::PlanarScenario::load(&dir.join("b2-planar-transport.toml")).unwrap();
    let whole = b2.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(b2, whole, &semihosting()), (whole * 1000.0).round() as u64);
    let b3 = tacit_sim::arms::SpatialScenario::load(&dir.join("b3-spatial-transport.toml")).unwrap();
    let whole = b3.sim.duration_s;
    assert_eq!(pil_arms_match_bytes_on(b3, whole, &semihosting()), (whole * 1000.0).round() as u64);
}
