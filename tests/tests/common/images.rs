//! Every image's shipped configurations, and the JSON round trip the sweeps mutate them through
//! (shared by `tests/tests/refusals.rs` and `tests/tests/finite_replies.rs`).
//!
//! A configuration is handled as the JSON of its `Configure` (`control_rate_hz`, `hold_ticks`,
//! `params`): a sweep sets one numeric leaf (or cuts one array) and deserialises it back. JSON has
//! no NaN; 1e39 deserialises to +∞ as an f32, −1e39 to −∞, which take the same checks.

#![allow(dead_code)]

use serde::de::DeserializeOwned;
use serde::Serialize;
use serde_json::{json, Value};
use tacit_controllers::manip::arms::{PlanarFollower, PlanarLeader, SpatialFollower, SpatialLeader};
use tacit_controllers::manip::one_d::{ManipFollower, ManipLeader};
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::refusal::Refusal;
use tacit_controllers::protocol::wire::{encode, Decoder, FromRobot, SeqPolicy, ToRobot, MAX_FRAME};
use tacit_controllers::{Configure, Controller, Follower, Leader};

/// The eight images, as `docs/protocol.md` names them (task, role).
pub const IMAGES: [&str; 8] = [
    "mobile leader",
    "mobile follower",
    "coordinate leader",
    "coordinate follower",
    "planar leader",
    "planar follower",
    "spatial leader",
    "spatial follower",
];

/// One JSON path step.
#[derive(Clone, Debug, PartialEq)]
pub enum Step {
    Key(String),
    Index(usize),
}

pub type Path = Vec<Step>;

pub fn path_text(p: &Path) -> String {
    p.iter()
        .map(|s| match s {
            Step::Key(k) => format!(".{k}"),
            Step::Index(i) => format!("[{i}]"),
        })
        .collect()
}

/// Every numeric leaf (with whether it is an integer) and every array, depth first.
pub fn leaves(v: &Value) -> (Vec<(Path, bool)>, Vec<Path>) {
    fn walk(v: &Value, at: &mut Path, nums: &mut Vec<(Path, bool)>, arrays: &mut Vec<Path>) {
        match v {
            Value::Number(n) => nums.push((at.clone(), n.is_u64() || n.is_i64())),
            Value::Array(a) => {
                arrays.push(at.clone());
                for (i, x) in a.iter().enumerate() {
                    at.push(Step::Index(i));
                    walk(x, at, nums, arrays);
                    at.pop();
                }
            }
            Value::Object(m) => {
                for (k, x) in m {
                    at.push(Step::Key(k.clone()));
                    walk(x, at, nums, arrays);
                    at.pop();
                }
            }
            _ => {}
        }
    }
    let (mut nums, mut arrays) = (Vec::new(), Vec::new());
    walk(v, &mut Vec::new(), &mut nums, &mut arrays);
    (nums, arrays)
}

pub fn at_mut<'a>(v: &'a mut Value, p: &Path) -> &'a mut Value {
    p.iter().fold(v, |v, s| match s {
        Step::Key(k) => &mut v[k.as_str()],
        Step::Index(i) => &mut v[*i],
    })
}

/// The values a float leaf is swept over: zero, signs, the tiny and the huge, ±∞ (as ±1e39).
pub const FLOATS: [f64; 9] = [0.0, -1.0, 1e-30, -1e-30, 1e30, -1e30, 1e39, -1e39, 3.0e38];
/// The values an integer leaf is swept over.
pub const INTEGERS: [u64; 5] = [0, 1, 17, 65, 255];

/// Every one-leaf mutation of `base`: each numeric leaf set to each sweep value, and each array
/// cut to 0 and 1 elements and to one fewer. Returns (what was changed, the mutated JSON).
pub fn mutations(base: &Value) -> Vec<(String, Value)> {
    let (nums, arrays) = leaves(base);
    let mut out = Vec::new();
    for (p, integer) in &nums {
        let values: Vec<Value> = if *integer {
            INTEGERS.iter().map(|&x| json!(x)).collect()
        } else {
            FLOATS.iter().map(|&x| json!(x)).collect()
        };
        for x in values {
            let mut v = base.clone();
            *at_mut(&mut v, p) = x.clone();
            out.push((format!("{} = {x}", path_text(p)), v));
        }
    }
    for p in &arrays {
        let len = match at_mut(&mut base.clone(), p) {
            Value::Array(a) => a.len(),
            _ => 0,
        };
        for keep in [0, 1, len.saturating_sub(1)] {
            let mut v = base.clone();
            if let Value::Array(a) = at_mut(&mut v, p) {
                a.truncate(keep);
            }
            out.push((format!("{} cut to {keep}", path_text(p)), v));
        }
    }
    out
}

