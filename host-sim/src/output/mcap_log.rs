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
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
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

/// Foxglove's well-known types, as JSON Schemas written from their documented field lists, and
/// the values that fill them.
pub mod foxglove {
    use super::*;
    use serde::Serialize;

    fn number() -> Value {
        json!({"type": "number"})
    }

    /// An object type whose every field is required, as in Foxglove's own schemas.
    fn object(title: &str, fields: &[(&str, Value)]) -> Value {
        let props: serde_json::Map<String, Value> = fields.iter().map(|(k, v)| (k.to_string(), v.clone())).collect();
        let required: Vec<&str> = fields.iter().map(|(k, _)| *k).collect();
        json!({"title": title, "type": "object", "properties": props, "required": required})
    }

    fn array(items: Value) -> Value {
        json!({"type": "array", "items": items})
    }

    fn time() -> Value {
        object(
            "time",
            &[
                ("sec", json!({"type": "integer", "minimum": 0})),
                ("nsec", json!({"type": "integer", "minimum": 0, "maximum": 999_999_999})),
            ],
        )
    }

    fn vector3() -> Value {
        object("foxglove.Vector3", &[("x", number()), ("y", number()), ("z", number())])
    }

    fn quaternion() -> Value {
        object("foxglove.Quaternion", &[("x", number()), ("y", number()), ("z", number()), ("w", number())])
    }

    fn pose_type() -> Value {
        object("foxglove.Pose", &[("position", vector3()), ("orientation", quaternion())])
    }

    fn color() -> Value {
        let unit = json!({"type": "number", "minimum": 0, "maximum": 1});
        object("foxglove.Color", &[("r", unit.clone()), ("g", unit.clone()), ("b", unit.clone()), ("a", unit)])
    }

    fn string() -> Value {
        json!({"type": "string"})
    }

    fn boolean() -> Value {
        json!({"type": "boolean"})
    }

