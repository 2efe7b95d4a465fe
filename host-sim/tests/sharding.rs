//! A sweep split over many machines (issue 14): `--shard env` takes the shard from a batch
//! scheduler's array task, and the shipped examples (GNU parallel on one machine, a Slurm array)
//! end in a `sweep-merge` equal to the unsharded study.

use std::path::{Path, PathBuf};
use std::process::Command;
use tacit_sim::commands::sweep::Shard;

fn env<'a>(vars: &'a [(&'a str, &'a str)]) -> impl Fn(&str) -> Option<String> + 'a {
    move |k| vars.iter().find(|(n, _)| *n == k).map(|(_, v)| v.to_string())
}

#[test]
fn the_shard_comes_from_slurm_grid_engine_or_tacit_shard() {
    let slurm = [("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4"), ("SLURM_ARRAY_TASK_MIN", "1")];
    assert_eq!(Shard::from_env_with(env(&slurm)), Ok(Shard { index: 2, count: 4 }));
    // An array 0-15: task 0 is the first shard of 16.
    let zero = [("SLURM_ARRAY_TASK_ID", "0"), ("SLURM_ARRAY_TASK_MIN", "0"), ("SLURM_ARRAY_TASK_MAX", "15")];
    assert_eq!(Shard::from_env_with(env(&zero)), Ok(Shard { index: 0, count: 16 }));
    // --array=10-30:10 is tasks 10, 20, 30.
    let stepped = [
        ("SLURM_ARRAY_TASK_ID", "20"),
        ("SLURM_ARRAY_TASK_MIN", "10"),
        ("SLURM_ARRAY_TASK_STEP", "10"),
        ("SLURM_ARRAY_TASK_COUNT", "3"),
    ];
    assert_eq!(Shard::from_env_with(env(&stepped)), Ok(Shard { index: 1, count: 3 }));
    let sge = [("SGE_TASK_ID", "5"), ("SGE_TASK_FIRST", "1"), ("SGE_TASK_LAST", "8"), ("SGE_TASK_STEPSIZE", "1")];
    assert_eq!(Shard::from_env_with(env(&sge)), Ok(Shard { index: 4, count: 8 }));
    // TACIT_SHARD wins over the scheduler's variables.
    let both = [("TACIT_SHARD", "2/5"), ("SLURM_ARRAY_TASK_ID", "3"), ("SLURM_ARRAY_TASK_COUNT", "4")];
    assert_eq!(Shard::from_env_with(env(&both)), Ok(Shard { index: 1, count: 5 }));
    // Refusals, each naming what is wrong.
    let cases: [(&[(&str, &str)], &str); 5] = [
        (&[], "no array task in the environment"),
        (&[("SLURM_ARRAY_TASK_ID", "3")], "neither COUNT nor MAX"),
        (&[("SLURM_ARRAY_TASK_ID", "9"), ("SLURM_ARRAY_TASK_COUNT", "4")], "task 9 is not one of the 4 tasks"),
        (&[("SLURM_ARRAY_TASK_ID", "x"), ("SLURM_ARRAY_TASK_COUNT", "4")], "SLURM_ARRAY_TASK_ID=x: not a whole number"),
        (&[("TACIT_SHARD", "0/4")], "TACIT_SHARD=`0/4`: expected i/N"),
    ];
    for (vars, want) in cases {
        let e = Shard::from_env_with(env(vars)).unwrap_err();
        assert!(e.contains(want), "{vars:?}: `{e}` does not say `{want}`");
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-shard-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

const STUDY: [&str; 5] = [
    "scenarios/mobile/a1-follower-manoeuvres-1khz.toml",
    "--param",
    "follower.k_f_mps=0.1..0.5:3",
    "--param",
    "follower.rho_f_inf_n=0.5,1",
];

/// The unsharded study's sweep.csv.
fn unsharded(tag: &str) -> String {
    let out = scratch(&format!("whole-{tag}"));
    let st = Command::new(env!("CARGO_BIN_EXE_tacit"))
        .current_dir(root())
        .arg("sweep")
        .args(STUDY)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    assert!(st.success());
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let _ = std::fs::remove_dir_all(out);
    csv
}

#[test]
fn the_slurm_array_script_runs_one_shard_per_task_and_merges_to_the_whole_study() {
    let out = scratch("slurm");
    // The array's tasks 1..3, one after another, each with the variables Slurm sets.
    for id in 1..=3 {
        let st = Command::new("bash")
            .current_dir(root())
            .arg("tools/cluster/sweep-slurm.sbatch")
            .args(STUDY)
            .env("TACIT", env!("CARGO_BIN_EXE_tacit"))
            .env("OUT", &out)
            .env_remove("TACIT_SHARD")
            .env("SLURM_ARRAY_TASK_ID", id.to_string())
            .env("SLURM_ARRAY_TASK_MIN", "1")
            .env("SLURM_ARRAY_TASK_COUNT", "3")
            .env("SLURM_CPUS_PER_TASK", "1")
            .status()
            .unwrap();
        assert!(st.success(), "task {id}");
        assert!(out.join(format!("sweep-{id}-of-3.csv")).is_file(), "task {id} wrote no shard");
    }
    let shards: Vec<PathBuf> = (1..=3).map(|i| out.join(format!("sweep-{i}-of-3.csv"))).collect();
    let st = Command::new(env!("CARGO_BIN_EXE_tacit")).arg("sweep-merge").args(&shards).status().unwrap();
    assert!(st.success());
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), unsharded("slurm"));
    let _ = std::fs::remove_dir_all(out);
}

#[test]
fn the_gnu_parallel_example_merges_to_the_whole_study() {
    let have = Command::new("parallel").arg("--version").output().is_ok_and(|o| o.status.success());
    if !have {
        // CI installs it (cargo xtask setup): there, a missing parallel is a failure.
        assert!(std::env::var("CI").is_err(), "GNU parallel is not installed (apt-get install parallel)");
        eprintln!("skipped: GNU parallel is not installed");
        return;
    }
    let out = scratch("parallel");
    let st = Command::new("bash")
        .current_dir(root())
        .arg("tools/cluster/sweep-parallel.sh")
        .arg("3")
        .arg(&out)
        .args(STUDY)
        .env("TACIT", env!("CARGO_BIN_EXE_tacit"))
        .env("RAYON_NUM_THREADS", "1")
        .status()
        .unwrap();
    assert!(st.success());
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), unsharded("parallel"));
    let _ = std::fs::remove_dir_all(out);
}
