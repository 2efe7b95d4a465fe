//! A sweep's files: the CSV and its JSON sidecar, one shard's or the whole study's, their merge, and the figure.

use super::evaluate::flag;
use super::*;

/// The CSV header of a study.
pub fn header(spec: &Spec) -> Result<Vec<String>> {
    let mut h = vec!["index".to_string()];
    h.extend(spec.params.iter().map(|p| p.key.clone()));
    h.extend(spec.metrics()?.iter().map(|s| s.to_string()));
    h.push("claims_hold".into());
    h.push("error".into());
    Ok(h)
}

/// One row of a study's CSV, under [`header`] (`n_metrics`: the kind's metric columns).
pub fn record(r: &Row, n_metrics: usize) -> Vec<String> {
    let mut rec = vec![r.index.to_string()];
    rec.extend(r.values.iter().map(|v| v.to_string()));
    match &r.outcome {
        Ok(o) => {
            rec.extend(o.metrics.iter().map(|v| v.to_string()));
            rec.push(o.claims_hold.to_string());
            rec.push(String::new());
        }
        Err(e) => {
            rec.extend(std::iter::repeat_n(String::new(), n_metrics));
            rec.push(String::new());
            rec.push(e.clone());
        }
    }
    rec
}

/// File stem of a shard's CSV and JSON.
pub fn shard_stem(shard: Shard) -> String {
    if shard.count == 1 {
        "sweep".into()
    } else {
        format!("sweep-{}-of-{}", shard.index + 1, shard.count)
    }
}

/// Writes `<stem>.csv` and `<stem>.json` (the spec and the shard) into `dir`.
pub fn write(dir: &Path, spec: &Spec, shard: Shard, rows: &[Row]) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let stem = shard_stem(shard);
    let csv_path = dir.join(format!("{stem}.csv"));
    let n_metrics = spec.metrics()?.len();
    let mut w = csv::Writer::from_path(&csv_path).with_context(|| format!("cannot create {}", csv_path.display()))?;
    w.write_record(header(spec)?)?;
    for r in rows {
        w.write_record(record(r, n_metrics))?;
    }
    w.flush().with_context(|| format!("cannot write {}", csv_path.display()))?;
    let json_path = dir.join(format!("{stem}.json"));
    let meta = ShardFile { spec: spec.clone(), shard, points: rows.len() };
    std::fs::write(&json_path, serde_json::to_string_pretty(&meta)?)
        .with_context(|| format!("cannot write {}", json_path.display()))?;
    Ok(vec![csv_path, json_path])
}

/// The sidecar of a shard's CSV.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct ShardFile {
    pub spec: Spec,
    pub shard: Shard,
    pub points: usize,
}

/// Reads rows back from a study CSV.
pub fn read(csv_path: &Path, spec: &Spec) -> Result<Vec<Row>> {
    let mut rd = csv::Reader::from_path(csv_path).with_context(|| format!("cannot read {}", csv_path.display()))?;
    let want = header(spec)?;
    let got: Vec<String> = rd.headers()?.iter().map(str::to_string).collect();
    if got != want {
        bail!("{}: its columns {:?} are not this study's {:?}", csv_path.display(), got, want);
    }
    let np = spec.params.len();
    let nm = spec.metrics()?.len();
    let mut rows = Vec::new();
    for (line, rec) in rd.records().enumerate() {
        let rec = rec?;
        let at = |i: usize| rec.get(i).unwrap_or("");
        let num = |i: usize| -> Result<f64> {
            at(i).parse().map_err(|_| anyhow!("{} row {}: `{}` is not a number", csv_path.display(), line + 2, at(i)))
        };
        let index: usize = at(0).parse().map_err(|_| anyhow!("{} row {}: bad index", csv_path.display(), line + 2))?;
        let values = (1..=np).map(num).collect::<Result<Vec<_>>>()?;
        let error = at(np + nm + 2);
        let outcome = if error.is_empty() {
            Ok(Outcome {
                metrics: (np + 1..=np + nm).map(num).collect::<Result<Vec<_>>>()?,
                claims_hold: at(np + nm + 1) == "true",
            })
        } else {
            Err(error.to_string())
        };
        rows.push(Row { index, values, outcome });
    }
    Ok(rows)
}