    fn with_schema(mut v: Value, description: &str) -> Value {
        v["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        v["description"] = json!(description);
        v
    }

    fn frame_transform() -> Value {
        object(
            "foxglove.FrameTransform",
            &[
                ("timestamp", time()),
                ("parent_frame_id", string()),
                ("child_frame_id", string()),
                ("translation", vector3()),
                ("rotation", quaternion()),
            ],
        )
    }

    /// `foxglove.FrameTransforms`: several frames' transforms at once.
    pub fn frame_transforms_schema() -> Value {
        with_schema(
            object("foxglove.FrameTransforms", &[("transforms", array(frame_transform()))]),
            "An array of FrameTransform messages",
        )
    }

    /// `foxglove.PoseInFrame`.
    pub fn pose_in_frame_schema() -> Value {
        with_schema(
            object("foxglove.PoseInFrame", &[("timestamp", time()), ("frame_id", string()), ("pose", pose_type())]),
            "A timestamped pose for an object or reference frame in 3D space",
        )
    }

    /// `foxglove.SceneUpdate`, with every primitive array of `SceneEntity`.
    pub fn scene_update_schema() -> Value {
        let duration = object(
            "duration",
            &[("sec", json!({"type": "integer"})), ("nsec", json!({"type": "integer", "minimum": 0}))],
        );
        let points = array(object("foxglove.Point3", &[("x", number()), ("y", number()), ("z", number())]));
        let indices = array(json!({"type": "integer", "minimum": 0}));
        let arrow = object(
            "foxglove.ArrowPrimitive",
            &[
                ("pose", pose_type()),
                ("shaft_length", number()),
                ("shaft_diameter", number()),
                ("head_length", number()),
                ("head_diameter", number()),
                ("color", color()),
            ],
        );
        let cube = object("foxglove.CubePrimitive", &[("pose", pose_type()), ("size", vector3()), ("color", color())]);
        let sphere =
            object("foxglove.SpherePrimitive", &[("pose", pose_type()), ("size", vector3()), ("color", color())]);
        let cylinder = object(
            "foxglove.CylinderPrimitive",
            &[
                ("pose", pose_type()),
                ("size", vector3()),
                ("bottom_scale", number()),
                ("top_scale", number()),
                ("color", color()),
            ],
        );
        let line = object(
            "foxglove.LinePrimitive",
            &[
                (
                    "type",
                    json!({"title": "foxglove.LineType", "type": "integer", "enum": [0, 1, 2], "description": "0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST"}),
                ),
                ("pose", pose_type()),
                ("thickness", number()),
                ("scale_invariant", boolean()),
                ("points", points.clone()),
                ("color", color()),
                ("colors", array(color())),
                ("indices", indices.clone()),
            ],
        );
        let triangles = object(
            "foxglove.TriangleListPrimitive",
            &[
                ("pose", pose_type()),
                ("points", points),
                ("color", color()),
                ("colors", array(color())),
                ("indices", indices),
            ],
        );
        let text = object(
            "foxglove.TextPrimitive",
            &[
                ("pose", pose_type()),
                ("billboard", boolean()),
                ("font_size", number()),
                ("scale_invariant", boolean()),
                ("color", color()),
                ("text", string()),
            ],
        );
        let model = object(
            "foxglove.ModelPrimitive",
            &[
                ("pose", pose_type()),
                ("scale", vector3()),
                ("color", color()),
                ("override_color", boolean()),
                ("url", string()),
                ("media_type", string()),
                ("data", json!({"type": "string", "contentEncoding": "base64"})),
            ],
        );
        let entity = object(
            "foxglove.SceneEntity",
            &[
                ("timestamp", time()),
                ("frame_id", string()),
                ("id", string()),
                ("lifetime", duration),
                ("frame_locked", boolean()),
                ("metadata", array(object("foxglove.KeyValuePair", &[("key", string()), ("value", string())]))),
                ("arrows", array(arrow)),
                ("cubes", array(cube)),
                ("spheres", array(sphere)),
                ("cylinders", array(cylinder)),
                ("lines", array(line)),
                ("triangles", array(triangles)),
                ("texts", array(text)),
                ("models", array(model)),
            ],
        );
        let deletion = object(
            "foxglove.SceneEntityDeletion",
            &[
                ("timestamp", time()),
                ("type", json!({"type": "integer", "enum": [0, 1], "description": "0 MATCHING_ID, 1 ALL"})),
                ("id", string()),
            ],
        );
        with_schema(
            object("foxglove.SceneUpdate", &[("deletions", array(deletion)), ("entities", array(entity))]),
            "An update to the entities displayed in a 3D scene",
        )
    }

    /// A time (or a duration) value.
    #[derive(Serialize)]
    pub struct Time {
        sec: u64,
        nsec: u64,
    }

    /// `ns` as a time value.
    pub fn stamp(ns: u64) -> Time {
        Time { sec: ns / 1_000_000_000, nsec: ns % 1_000_000_000 }
    }

    /// A vector or point value.
    #[derive(Serialize)]
    pub struct Vec3 {
        x: f64,
        y: f64,
        z: f64,
    }

    impl From<&Vector3<f64>> for Vec3 {
        fn from(p: &Vector3<f64>) -> Self {
            Vec3 { x: p.x, y: p.y, z: p.z }
        }
    }

    /// A quaternion value.
    #[derive(Serialize)]
    pub struct Quat {
        x: f64,
        y: f64,
        z: f64,
        w: f64,
    }

    impl From<&UnitQuaternion<f64>> for Quat {
        fn from(q: &UnitQuaternion<f64>) -> Self {
            Quat { x: q.i, y: q.j, z: q.k, w: q.w }
        }
    }

    /// A pose value.
    #[derive(Serialize)]
    pub struct Pose {
        position: Vec3,
        orientation: Quat,
    }

    /// The pose at `p` turned by `q`.
    pub fn pose(p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> Pose {
        Pose { position: p.into(), orientation: q.into() }
    }

    /// An RGBA colour value, each in [0, 1].
    #[derive(Clone, Copy, Serialize)]
    pub struct Color {
        r: f64,
        g: f64,
        b: f64,
        a: f64,
    }

    /// The colour `[r, g, b, a]`.
    pub const fn rgba([r, g, b, a]: [f64; 4]) -> Color {
        Color { r, g, b, a }
    }

    /// An empty array of any element type (JSON `[]`).
    type Empty = [u8; 0];

    /// A transform from `parent_frame_id` to `child_frame_id`.
    #[derive(Serialize)]
    pub struct FrameTransform<'a> {
        timestamp: Time,
        parent_frame_id: &'a str,
        child_frame_id: &'a str,
        translation: Vec3,
        rotation: Quat,
    }

    /// The transform of `child` in `parent` at `ns`: at `p`, turned by `q`.
    pub fn transform<'a>(
        ns: u64,
        parent: &'a str,
        child: &'a str,
        p: &Vector3<f64>,
        q: &UnitQuaternion<f64>,
    ) -> FrameTransform<'a> {
        FrameTransform {
            timestamp: stamp(ns),
            parent_frame_id: parent,
            child_frame_id: child,
            translation: p.into(),
            rotation: q.into(),
        }
    }

    /// A `foxglove.FrameTransforms` message.
    #[derive(Serialize)]
    pub struct FrameTransforms<'a> {
        pub transforms: Vec<FrameTransform<'a>>,
    }

    /// A `foxglove.PoseInFrame` message.
    #[derive(Serialize)]
    pub struct PoseInFrame<'a> {
        timestamp: Time,
        frame_id: &'a str,
        pose: Pose,
    }

    /// The pose at `p` turned by `q` in `frame`, at `ns`.
    pub fn pose_in_frame<'a>(ns: u64, frame: &'a str, p: &Vector3<f64>, q: &UnitQuaternion<f64>) -> PoseInFrame<'a> {
        PoseInFrame { timestamp: stamp(ns), frame_id: frame, pose: pose(p, q) }
    }

    /// A box (or, as a sphere primitive, an ellipsoid) centred on its pose.
    #[derive(Serialize)]
    pub struct Solid {
        pose: Pose,
        size: Vec3,
        color: Color,
    }

    /// A box at `p` turned by `q`, of `size`.
    pub fn cube(p: &Vector3<f64>, q: &UnitQuaternion<f64>, size: [f64; 3], c: [f64; 4]) -> Solid {
        Solid { pose: pose(p, q), size: Vec3 { x: size[0], y: size[1], z: size[2] }, color: rgba(c) }
    }

    /// A ball of diameter `d` at `p`.
    pub fn sphere(p: &Vector3<f64>, d: f64, c: [f64; 4]) -> Solid {
        Solid { pose: pose(p, &UnitQuaternion::identity()), size: Vec3 { x: d, y: d, z: d }, color: rgba(c) }
    }

    /// An arrow from its pose's origin along its x axis.
    #[derive(Serialize)]
    pub struct Arrow {
        pose: Pose,
        shaft_length: f64,
        shaft_diameter: f64,
        head_length: f64,
        head_diameter: f64,
        color: Color,
    }

    /// An arrow of `length` from `p` along the x axis of `q`.
    pub fn arrow(p: &Vector3<f64>, q: &UnitQuaternion<f64>, length: f64, c: [f64; 4]) -> Arrow {
        Arrow {
            pose: pose(p, q),
            shaft_length: 0.75 * length,
            shaft_diameter: 0.04 * length.max(0.25),
            head_length: 0.25 * length,
            head_diameter: 0.1 * length.max(0.25),
            color: rgba(c),
        }
    }

    /// A line through points.
    #[derive(Serialize)]
    pub struct Line {
        #[serde(rename = "type")]
        kind: u8,
        pose: Pose,
        thickness: f64,
        scale_invariant: bool,
        points: Vec<Vec3>,
        color: Color,
        colors: Empty,
        indices: Empty,
    }

    /// A line strip through `points` (world), `thickness` wide (m).
    pub fn line_strip(points: &[Vector3<f64>], thickness: f64, c: [f64; 4]) -> Line {
        Line {
            kind: 0,
            pose: pose(&Vector3::zeros(), &UnitQuaternion::identity()),
            thickness,
            scale_invariant: false,
            points: points.iter().map(Vec3::from).collect(),
            color: rgba(c),
            colors: [],
            indices: [],
        }
    }

    /// A scene entity in the world frame, every primitive array present.
    #[derive(Serialize)]
    pub struct Entity<'a> {
        timestamp: Time,
        frame_id: &'a str,
        id: &'a str,
        lifetime: Time,
        frame_locked: bool,
        metadata: Empty,
        arrows: Vec<Arrow>,
        cubes: Vec<Solid>,
        spheres: Vec<Solid>,
        cylinders: Empty,
        lines: Vec<Line>,
        triangles: Empty,
        texts: Empty,
        models: Empty,
    }

    /// The entity `id` at `ns`, in `world`, made of these primitives.
    pub fn entity(
        ns: u64,
        id: &str,
        cubes: Vec<Solid>,
        arrows: Vec<Arrow>,
        lines: Vec<Line>,
        spheres: Vec<Solid>,
    ) -> Entity<'_> {
        Entity {
            timestamp: stamp(ns),
            frame_id: "world",
            id,
            lifetime: Time { sec: 0, nsec: 0 },
            frame_locked: false,
            metadata: [],
            arrows,
            cubes,
            spheres,
            cylinders: [],
            lines,
            triangles: [],
            texts: [],
            models: [],
        }
    }

    /// A `foxglove.SceneUpdate` message that replaces its entities.
    #[derive(Serialize)]
    pub struct SceneUpdate<'a> {
        deletions: Empty,
        entities: Vec<Entity<'a>>,
    }

    /// The update that shows `entities`.
    pub fn scene(entities: Vec<Entity<'_>>) -> SceneUpdate<'_> {
        SceneUpdate { deletions: [], entities }
    }
}

