//! Limits and messages (issue 30): caps on every input read, files read once, the kind checked
//! first, sentences instead of raw errors, did-you-mean, `tacit list`'s names, and the unpacked
//! scenarios of an installed binary.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Stdio;
mod common;
use common::{said, scenarios, tacit};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("messages", name)
}

#[test]
fn replay_refuses_an_endless_stream_at_its_cap() {
    let dir = temp_dir("replay");
    let o = tacit().args(["replay", "--image", "follower", "/dev/zero"]).arg(dir.join("replies.bin")).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    assert!(said(&o).contains("/dev/zero: larger than 64 MiB"), "{}", said(&o));
    assert!(!dir.join("replies.bin").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn report_with_a_missing_mujoco_folder_fails_before_running_anything() {
    let dir = temp_dir("mujoco");
    let o = tacit()
        .args(["report", "--quick", "--mujoco", "/nonexistent", "--out"])
        .arg(dir.join("report"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    assert!(said(&o).contains("--mujoco /nonexistent: no such folder"), "{}", said(&o));
    assert!(!dir.join("report").exists(), "the report started");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_piped_file_is_read_once() {
    let text = std::fs::read(scenarios().join("mobile/a1-follower-manoeuvres.toml")).unwrap();
    let mut child = tacit()
        .args(["check", "/dev/stdin"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    child.stdin.take().unwrap().write_all(&text).unwrap();
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", said(&o));
    assert!(said(&o).contains("/dev/stdin: ok (a1-follower-manoeuvres"), "{}", said(&o));
}

#[test]
fn a_misspelt_kind_is_refused_first_with_the_kinds_there_are() {
    let dir = temp_dir("kind");
    let text = std::fs::read_to_string(scenarios().join("manipulator/b2-planar-transport.toml")).unwrap();
    let p = dir.join("b2.toml");
    std::fs::write(&p, text.replacen("kind = \"manipulator-planar\"", "kind = \"manipulator-planr\"", 1)).unwrap();
    for cmd in ["check", "run"] {
        let o = tacit().arg(cmd).arg(&p).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", said(&o));
        let text = said(&o);
        assert!(
            text.contains("unknown kind `manipulator-planr` (did you mean `manipulator-planar`?), expected one of"),
            "{text}"
        );
        assert!(!text.contains("claims"), "{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn free_run_and_rate_study_say_they_take_scenario_a_files() {
    for cmd in ["free-run", "rate-study"] {
        let o = tacit().arg(cmd).arg(scenarios().join("manipulator/b1-sinusoid-1d.toml")).output().unwrap();
        assert_eq!(o.status.code(), Some(2), "{cmd}: {}", said(&o));
        assert!(said(&o).contains(&format!("`tacit {cmd}` takes Scenario A files")), "{}", said(&o));
        assert!(!said(&o).contains("unknown field"), "{}", said(&o));
    }
}

/// A first parameter beyond what the figure's x axis can show is named as such before anything runs,
/// and a value too small for the controllers' f32 is refused in a short sentence.
#[test]
fn sweep_blames_the_parameter_and_prints_small_numbers_short() {
    let dir = temp_dir("sweep-params");
    let sc = scenarios().join("mobile/a1-follower-manoeuvres.toml");
    let o = tacit()
        .arg("sweep")
        .arg(&sc)
        .args(["--param", "follower.k_f_mps=1e14,1e16", "--out"])
        .arg(dir.join("o"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    let text = said(&o);
    assert!(text.contains("--param follower.k_f_mps: the first parameter is the figure's x axis, and 1e16"), "{text}");
    assert!(!dir.join("o").exists(), "points ran");
    let o = tacit().arg("sweep").arg(&sc).args(["--param", "follower.k_f_mps=1e-320"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    let text = said(&o);
    assert!(text.contains("1e-320 is below"), "{text}");
    assert!(!text.contains("00000000"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_mistyped_scenario_name_gets_a_suggestion() {
    let o = tacit().args(["run", "a5-closed-loop-backward-po"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", said(&o));
    let text = said(&o);
    assert!(text.contains("did you mean `a5-closed-loop-backward-pos`"), "{text}");
    assert!(!text.contains("No such file or directory"), "{text}");
}

/// Each line of `tacit list` starts with a name `tacit run` takes.
#[test]
fn list_prints_the_names_run_accepts() {
    let o = tacit().arg("list").output().unwrap();
    assert!(o.status.success(), "{}", said(&o));
    let text = String::from_utf8(o.stdout).unwrap();
    let first: Vec<&str> = text.lines().map(|l| l.split_whitespace().next().unwrap()).collect();
    assert!(first.contains(&"a1-follower-manoeuvres") && first.contains(&"b2-planar-transport"), "{text}");
    assert!(first.iter().all(|n| !n.contains('/') && !n.ends_with(".toml")), "{text}");
    let o = tacit().args(["check", first[0]]).output().unwrap();
    assert!(o.status.success(), "{}", said(&o));
}

/// An installed binary: with `$XDG_DATA_HOME` unwritable it says so, naming the path, and never runs
/// a stale copy from the working folder; an edit of an unpacked file is kept aside, named, never
/// silently overwritten, and the name runs what was shipped.
#[test]
fn the_unpacked_scenarios_are_never_stale_and_edits_are_kept() {
    let home = temp_dir("installed");
    let run = |data: &Path, args: &[&str]| {
        tacit()
            .current_dir(&home)
            .env("TACIT_IGNORE_CHECKOUT", "1")
            .env("XDG_DATA_HOME", data)
            .env_remove("TACIT_SCENARIO_DIR")
            .args(args)
            .output()
            .unwrap()
    };
    // A stale copy in the working folder, and a data folder that cannot be made (a file is in the way).
    std::fs::create_dir_all(home.join("scenarios/mobile")).unwrap();
    std::fs::write(home.join("scenarios/mobile/a2-open-loop-forward.toml"), "name = \"stale\"\n").unwrap();
    std::fs::write(home.join("blocked"), b"").unwrap();
    let o = run(&home.join("blocked"), &["check", "a2-open-loop-forward"]);
    assert!(!o.status.success(), "{}", said(&o));
    let text = said(&o);
    assert!(text.contains("cannot unpack the built-in scenarios") && text.contains("blocked"), "{text}");
    assert!(!text.contains("stale") && !text.contains("using the shipped"), "{text}");
    let o = run(&home.join("blocked"), &["list"]);
    assert!(!o.status.success() && said(&o).contains("cannot unpack"), "{}", said(&o));

    let data = home.join("data");
    let o = run(&data, &["list"]);
    assert!(o.status.success(), "{}", said(&o));
    let file = data.join("tacit-0.1.0/scenarios/mobile/a2-open-loop-forward.toml");
    let shipped = std::fs::read_to_string(scenarios().join("mobile/a2-open-loop-forward.toml")).unwrap();
    let edit = shipped.replacen("description = \"", "description = \"EDITED ", 1);
    std::fs::write(&file, &edit).unwrap();
    let o = run(&data, &["list"]);
    assert!(o.status.success(), "{}", said(&o));
    let aside = file.with_extension("toml.edited");
    assert_eq!(std::fs::read_to_string(&aside).unwrap(), edit, "the edit is kept");
    assert_eq!(std::fs::read_to_string(&file).unwrap(), shipped, "the name runs what was shipped");
    let text = said(&o);
    assert!(text.contains(&file.display().to_string()) && text.contains(&aside.display().to_string()), "{text}");
    let _ = std::fs::remove_dir_all(&home);
}