/// Joins the shards of one study (their CSV files, each with its JSON sidecar): every shard present
/// once, all of the same spec, every point exactly once.
pub fn merge(csvs: &[PathBuf]) -> Result<(Spec, Vec<Row>)> {
    let mut spec: Option<Spec> = None;
    let mut count = None;
    let mut seen_shards = Vec::new();
    let mut rows = Vec::new();
    for c in csvs {
        let j = c.with_extension("json");
        let meta: ShardFile = serde_json::from_str(
            &std::fs::read_to_string(&j)
                .with_context(|| format!("cannot read {} (the shard's sidecar)", j.display()))?,
        )
        .with_context(|| format!("{}: not a shard sidecar", j.display()))?;
        match &spec {
            None => spec = Some(meta.spec.clone()),
            Some(s) if *s != meta.spec => {
                bail!("{}: a shard of a different study (scenario, grid or seed)", c.display())
            }
            _ => {}
        }
        if *count.get_or_insert(meta.shard.count) != meta.shard.count {
            bail!("{}: shard {} does not match the other shards' count", c.display(), meta.shard);
        }
        if seen_shards.contains(&meta.shard.index) {
            bail!("{}: shard {} given twice", c.display(), meta.shard);
        }
        seen_shards.push(meta.shard.index);
        let got = read(c, &meta.spec)?;
        if got.len() != meta.points {
            bail!("{}: {} rows, its sidecar says {}", c.display(), got.len(), meta.points);
        }
        rows.extend(got);
    }
    let spec = spec.ok_or_else(|| anyhow!("no shard files given"))?;
    let count = count.unwrap_or(1);
    let missing: Vec<String> =
        (0..count).filter(|i| !seen_shards.contains(i)).map(|i| format!("{}/{count}", i + 1)).collect();
    if !missing.is_empty() {
        bail!("shards missing: {}", missing.join(", "));
    }
    rows.sort_by_key(|r| r.index);
    for (i, r) in rows.iter().enumerate() {
        if r.index != i {
            bail!("point {i} is missing or duplicated (found {})", r.index);
        }
    }
    if rows.len() != spec.total() {
        bail!("{} points, the grid has {}", rows.len(), spec.total());
    }
    Ok((spec, rows))
}

/// A plot of `metric` against the first parameter, one line per combination of the others (at most 8).
pub fn figure(spec: &Spec, rows: &[Row], metric: &str) -> Result<crate::output::figure::Figure> {
    use crate::output::figure::{Figure, Panel, Series, Style};
    let names = spec.metrics()?;
    let col = match metric {
        "claims_hold" => None,
        m => Some(names.iter().position(|x| *x == m).ok_or_else(|| {
            anyhow!("no metric `{m}` for this scenario; choose one of: {}, claims_hold", names.join(", "))
        })?),
    };
    // The first parameter is the figure's x axis: a value beyond what an axis can show is named here,
    // before any point runs (`tacit sweep` asks for the figure of no rows first).
    if let Some(v) = spec.params[0].values.iter().find(|v| v.abs() > crate::output::canvas::AXIS_LIMIT) {
        bail!(
            "--param {}: the first parameter is the figure's x axis, and {} is beyond the ±{} an axis can show; \
             sweep it as a later --param, or over a smaller range",
            spec.params[0].key,
            crate::input::num(*v),
            crate::input::num(crate::output::canvas::AXIS_LIMIT)
        );
    }
    // (the other parameters' values, the line's points)
    type Line = (Vec<f64>, Vec<(f64, f64)>);
    let mut groups: Vec<Line> = Vec::new();
    for r in rows {
        let Ok(o) = &r.outcome else { continue };
        let y = match col {
            Some(c) => o.metrics[c],
            None => flag(o.claims_hold),
        };
        let rest = r.values[1..].to_vec();
        match groups.iter_mut().find(|g| g.0 == rest) {
            Some(g) => g.1.push((r.values[0], y)),
            None => groups.push((rest, vec![(r.values[0], y)])),
        }
    }
    let x_label = key_label(&spec.params[0].key);
    let y_label = metric_label(metric);
    let mut panel = Panel::new(&format!("{y_label} over {x_label}"), &x_label, &y_label);
    let lines = groups.len();
    for (rest, pts) in groups.into_iter().take(8) {
        let label =
            spec.params[1..].iter().zip(&rest).map(|(p, v)| key_value_label(&p.key, *v)).collect::<Vec<_>>().join(", ");
        panel.series.push(Series::new(&label, if pts.len() == 1 { Style::Markers } else { Style::Line }, pts));
    }
    let p0 = &spec.params[0].values;
    panel.log_x = p0.len() > 2 && p0.iter().all(|v| *v > 0.0) && p0[p0.len() - 1] / p0[0] > 50.0;
    let caption = format!(
        "Sweep of {} ({} points){}",
        spec.scenario,
        spec.total(),
        if lines > 8 { format!("; the first 8 of {lines} lines") } else { String::new() }
    );
    Ok(Figure::new("sweep", None, &caption, vec![panel]))
}