use foxglove as fx;

/// The robots' colours: the leader blue, the follower vermilion (Okabe–Ito), the object grey.
const LEADER: [f64; 4] = [0.0, 0.447, 0.698, 1.0];
const FOLLOWER: [f64; 4] = [0.835, 0.369, 0.0, 1.0];
const OBJECT: [f64; 4] = [0.35, 0.35, 0.35, 1.0];

fn yaw(a: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a)
}

/// A `/funnels/bounds` message.
#[derive(serde::Serialize)]
struct Bounds {
    t: f64,
    #[serde(rename = "F_lower")]
    f_lower: f64,
    #[serde(rename = "F_upper")]
    f_upper: f64,
    #[serde(rename = "T_lower")]
    t_lower: f64,
    #[serde(rename = "T_upper")]
    t_upper: f64,
}

/// `trace.mcap` of a Scenario A run: the column channels, `/tf` (world → leader, follower, bar),
/// `/leader/pose`, `/follower/pose`, `/scene` (the two robots and the bar) and `/funnels/bounds`
/// (the force and torque bounds the funnels allow).
pub struct MobileMcap {
    log: McapLog,
    tf: u16,
    poses: [u16; 2],
    scene: u16,
    bounds: u16,
    force_desired: f64,
}

impl MobileMcap {
    /// Creates `dir/trace.mcap` for a run of `sc`.
    pub fn create(dir: &Path, files: &mut Vec<PathBuf>, sc: &crate::Scenario) -> Result<MobileMcap> {
        let header: Vec<String> = crate::output::metrics::TRACE_COLUMNS.iter().map(|s| s.to_string()).collect();
        let mut log = McapLog::create(dir, files, TraceKind::Mobile, &header)?;
        let tf = log.channel("/tf", &fx::frame_transforms_schema())?;
        let poses = [
            log.channel("/leader/pose", &fx::pose_in_frame_schema())?,
            log.channel("/follower/pose", &fx::pose_in_frame_schema())?,
        ];
        let scene = log.channel("/scene", &fx::scene_update_schema())?;
        let n = |d: &str| json!({"type": ["number", "null"], "description": d});
        let bounds = log.channel(
            "/funnels/bounds",
            &json!({
                "$schema": "https://json-schema.org/draft/2020-12/schema",
                "title": "tacit.mobile.FunnelBounds",
                "description": "What the funnels allow at each row: F_d < F < F_d + ρ_f and |T| < ρ_τ",
                "type": "object",
                "properties": {
                    "t": n("simulated time (s)"),
                    "F_lower": n("F_d, the force's lower bound (N)"),
                    "F_upper": n("F_d + ρ_f, the force's upper bound (N)"),
                    "T_lower": n("−ρ_τ, the torque's lower bound (N·m)"),
                    "T_upper": n("ρ_τ, the torque's upper bound (N·m)"),
                },
                "required": ["t", "F_lower", "F_upper", "T_lower", "T_upper"],
            }),
        )?;
        Ok(MobileMcap { log, tf, poses, scene, bounds, force_desired: sc.follower.force_desired_n as f64 })
    }

