//! `trace.mcap` (`tacit run --mcap`): the rows of `trace.csv` as typed MCAP channels, for Foxglove.
//!
//! Every message is JSON with a JSON Schema. The trace's columns go to plain channels (`/state`,
//! `/forces`, `/funnels`, `/commands`, `/status`, …; field names are the CSV's column names, with
//! `t` in each), and the kinds with a geometry also get Foxglove's well-known schemas: the poses
//! as `foxglove.FrameTransforms` on `/tf` and `foxglove.PoseInFrame`, the scene as
//! `foxglove.SceneUpdate` on `/scene`. Each channel has one message per trace row, logged and
//! published at the row's simulated time in ns.

use crate::output::columns::{self, Cell, TraceKind};
use anyhow::{Context, Result};
use nalgebra::{UnitQuaternion, Vector3};
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// The file's name in the output folder.
pub const FILE: &str = "trace.mcap";

/// The simulated time `t` (s) in ns, as log and publish time.
pub fn nanos(t: f64) -> u64 {
    (t * 1e9).round().max(0.0) as u64
}

/// The channel a trace column goes to (`t` goes to all of them).
pub fn topic_of(name: &str) -> &'static str {
    let starts = |p: &[&str]| p.iter().any(|s| name.starts_with(s));
    if starts(&["status"]) {
        "/status"
    } else if starts(&["U_", "u_", "r_"]) {
        "/commands"
    } else if starts(&["F_"]) || name == "F" || name == "T" {
        "/forces"
    } else if starts(&["xi", "rho"]) {
        "/funnels"
    } else if starts(&["p_o", "v_o", "m_hat"]) {
        "/object"
    } else if starts(&["p_d", "e_"]) {
        "/estimation"
    } else {
        "/state"
    }
}

/// A channel of trace columns: its id and the row indices of its fields.
struct Signals {
    id: u16,
    cells: Vec<usize>,
}

/// An open `trace.mcap`: the trace's column channels, and any other JSON channel a kind adds.
pub struct McapLog {
    w: mcap::Writer<BufWriter<std::fs::File>>,
    header: Vec<String>,
    signals: Vec<Signals>,
    sequence: BTreeMap<u16, u32>,
    buf: Vec<u8>,
    /// Scratch for one row's cells.
    row: Vec<Cell>,
}

impl McapLog {
    /// Creates `dir/trace.mcap` for a `kind` trace with `header`, with one channel per group of
    /// columns (see [`topic_of`]); notes the file in `files`.
    pub fn create(dir: &Path, files: &mut Vec<PathBuf>, kind: TraceKind, header: &[String]) -> Result<McapLog> {
        let path = dir.join(FILE);
        let file = std::fs::File::create(&path).with_context(|| format!("cannot create {}", path.display()))?;
        files.push(path.clone());
        let opts = mcap::WriteOptions::new().profile("").compression_threads(0);
        let w = opts.create(BufWriter::with_capacity(1 << 20, file))?;
        let mut log = McapLog {
            w,
            header: header.to_vec(),
            signals: Vec::new(),
            sequence: BTreeMap::new(),
            buf: Vec::with_capacity(4096),
            row: Vec::new(),
        };
        let mut topics: Vec<&'static str> = Vec::new();
        for n in header.iter().filter(|n| *n != "t") {
            if !topics.contains(&topic_of(n)) {
                topics.push(topic_of(n));
            }
        }
        for topic in topics {
            let cells: Vec<usize> =
                (0..header.len()).filter(|&k| header[k] == "t" || topic_of(&header[k]) == topic).collect();
            let schema = signal_schema(kind, topic, cells.iter().map(|&k| header[k].as_str()))?;
            let id = log.channel(topic, &schema)?;
            log.signals.push(Signals { id, cells });
        }
        Ok(log)
    }

    /// Adds a JSON channel on `topic` whose messages follow `schema` (its `title` names it).
    pub fn channel(&mut self, topic: &str, schema: &Value) -> Result<u16> {
        let name = schema["title"].as_str().unwrap_or(topic).to_string();
        let data = serde_json::to_vec(schema)?;
        let sid = self.w.add_schema(&name, "jsonschema", &data)?;
        Ok(self.w.add_channel(sid, topic, "json", &BTreeMap::new())?)
    }

