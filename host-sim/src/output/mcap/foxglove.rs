//! Foxglove's well-known types, as JSON Schemas written from their documented field lists, and
//! the values that fill them.

use nalgebra::{UnitQuaternion, Vector3};
use serde::Serialize;
use serde_json::{json, Value};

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
    let duration =
        object("duration", &[("sec", json!({"type": "integer"})), ("nsec", json!({"type": "integer", "minimum": 0}))]);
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
    let sphere = object("foxglove.SpherePrimitive", &[("pose", pose_type()), ("size", vector3()), ("color", color())]);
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