    /// Writes one sampled tick.
    pub fn write(&mut self, r: &crate::mobile::sim::Record) -> Result<()> {
        let ns = nanos(r.t);
        self.log.row_with(ns, |out| crate::output::metrics::trace_cells(r, out))?;
        let s = &r.state;
        let d = &r.derived;
        let wrap = crate::mobile::plant::wrap;
        let pl = Vector3::new(s.x_l, s.y_l, 0.0);
        let pf = Vector3::new(s.x_f, s.y_f, 0.0);
        let (ql, qf) = (yaw(wrap(s.theta_l)), yaw(wrap(s.theta_f)));
        let mid = (pl + pf) / 2.0;
        let qb = yaw(d.theta);
        let tf = fx::FrameTransforms {
            transforms: vec![
                fx::transform(ns, "world", "leader", &pl, &ql),
                fx::transform(ns, "world", "follower", &pf, &qf),
                fx::transform(ns, "world", "bar", &mid, &qb),
            ],
        };
        self.log.json(self.tf, ns, &tf)?;
        self.log.json(self.poses[0], ns, &fx::pose_in_frame(ns, "world", &pl, &ql))?;
        self.log.json(self.poses[1], ns, &fx::pose_in_frame(ns, "world", &pf, &qf))?;
        let lift = Vector3::new(0.0, 0.0, 0.1);
        let robot = |id: &'static str, p: &Vector3<f64>, q: &UnitQuaternion<f64>, c: [f64; 4]| {
            let top = p + Vector3::new(0.0, 0.0, 0.2);
            fx::entity(
                ns,
                id,
                vec![fx::cube(&(p + lift), q, [0.3, 0.2, 0.2], c)],
                vec![fx::arrow(&top, q, 0.4, c)],
                vec![],
                vec![],
            )
        };
        let bar = fx::entity(
            ns,
            "bar",
            vec![fx::cube(&(mid + Vector3::new(0.0, 0.0, 0.25)), &qb, [d.length, 0.04, 0.04], OBJECT)],
            vec![],
            vec![],
            vec![],
        );
        let scene = fx::scene(vec![robot("leader", &pl, &ql, LEADER), robot("follower", &pf, &qf, FOLLOWER), bar]);
        self.log.json(self.scene, ns, &scene)?;
        // serde_json writes a non-finite f64 as null, as the schema allows.
        let bounds = Bounds {
            t: r.t,
            f_lower: self.force_desired,
            f_upper: self.force_desired + r.rho_f,
            t_lower: -r.rho_tau,
            t_upper: r.rho_tau,
        };
        self.log.json(self.bounds, ns, &bounds)
    }

    /// Completes the file.
    pub fn finish(self) -> Result<()> {
        self.log.finish()
    }
}

