//! `tacit run --trace-format parquet|both`: trace.parquet holds trace.csv's columns, in its order,
//! with its values (Float64, the status words UInt32), each field's unit and meaning as in
//! trace.columns.json, and the scenario, kind and version as file metadata; for one scenario of each
//! family (A, a 1-D manipulator, an arm). A write that fails names the file, and leaves no
//! trace.parquet behind.

use arrow_array::{Array, Float64Array, RecordBatchReader, UInt32Array};
use arrow_schema::DataType;
use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use std::path::{Path, PathBuf};
use tacit_sim::output::trace::TraceFormat;
use tacit_sim::{LinkKind, RunOptions};

/// A fresh output folder for one test.
fn out_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tacit-parquet-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// Runs the shipped file `rel` (under scenarios/) for `duration` s into `dir`, every `every`-th
/// tick traced in `format`.
fn run(rel: &str, duration: &str, dir: &Path, every: u64, format: TraceFormat) -> Result<Vec<PathBuf>, String> {
    let path = tacit_sim::default_scenario_dir().join(rel);
    let text = std::fs::read_to_string(&path).unwrap();
    let line = text.lines().find(|l| l.starts_with("duration_s")).expect("a duration_s line");
    let text = text.replacen(line, &format!("duration_s = {duration}"), 1);
    let sc = tacit_sim::dispatch::parse(&text, rel).unwrap_or_else(|e| panic!("{e}"));
    let mut opts = RunOptions::in_memory(LinkKind::InProc);
    opts.out = Some(dir.to_path_buf());
    opts.trace_every = every;
    opts.trace_format = format;
    sc.run(&opts).map(|o| o.files).map_err(|e| format!("{e:#}"))
}

/// trace.csv: its header and its columns, parsed as f64 (`NaN` for NaN).
fn read_csv(p: &Path) -> (Vec<String>, Vec<Vec<f64>>) {
    let text = std::fs::read_to_string(p).unwrap();
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols = vec![Vec::new(); header.len()];
    for l in lines {
        let f: Vec<&str> = l.split(',').collect();
        assert_eq!(f.len(), header.len(), "{l}");
        for (c, v) in cols.iter_mut().zip(f) {
            c.push(v.parse::<f64>().unwrap_or_else(|e| panic!("{v}: {e}")));
        }
    }
    (header, cols)
}

/// What trace.parquet holds: each field's name, type and metadata, each column as f64, and the
/// file's key-value metadata.
struct Table {
    fields: Vec<(String, DataType, std::collections::HashMap<String, String>)>,
    cols: Vec<Vec<f64>>,
    meta: std::collections::HashMap<String, String>,
}

fn read_parquet(p: &Path) -> Table {
    let b = ParquetRecordBatchReaderBuilder::try_new(std::fs::File::open(p).unwrap()).unwrap();
    let meta = b
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|kv| kv.iter().map(|k| (k.key.clone(), k.value.clone().unwrap_or_default())).collect())
        .unwrap_or_default();
    let reader = b.build().unwrap();
    let schema = reader.schema();
    let fields: Vec<_> =
        schema.fields().iter().map(|f| (f.name().clone(), f.data_type().clone(), f.metadata().clone())).collect();
    let mut cols = vec![Vec::new(); fields.len()];
    for batch in reader {
        let batch = batch.unwrap();
        for (k, c) in batch.columns().iter().enumerate() {
            assert_eq!(c.null_count(), 0, "{}", fields[k].0);
            if let Some(a) = c.as_any().downcast_ref::<Float64Array>() {
                cols[k].extend(a.values().iter().copied());
            } else if let Some(a) = c.as_any().downcast_ref::<UInt32Array>() {
                cols[k].extend(a.values().iter().map(|v| *v as f64));
            } else {
                panic!("column {} is {}", fields[k].0, c.data_type());
            }
        }
    }
    Table { fields, cols, meta }
}

/// The run's trace.parquet against its trace.csv and trace.columns.json: same names, order and
/// values (bit for bit, NaN = NaN), typed and described as the sidecar says. Returns the row count.
fn check_against_csv(dir: &Path, scenario: &str) -> usize {
    let (header, csv) = read_csv(&dir.join("trace.csv"));
    let t = read_parquet(&dir.join("trace.parquet"));
    let names: Vec<&String> = t.fields.iter().map(|f| &f.0).collect();
    assert_eq!(names, header.iter().collect::<Vec<_>>(), "the columns and their order");
    let sidecar: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("trace.columns.json")).unwrap()).unwrap();
    for (k, (name, ty, meta)) in t.fields.iter().enumerate() {
        let d = &sidecar["columns"][k];
        assert_eq!(d["name"], name.as_str());
        assert_eq!(meta.get("unit").map(String::as_str), d["unit"].as_str(), "{name}'s unit");
        assert_eq!(meta.get("meaning").map(String::as_str), d["meaning"].as_str(), "{name}'s meaning");
        let want = if d["unit"] == "bits" { DataType::UInt32 } else { DataType::Float64 };
        assert_eq!(ty, &want, "{name}'s type");
        assert_eq!(t.cols[k].len(), csv[k].len(), "{name}'s rows");
        for (i, (a, b)) in t.cols[k].iter().zip(&csv[k]).enumerate() {
            assert!(a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()), "{name} row {i}: {a} ≠ CSV's {b}");
        }
    }
    assert!(header.iter().any(|h| h.starts_with("status_")), "a status column to check");
    assert_eq!(t.meta.get("tacit.scenario").map(String::as_str), Some(scenario));
    assert_eq!(t.meta.get("tacit.kind"), sidecar["kind"].as_str().map(String::from).as_ref());
    assert_eq!(t.meta.get("tacit.version").map(String::as_str), Some(env!("CARGO_PKG_VERSION")));
    let embedded: serde_json::Value = serde_json::from_str(&t.meta["tacit.columns"]).unwrap();
    assert_eq!(embedded, sidecar, "trace.columns.json in the file's metadata");
    csv[0].len()
}