/// One image under test: its name, the length of its sensor frame in f32s, and its shipped
/// configurations as `Configure` JSON (with the file they came from).
pub struct Image {
    pub name: &'static str,
    pub sensors: usize,
    pub configs: Vec<(String, Value)>,
}

fn cfg<P: Serialize>(rate: f64, hold: u16, params: &P) -> Value {
    json!({ "control_rate_hz": rate as f32, "hold_ticks": hold, "params": serde_json::to_value(params).unwrap() })
}

fn manip(name: &str) -> std::path::PathBuf {
    tacit_sim::default_scenario_dir().join("manipulator").join(format!("{name}.toml"))
}

/// Every image with every configuration the shipped scenarios give it, plus the variants no shipped
/// file has (the planar/spatial baseline estimator).
pub fn images() -> Vec<Image> {
    use tacit_sim::arms::{PlanarScenario, SpatialScenario, TeamArmScenario};
    use tacit_sim::one_d::pair::ManipScenario;
    use tacit_sim::one_d::team::TeamScenario;
    let mut im: Vec<Image> = IMAGES
        .iter()
        .map(|&name| {
            let sensors = match name {
                "mobile leader" => 4,
                "mobile follower" => 5,
                n if n.starts_with("coordinate") => 3,
                n if n.starts_with("planar") => 15,
                _ => 24,
            };
            Image { name, sensors, configs: Vec::new() }
        })
        .collect();
    let mut add = |image: &str, file: &str, v: Value| {
        im.iter_mut().find(|i| i.name == image).unwrap().configs.push((file.to_string(), v));
    };
    for name in tacit_tests::MOBILE {
        let sc = tacit_tests::load(name);
        add("mobile leader", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.leader));
        add("mobile follower", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.follower));
    }
    for name in ["b1-sinusoid-1d", "b1-sinusoid-1d-baseline"] {
        let sc = ManipScenario::load(&manip(name)).unwrap();
        add("coordinate leader", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.leader));
        add("coordinate follower", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.follower));
    }
    for name in ["b4-three-robots-1d", "b5-unknown-mass-1d"] {
        let sc = TeamScenario::load(&manip(name)).unwrap();
        add("coordinate leader", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.leader));
        add("coordinate follower", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.followers[0]));
    }
    for name in ["b2-planar-transport", "b2-unknown-mass-vertical"] {
        let sc = PlanarScenario::load(&manip(name)).unwrap();
        add("planar leader", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.leader));
        let f = cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.follower);
        let mut baseline = f.clone();
        baseline["params"]["estimator"] = json!({ "Baseline": { "kp_per_s2": 1.0, "kv_per_s": 2.0 } });
        add("planar follower", name, f);
        add("planar follower", &format!("{name} (baseline estimator)"), baseline);
    }
    for name in ["b6-three-arms-horizontal", "b6-three-arms-planar"] {
        let sc = TeamArmScenario::load(&manip(name)).unwrap();
        add("planar leader", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.leader));
        add("planar follower", name, cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.followers[0]));
    }
    let sc = SpatialScenario::load(&manip("b3-spatial-transport")).unwrap();
    let l = cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.leader);
    // B2's leader on B3's potential field, and B3's robots as a team of two: what no file ships.
    let b2 = PlanarScenario::load(&manip("b2-planar-transport")).unwrap();
    let mut fielded = cfg(b2.sim.control_rate_hz, b2.sim.hold_ticks, &b2.leader);
    fielded["params"]["path"]["field"] = l["params"]["path"]["field"].clone();
    add("planar leader", "b2-planar-transport (B3's field)", fielded);
    let team = json!({ "robots": 2, "leader_load_share": sc.leader.arm.impedance.load_share });
    let mut teamed = l.clone();
    teamed["params"]["arm"]["impedance"]["team"] = team.clone();
    add("spatial leader", "b3-spatial-transport (a team of two)", teamed);
    let b2u = PlanarScenario::load(&manip("b2-unknown-mass-vertical")).unwrap();
    let mut adaptive = l.clone();
    adaptive["params"]["mass_adaptation"] = serde_json::to_value(b2u.leader.mass_adaptation).unwrap();
    add("spatial leader", "b3-spatial-transport (B2's adaptive mass)", adaptive);
    let mut teamed = cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.follower);
    teamed["params"]["arm"]["impedance"]["team"] = team;
    add("spatial follower", "b3-spatial-transport (a team of two)", teamed);
    add("spatial leader", "b3-spatial-transport", l);
    let f = cfg(sc.sim.control_rate_hz, sc.sim.hold_ticks, &sc.follower);
    let mut baseline = f.clone();
    baseline["params"]["estimator"] = json!({ "Baseline": { "kp_per_s2": 1.0, "kv_per_s": 2.0 } });
    add("spatial follower", "b3-spatial-transport", f);
    add("spatial follower", "b3-spatial-transport (baseline estimator)", baseline);
    im
}