/// `trace.mcap` of a B2/B3 run: the column channels, `/tf` (world → object, each robot's base and
/// hand), `/object/pose`, `/{leader,follower}/{base,hand}` poses and `/scene` (the object, each
/// robot's base and its arm as a line through its joints).
pub struct ArmMcap<const R: usize, const N: usize> {
    log: McapLog,
    chains: [tacit_controllers::manip::chain::Chain<f64, N>; 2],
    tf: u16,
    object: u16,
    poses: [[u16; 2]; 2],
    scene: u16,
    /// The object's length between its grasps, plus a margin, for its cube.
    length: f64,
}

fn rotation(m: &Matrix3<f64>) -> UnitQuaternion<f64> {
    UnitQuaternion::from_matrix(m)
}

impl<const R: usize, const N: usize> ArmMcap<R, N> {
    /// Creates `dir/trace.mcap` for a run of `sc`.
    pub fn create(dir: &Path, files: &mut Vec<PathBuf>, sc: &crate::arms::ArmScenario<R, N>) -> Result<Self> {
        let kind = if R == 3 { TraceKind::ArmsPlanar } else { TraceKind::ArmsSpatial };
        let mut log = McapLog::create(dir, files, kind, &crate::arms::trace_columns::<R>())?;
        let tf = log.channel("/tf", &fx::frame_transforms_schema())?;
        let object = log.channel("/object/pose", &fx::pose_in_frame_schema())?;
        let mut poses = [[0; 2]; 2];
        for (i, robot) in ["leader", "follower"].iter().enumerate() {
            for (j, part) in ["base", "hand"].iter().enumerate() {
                poses[i][j] = log.channel(&format!("/{robot}/{part}"), &fx::pose_in_frame_schema())?;
            }
        }
        let scene = log.channel("/scene", &fx::scene_update_schema())?;
        let robots = &sc.plant.robots;
        let length = (robots[0].grasp - robots[1].grasp).norm() + 0.2;
        Ok(ArmMcap { log, chains: [robots[0].chain, robots[1].chain], tf, object, poses, scene, length })
    }

