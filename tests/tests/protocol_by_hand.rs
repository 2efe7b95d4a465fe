//! The "Driving an image by hand" recipe of docs/protocol.md, run as written: the shell lines
//! between its `by-hand` markers send a `Hello` to the follower image in QEMU, and what they print
//! must be the `Identity` reply the test vectors give.
//!
//! Needs `qemu-system-arm`, `python3` and the images (`cargo xtask firmware`): ignored by a plain
//! `cargo test`, run by `cargo xtask ci`.

use std::process::Command;

fn root() -> std::path::PathBuf {
    tacit_sim::default_scenario_dir().join("..")
}

#[test]
#[ignore = "needs qemu-system-arm and the firmware images (cargo xtask firmware)"]
fn the_by_hand_recipe_of_the_protocol_document_works_as_written() {
    let doc = std::fs::read_to_string(root().join("docs/protocol.md")).unwrap();
    let block = doc
        .split("<!-- by-hand:begin -->")
        .nth(1)
        .and_then(|r| r.split("<!-- by-hand:end -->").next())
        .expect("docs/protocol.md has the by-hand markers");
    let script = block.trim().trim_start_matches("```sh").trim_end_matches("```");
    assert!(script.contains("qemu-system-arm") && script.contains("sock=/tmp/tacit-uart.sock"), "{script}");
    // A socket of this run's own, so that parallel runs do not meet.
    let sock = std::env::temp_dir().join(format!("tacit-by-hand-{}.sock", std::process::id()));
    let script = script.replace("sock=/tmp/tacit-uart.sock", &format!("sock={}", sock.display()));
    let out = Command::new("bash").arg("-c").arg(&script).current_dir(root()).output().unwrap();
    let _ = std::fs::remove_file(&sock);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "the recipe failed: {}\n{stdout}", String::from_utf8_lossy(&out.stderr));
    let vectors = std::fs::read_to_string(root().join("docs/protocol-vectors.txt")).unwrap();
    let section = vectors.split("section mobile-follower\n").nth(1).expect("the mobile-follower section");
    let identity =
        section.split("reply\n  hex ").nth(1).and_then(|r| r.lines().next()).expect("the first reply of the section");
    assert!(stdout.contains(identity.trim()), "the recipe printed {stdout:?}; the vectors' Identity is {identity}");
    assert!(stdout.contains("hello: protocol 3"), "the image's log on QEMU's standard output: {stdout}");
}