/// What a `Configure` did at an image's `Endpoint`: `None` if the JSON does not make a
/// configuration of that image (a cut fixed-size array, an integer out of its type), else the
/// refusal on the wire (`Some(None)`: accepted).
pub type Outcome = Option<Option<Refusal>>;

fn configure_at<C>(v: &Value) -> Outcome
where
    C: Controller + Default,
    C::Params: Serialize + DeserializeOwned,
    C::Sensors: Serialize + DeserializeOwned,
    C::Command: Serialize + DeserializeOwned,
{
    let cfg: Configure<C::Params> = serde_json::from_value(v.clone()).ok()?;
    let msg = ToRobot::<C::Params, C::Sensors>::Configure(cfg);
    let mut frame = vec![0u8; MAX_FRAME];
    let n = encode(1, &msg, &mut frame).ok()?;
    let mut ep = Endpoint::new(C::default());
    let mut out = vec![0u8; MAX_FRAME];
    let (_, reply) = ep.feed(&frame[..n], &mut out);
    let reply = reply.expect("a whole frame");
    let mut d = Decoder::new(SeqPolicy::Any);
    let f = d.feed::<FromRobot<C::Command>>(&out[..reply.len]).1.expect("one frame").expect("a valid reply");
    match f.msg {
        FromRobot::Refused(r) => Some(Some(r)),
        FromRobot::Command(_) => Some(None),
        other => panic!("a Configure answered with {other:?}"),
    }
}

/// Sends `v` as a `Configure` to a fresh `Endpoint` of `image`.
pub fn configure(image: &str, v: &Value) -> Outcome {
    match image {
        "mobile leader" => configure_at::<Leader>(v),
        "mobile follower" => configure_at::<Follower>(v),
        "coordinate leader" => configure_at::<ManipLeader>(v),
        "coordinate follower" => configure_at::<ManipFollower>(v),
        "planar leader" => configure_at::<PlanarLeader>(v),
        "planar follower" => configure_at::<PlanarFollower>(v),
        "spatial leader" => configure_at::<SpatialLeader>(v),
        "spatial follower" => configure_at::<SpatialFollower>(v),
        _ => panic!("no image {image}"),
    }
}

fn run_at<C>(v: &Value, readings: &[Vec<f32>]) -> Option<Vec<Value>>
where
    C: Controller + Default,
    C::Params: DeserializeOwned,
    C::Sensors: DeserializeOwned,
    C::Command: Serialize,
{
    let cfg: Configure<C::Params> = serde_json::from_value(v.clone()).ok()?;
    let mut c = C::default();
    c.configure(&cfg).ok()?;
    Some(
        readings
            .iter()
            .map(|r| {
                let bytes: Vec<u8> = r.iter().flat_map(|x| x.to_le_bytes()).collect();
                let s: C::Sensors = postcard::from_bytes(&bytes).expect("a sensor frame of the image's length");
                serde_json::to_value(c.step(&s)).unwrap()
            })
            .collect(),
    )
}

/// Configures `image` with `v` (directly, no link) and steps it on each reading in turn (each a
/// sensor frame as its f32 fields in wire order); the replies as JSON, in which a non-finite f32 is
/// `null`. `None` if the configuration is refused or does not parse.
pub fn run(image: &str, v: &Value, readings: &[Vec<f32>]) -> Option<Vec<Value>> {
    match image {
        "mobile leader" => run_at::<Leader>(v, readings),
        "mobile follower" => run_at::<Follower>(v, readings),
        "coordinate leader" => run_at::<ManipLeader>(v, readings),
        "coordinate follower" => run_at::<ManipFollower>(v, readings),
        "planar leader" => run_at::<PlanarLeader>(v, readings),
        "planar follower" => run_at::<PlanarFollower>(v, readings),
        "spatial leader" => run_at::<SpatialLeader>(v, readings),
        "spatial follower" => run_at::<SpatialFollower>(v, readings),
        _ => panic!("no image {image}"),
    }
}