    /// Writes one sampled tick.
    pub fn write(&mut self, r: &crate::arms::ArmRecord<R, N>) -> Result<()> {
        let ns = nanos(r.t);
        self.log.row_with(ns, |out| crate::arms::trace_cells(r, out))?;
        let full = crate::arms::closed_chain::expand::<R>(&r.pose);
        let po = Vector3::new(full[0], full[1], full[2]);
        let qo = UnitQuaternion::from_scaled_axis(Vector3::new(full[3], full[4], full[5]));
        let mut transforms = vec![fx::transform(ns, "world", "object", &po, &qo)];
        self.log.json(self.object, ns, &fx::pose_in_frame(ns, "world", &po, &qo))?;
        let mut entities = vec![fx::entity(
            ns,
            "object",
            vec![fx::cube(&po, &qo, [self.length, 0.05, 0.05], OBJECT)],
            vec![],
            vec![],
            vec![],
        )];
        let robots = [
            ("leader", ["leader_base", "leader_hand"], LEADER),
            ("follower", ["follower_base", "follower_hand"], FOLLOWER),
        ];
        for (i, (robot, [base, hand], c)) in robots.into_iter().enumerate() {
            let frames = self.chains[i].frames(&r.q[i]);
            let at = |k: usize| {
                let f = &frames[k.min(N - 1)];
                (Vector3::new(f[(0, 3)], f[(1, 3)], f[(2, 3)]), rotation(&f.fixed_view::<3, 3>(0, 0).into_owned()))
            };
            // The base is the frame after the base's yaw joint (the first three joints: x, y, yaw).
            let (pb, qb) = at(2);
            let (ph, qh) = at(N - 1);
            transforms.push(fx::transform(ns, "world", base, &pb, &qb));
            transforms.push(fx::transform(ns, "world", hand, &ph, &qh));
            self.log.json(self.poses[i][0], ns, &fx::pose_in_frame(ns, "world", &pb, &qb))?;
            self.log.json(self.poses[i][1], ns, &fx::pose_in_frame(ns, "world", &ph, &qh))?;
            let joints: Vec<Vector3<f64>> = (2..N).map(|k| at(k).0).collect();
            let heading = frames[2].fixed_view::<3, 1>(0, 0);
            let base_yaw = yaw(heading[1].atan2(heading[0]));
            entities.push(fx::entity(
                ns,
                robot,
                vec![fx::cube(&(pb - Vector3::new(0.0, 0.0, 0.1)), &base_yaw, [0.5, 0.4, 0.2], c)],
                vec![],
                vec![fx::line_strip(&joints, 0.04, c)],
                vec![fx::sphere(&ph, 0.08, c)],
            ));
        }
        self.log.json(self.tf, ns, &fx::FrameTransforms { transforms })?;
        self.log.json(self.scene, ns, &fx::scene(entities))
    }

    /// Completes the file.
    pub fn finish(self) -> Result<()> {
        self.log.finish()
    }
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
        let mut log = McapLog::create(&dir, &mut files, TraceKind::Manip1d, &header).unwrap();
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