    fn put(&mut self, channel: u16, ns: u64) -> Result<()> {
        let seq = self.sequence.entry(channel).or_insert(0);
        *seq += 1;
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: *seq, log_time: ns, publish_time: ns };
        Ok(self.w.write_to_known_channel(&header, &self.buf)?)
    }

    /// Writes `msg` on `channel` at `ns`.
    pub fn json(&mut self, channel: u16, ns: u64, msg: &impl serde::Serialize) -> Result<()> {
        self.buf.clear();
        serde_json::to_writer(&mut self.buf, msg)?;
        self.put(channel, ns)
    }

    /// Writes one trace row (cells in header order) on the column channels.
    pub fn row(&mut self, ns: u64, row: &[Cell]) -> Result<()> {
        anyhow::ensure!(
            row.len() == self.header.len(),
            "a trace row of {} cells for {} columns",
            row.len(),
            self.header.len()
        );
        for s in 0..self.signals.len() {
            self.buf.clear();
            self.buf.push(b'{');
            for (j, &k) in self.signals[s].cells.iter().enumerate() {
                if j > 0 {
                    self.buf.push(b',');
                }
                self.buf.push(b'"');
                self.buf.extend_from_slice(self.header[k].as_bytes());
                self.buf.extend_from_slice(b"\":");
                row[k].json(&mut self.buf);
            }
            self.buf.push(b'}');
            self.put(self.signals[s].id, ns)?;
        }
        Ok(())
    }

    /// Writes the row that `cells` puts into the scratch buffer.
    pub fn row_with(&mut self, ns: u64, cells: impl FnOnce(&mut Vec<Cell>)) -> Result<()> {
        let mut row = std::mem::take(&mut self.row);
        cells(&mut row);
        let r = self.row(ns, &row);
        self.row = row;
        r
    }

    /// Writes the summary and footer; the file is complete.
    pub fn finish(mut self) -> Result<()> {
        self.w.finish()?;
        Ok(())
    }
}

/// The JSON Schema of a column channel: each field a number (null for NaN), the status words
/// integers, each described with its unit from [`columns::column`].
fn signal_schema<'a>(kind: TraceKind, topic: &str, names: impl Iterator<Item = &'a str>) -> Result<Value> {
    let mut props = serde_json::Map::new();
    let mut required = Vec::new();
    for n in names {
        let c = columns::column(kind, n).with_context(|| format!("trace column {n:?} has no unit"))?;
        let ty = if n.starts_with("status") { json!("integer") } else { json!(["number", "null"]) };
        props.insert(n.to_string(), json!({"type": ty, "description": format!("{} ({})", c.meaning, c.unit)}));
        required.push(n.to_string());
    }
    let name: String = topic.trim_start_matches('/').split('_').map(capitalised).collect();
    Ok(json!({
        "$schema": "https://json-schema.org/draft/2020-12/schema",
        "title": format!("tacit.{}.{name}", kind.name().replace('-', "_")),
        "description": format!("{} of a {} run, one message per trace.csv row", topic, kind.name()),
        "type": "object",
        "properties": props,
        "required": required,
    }))
}

fn capitalised(s: &str) -> String {
    let mut c = s.chars();
    c.next().map(|f| f.to_uppercase().chain(c).collect()).unwrap_or_default()
}

pub mod foxglove;

/// The robots' colours: the leader blue, the follower vermilion (Okabe–Ito), the object grey.
pub const LEADER: [f64; 4] = [0.0, 0.447, 0.698, 1.0];
pub const FOLLOWER: [f64; 4] = [0.835, 0.369, 0.0, 1.0];
pub const OBJECT: [f64; 4] = [0.35, 0.35, 0.35, 1.0];

pub fn yaw(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn columns_go_to_their_channels_with_t_in_each_and_read_back() {
        let dir = std::env::temp_dir().join(format!("tacit-mcap-unit-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let header: Vec<String> = ["t", "p_o", "e_est", "rho", "F_l", "U_l", "status_l"].map(String::from).to_vec();
        let mut files = Vec::new();
        let mut log = McapLog::create(
            &dir,
            &mut files,
            crate::output::columns::TraceKind {
                name: "manipulator-1d",
                columns: |_| crate::output::columns::col("1", "a column of the test"),
            },
            &header,
        )
        .unwrap();
        for k in 0..3 {
            let t = k as f64 * 0.001;
            let row = [t, 1.5, -0.25, f64::NAN, 2.0, 3.0].map(Cell::F64);
            log.row(nanos(t), &[&row[..], &[Cell::Word(65536)]].concat()).unwrap();
        }
        assert!(log.row(0, &[Cell::F64(0.0)]).is_err(), "a row of the wrong width is refused");
        log.finish().unwrap();
        assert_eq!(files, vec![dir.join(FILE)]);
        let bytes = std::fs::read(dir.join(FILE)).unwrap();
        let mut by_topic: BTreeMap<String, Vec<(u64, Value)>> = BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            let schema = m.channel.schema.as_ref().expect("every channel has a schema");
            assert_eq!((schema.encoding.as_str(), m.channel.message_encoding.as_str()), ("jsonschema", "json"));
            let v: Value = serde_json::from_slice(&m.data).unwrap();
            by_topic.entry(m.channel.topic.clone()).or_default().push((m.log_time, v));
        }
        let topics: Vec<&str> = by_topic.keys().map(String::as_str).collect();
        assert_eq!(topics, ["/commands", "/estimation", "/forces", "/funnels", "/object", "/status"]);
        let est = &by_topic["/estimation"];
        assert_eq!(est.iter().map(|(ns, _)| *ns).collect::<Vec<_>>(), [0, 1_000_000, 2_000_000]);
        assert_eq!(est[1].1, json!({"t": 0.001, "e_est": -0.25}));
        assert_eq!(by_topic["/funnels"][0].1, json!({"t": 0.0, "rho": null}));
        assert_eq!(by_topic["/status"][2].1, json!({"t": 0.002, "status_l": 65536}));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