#[test]
fn scenario_a_parquet_equals_its_csv() {
    let dir = out_dir("a5");
    let files = run("mobile/a5-closed-loop-backward-pos-1khz.toml", "2.0", &dir, 1, TraceFormat::Both).unwrap();
    assert!(files.contains(&dir.join("trace.parquet")) && files.contains(&dir.join("trace.csv")), "{files:?}");
    // The commands are f32: read back as the f64 of the CSV's digits, not f32's widening.
    assert_eq!(check_against_csv(&dir, "a5-closed-loop-backward-pos-1khz"), 2000);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_one_d_manipulator_parquet_equals_its_csv_thinned_alike() {
    let dir = out_dir("b1");
    run("manipulator/b1-sinusoid-1d.toml", "1.0", &dir, 7, TraceFormat::Both).unwrap();
    // Every 7th of 1,000 ticks and the last: 143 + 1.
    assert_eq!(check_against_csv(&dir, "b1-sinusoid-1d"), 144);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_arm_parquet_equals_its_csv() {
    let dir = out_dir("b2");
    run("manipulator/b2-planar-transport.toml", "0.5", &dir, 1, TraceFormat::Both).unwrap();
    assert_eq!(check_against_csv(&dir, "b2-planar-transport"), 500);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn parquet_alone_writes_no_csv_and_csv_alone_no_parquet() {
    let dir = out_dir("alone");
    let files = run("mobile/a5-closed-loop-backward-pos-1khz.toml", "0.3", &dir, 1, TraceFormat::Parquet).unwrap();
    assert!(files.contains(&dir.join("trace.parquet")), "{files:?}");
    assert!(!dir.join("trace.csv").exists());
    assert_eq!(read_parquet(&dir.join("trace.parquet")).cols[0].len(), 300);
    let manifest = std::fs::read_to_string(dir.join(".tacit-outputs")).unwrap();
    assert!(manifest.lines().any(|l| l == "trace.parquet"), "{manifest}");
    // The next run, CSV only, removes the earlier run's trace.parquet.
    run("mobile/a5-closed-loop-backward-pos-1khz.toml", "0.3", &dir, 1, TraceFormat::Csv).unwrap();
    assert!(dir.join("trace.csv").exists() && !dir.join("trace.parquet").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_trace_parquet_that_cannot_be_created_names_its_path() {
    let dir = out_dir("blocked");
    std::fs::create_dir_all(dir.join("trace.parquet")).unwrap();
    let kind = tacit_sim::mobile::trace::TRACE;
    let header = tacit_sim::mobile::trace::TRACE_COLUMNS.map(String::from);
    let mut files = Vec::new();
    let e = tacit_sim::output::parquet::ParquetTrace::create(&dir, &mut files, (kind, &header), "x").err().unwrap();
    let msg = format!("{e:#}");
    assert!(msg.contains(&format!("cannot create {}", dir.join("trace.parquet").display())), "{msg}");
    assert!(files.is_empty(), "{files:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Set in the child process [`a_write_that_fails_leaves_no_trace_parquet`] starts.
const CHILD: &str = "TACIT_PARQUET_CHILD_DIR";

/// A file size limit of 64 KiB (RLIMIT_FSIZE; SIGXFSZ ignored, so a write past it fails with
/// EFBIG as on a full disk) in a child process of this test binary: the run into a folder that
/// held an earlier run fails naming trace.parquet, and the folder is left with `FAILED` and no
/// trace.parquet, no partial folder.
#[test]
fn a_write_that_fails_leaves_no_trace_parquet() {
    if let Some(dir) = std::env::var_os(CHILD) {
        // The child: the limit, then the run.
        let dir = PathBuf::from(dir);
        let lim = libc::rlimit { rlim_cur: 64 * 1024, rlim_max: 64 * 1024 };
        // SAFETY: plain system calls on this process's own limits and signal disposition.
        unsafe {
            libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
            assert_eq!(libc::setrlimit(libc::RLIMIT_FSIZE, &lim), 0);
        }
        let e = run("mobile/a5-closed-loop-backward-pos-1khz.toml", "20.0", &dir, 1, TraceFormat::Parquet)
            .expect_err("a 20 s trace is past 64 KiB");
        let msg = e;
        assert!(msg.contains("writing trace.parquet") && msg.contains("File too large"), "{msg}");
        return;
    }
    let dir = out_dir("efbig");
    // An earlier run's outputs, which a failed run that began replaces with FAILED.
    run("mobile/a5-closed-loop-backward-pos-1khz.toml", "0.1", &dir, 1, TraceFormat::Both).unwrap();
    assert!(dir.join("trace.parquet").exists());
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "a_write_that_fails_leaves_no_trace_parquet", "--nocapture", "--test-threads", "1"])
        .env(CHILD, &dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success() && text.contains("1 passed"), "the child run: {text}");
    let left: Vec<String> =
        std::fs::read_dir(&dir).unwrap().flatten().map(|e| e.file_name().to_string_lossy().into_owned()).collect();
    assert!(
        !left.iter().any(|n| n == "trace.parquet" || n == "trace.csv" || n.starts_with(".tacit-partial")),
        "{left:?}"
    );
    let failed = std::fs::read_to_string(dir.join("FAILED")).unwrap();
    assert!(failed.contains("writing trace.parquet"), "{failed}");
    let _ = std::fs::remove_dir_all(&dir);
}
