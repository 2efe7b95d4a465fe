//! `tacit sweep`: sharded and merged to the unsharded study, and its bad parameters refused by name.

use std::path::{Path, PathBuf};

mod common;
use common::{short_a1, tacit};

fn temp_dir(name: &str) -> PathBuf {
    common::temp_dir("sweep", name)
}

/// `tacit sweep` in two shards and `tacit sweep-merge` give the same CSV as one unsharded sweep.
#[test]
fn sweep_in_shards_merges_to_the_unsharded_study() {
    let dir = temp_dir("sweep");
    // A1 over its first 12 s, where ρ_f has narrowed to about 0.2 N.
    let text = std::fs::read_to_string(short_a1(&dir)).unwrap().replace("duration_s = 2.0", "duration_s = 12.0");
    let sc = dir.join("a1-12s.toml");
    std::fs::write(&sc, text).unwrap();
    let sweep = |extra: &[&str], out: &Path| {
        let mut c = tacit();
        c.args(["sweep"]).arg(&sc).args([
            "--param",
            "follower.k_f_mps=0.1..0.3:3",
            "--param",
            "sim.control_rate_hz=1000,5000",
        ]);
        c.args(extra).arg("--out").arg(out);
        let o = c.output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let whole = dir.join("whole");
    let text = sweep(&[], &whole);
    assert!(text.contains("6 points"), "{text}");
    let shards = dir.join("shards");
    sweep(&["--shard", "1/2"], &shards);
    sweep(&["--shard", "2/2"], &shards);
    let merge = |files: &[&str]| {
        let mut c = tacit();
        c.arg("sweep-merge");
        for f in files {
            c.arg(shards.join(f));
        }
        c.output().unwrap()
    };
    let lone = merge(&["sweep-1-of-2.csv"]);
    assert!(!lone.status.success());
    assert!(String::from_utf8_lossy(&lone.stderr).contains("shards missing: 2/2"));
    let ok = merge(&["sweep-2-of-2.csv", "sweep-1-of-2.csv"]);
    assert!(ok.status.success(), "{}", String::from_utf8_lossy(&ok.stderr));
    let a = std::fs::read_to_string(whole.join("sweep.csv")).unwrap();
    let b = std::fs::read_to_string(shards.join("sweep.csv")).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.lines().count(), 7);
    // At 1 kHz the thesis's gains break the funnel; at 5 kHz they hold.
    let rows: Vec<Vec<&str>> = a.lines().skip(1).map(|l| l.split(',').collect()).collect();
    assert_eq!(rows[0][1..3], ["0.1", "1000"]);
    assert_ne!(rows[0][3], "0", "funnel violations at 1 kHz");
    assert_eq!(rows[1][3], "0", "no violations at 5 kHz");
    assert!(whole.join("sweep.png").is_file() && whole.join("sweep.svg").is_file());
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn sweep_refuses_unknown_keys_and_bad_grids_by_name() {
    let dir = temp_dir("sweep-bad");
    let sc = short_a1(&dir);
    for (param, says) in [
        ("follower.k_f=0.1..0.2:2", "no key `k_f` under `follower`"),
        ("follower.k_f_mps=0.1..0.2", "missing the count"),
        ("follower.k_f_mps=-1,0.1", "k_f_mps"),
        ("sim.substeps=1.5", "integer"),
    ] {
        let o = tacit().arg("sweep").arg(&sc).args(["--param", param, "--out"]).arg(&dir).output().unwrap();
        assert!(!o.status.success(), "{param} was accepted");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{param}: {err}");
    }
    let _ = std::fs::remove_dir_all(dir);
}
