//! The published protocol (`docs/protocol.md`) against the code: the schema texts and their hashes
//! (`docs/protocol-schema/`) and the test vectors (`docs/protocol-vectors.txt`), from sample
//! messages of every image (`samples.rs`) and one session with each (`vectors.rs`). The session
//! rules are in protocol_session.rs, the frame format and its limits in protocol_framing.rs.
//!
//! `TACIT_BLESS=1 cargo test --release -p tacit-tests --test protocol_schema` rewrites the checked-in
//! files from the code; review the diff, and bump `PROTOCOL_VERSION` when a layout changed.

#[path = "protocol_schema/samples.rs"]
mod samples;
#[path = "protocol_schema/vectors.rs"]
mod vectors;

use samples::*;
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::fmt::Debug;
use std::fmt::Write as _;
use std::path::PathBuf;
use tacit_controllers::manip::arms::{ArmEstimator, PlanarFollower, PlanarLeader, SpatialFollower, SpatialLeader};
use tacit_controllers::manip::one_d::{Estimator, Integration, ManipFollower, ManipLeader};
use tacit_controllers::manip::{arms, one_d};
use tacit_controllers::protocol::endpoint::{Endpoint, Event};
use tacit_controllers::protocol::refusal::rule;
use tacit_controllers::protocol::wire;
use tacit_controllers::protocol::wire::{
    fnv1a32, Decoder, FrameError, FromRobot, SeqPolicy, ToRobot, MAX_FRAME, MAX_PAYLOAD, PROTOCOL_VERSION,
};
use tacit_controllers::*;
use tacit_tests::schema::shape;

fn docs() -> PathBuf {
    tacit_sim::default_scenario_dir().join("../docs")
}

/// Compares `actual` with the checked-in file, or rewrites it under `TACIT_BLESS`.
fn checked_in(path: PathBuf, actual: &str) {
    if std::env::var_os("TACIT_BLESS").is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, actual).unwrap();
    }
    let want = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    if want != actual {
        let line = want.lines().zip(actual.lines()).position(|(a, b)| a != b).unwrap_or(0);
        panic!(
            "{} differs from the code at line {}:\n  file: {}\n  code: {}\n(TACIT_BLESS=1 rewrites it)",
            path.display(),
            line + 1,
            want.lines().nth(line).unwrap_or(""),
            actual.lines().nth(line).unwrap_or("")
        );
    }
}

/// One image's messages: sample configurations covering every parameter variant, sensor frames, a
/// refused configuration and a NaN reading.
struct Subject<C: Controller> {
    ctrl: fn() -> C,
    cfgs: Vec<Configure<C::Params>>,
    bad: Configure<C::Params>,
    sensors: Vec<C::Sensors>,
    nan: C::Sensors,
    /// Lines for what the samples cannot show: every variant of enums inside lists, list capacities.
    extra: Vec<String>,
}

fn name<C: Controller>() -> String {
    format!("{}-{}", C::TASK.name(), C::ROLE.name())
}

impl<C> Subject<C>
where
    C: Controller,
    C::Params: Serialize + DeserializeOwned + Clone + Debug,
    C::Sensors: Serialize + DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    /// The schema text: one line per message shape, every variant of every enum that a sample
    /// reaches, with postcard's variant tags (`#n`).
    fn schema(&self) -> String {
        type To<C> = ToRobot<<C as Controller>::Params, <C as Controller>::Sensors>;

        let mut lines = vec![format!("tacit protocol {PROTOCOL_VERSION}: {} {}", C::TASK.name(), C::ROLE.name())];
        let mut push = |l: String| {
            if !lines.contains(&l) {
                lines.push(l);
            }
        };
        push(format!("Frame {{ seq: u32 (varint), msg }} + crc32_le, MAX_PAYLOAD {MAX_PAYLOAD}"));
        // A `None` sample adds nothing the `Some` sample of the same field does not show.
        for c in &self.cfgs {
            let l = shape(&To::<C>::Configure(c.clone()));
            if !l.contains("Option<?>") {
                push(l);
            }
        }
        push(shape(&To::<C>::Sensors(self.sensors[0])));
        push(shape(&To::<C>::Tick));
        push(shape(&To::<C>::Hello));
        let cmd = <C::Command as Reply>::idle(Mode::Running, 0);
        push(shape(&FromRobot::Command(cmd)));
        let ep = Endpoint::new((self.ctrl)());
        push(shape(&FromRobot::<C::Command>::Identity(ep.identity())));
        let rej = wire::Rejection { error: 6, seq: Some(1), last_seq: Some(2), frame_errors: 1 };
        push(shape(&FromRobot::<C::Command>::Rejected(rej)));
        let refused = wire::Refusal::new(
            &tacit_controllers::ConfigError {
                param: "k_f_mps",
                reason: tacit_controllers::config::Reason::NotPositive,
            },
            Mode::Unconfigured,
            0,
        );
        push(shape(&FromRobot::<C::Command>::Refused(refused)));
        push(format!(
            "Refusal.rule = {}",
            [
                ("NOT_FINITE", rule::NOT_FINITE),
                ("NOT_POSITIVE", rule::NOT_POSITIVE),
                ("NOT_NEGATIVE", rule::NOT_NEGATIVE),
                ("AT_LEAST", rule::AT_LEAST),
                ("AT_MOST", rule::AT_MOST),
                ("ABOVE", rule::ABOVE),
                ("OUT_OF_RANGE", rule::OUT_OF_RANGE),
                ("ABOVE_IMAGE_RATE", rule::ABOVE_IMAGE_RATE),
            ]
            .map(|(n, v)| format!("{n} {v}"))
            .join(" | ")
        ));
        // The values of the enums and bit fields, which the shapes above show one of.
        push(format!("Mode = {}", Mode::ALL.map(|m| shape(&m)).join(" | ")));
        push(format!("Role = {}", [wire::Role::Leader, wire::Role::Follower].map(|m| shape(&m)).join(" | ")));
        let tasks = [wire::Task::Mobile, wire::Task::Coordinate, wire::Task::Planar, wire::Task::Spatial];
        push(format!("Task = {}", tasks.map(|m| shape(&m)).join(" | ")));
        push(format!("flags = {}", flags::ALL.map(|(n, v)| format!("{n} {v:#06x}")).join(" | ")));
        push(format!(
            "FrameError = {}",
            (0..FrameError::KINDS as u8)
                .map(|k| format!("{}#{k}", FrameError::kind_name(k)))
                .collect::<Vec<_>>()
                .join(" | ")
        ));
        for l in &self.extra {
            push(l.clone());
        }
        lines.join("\n") + "\n"
    }
}

/// Checks one image's schema text and hash, and returns its vectors.
fn check<C>(s: Subject<C>, failures: &mut Vec<String>) -> String
where
    C: Controller,
    C::Params: Serialize + DeserializeOwned + Clone + Debug,
    C::Sensors: Serialize + DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    let text = s.schema();
    assert!(!text.contains('?'), "{}: a sample leaves a shape unknown:\n{text}", name::<C>());
    checked_in(docs().join("protocol-schema").join(format!("{}.txt", name::<C>())), &text);
    let h = fnv1a32(text.as_bytes());
    if h != C::SCHEMA {
        failures.push(format!("{}: SCHEMA is {:#010x}, the schema text hashes to {h:#010x}", name::<C>(), C::SCHEMA));
    }
    s.vectors()
}

/// Every shipped image's schema text is the checked-in one and hashes to the `SCHEMA` its
/// `Identity` reports; the test vectors are what the codec and the endpoint produce today.
#[test]
fn schema_hashes_and_test_vectors_match_the_code() {
    let mut failures = Vec::new();
    let mut vectors = String::from(
        "# tacit protocol test vectors, generated from the code by tests/tests/protocol_schema.rs (docs/protocol.md).\n\
         # Each `send` block is bytes a host writes (hex, delimiter included) and what they mean; each\n\
         # `reply` block that follows is the robot's answer, in order (`reply none`: no answer).\n\
         # Each section is one continuous exchange with one freshly booted image, in order (its second\n\
         # Hello is a host restart, not a reboot). `means` is Rust's debug notation: f32 values as the\n\
         # shortest decimal that round-trips, nalgebra vectors as [[a, b, c]] (one column), enum\n\
         # variants by their Rust names (the schema files give their tags). A bracket after a reply is a\n\
         # note, not part of it: `[kind: reason]` for a `Rejected` reply, `[sentence]` (protocol.md section 3)\n\
         # for a `Refused` one; the sentence may itself hold brackets (`[0, 1]`).\n",
    );
    vectors += &check(mobile_follower(), &mut failures);
    vectors += &check(mobile_leader(), &mut failures);
    vectors += &check(coordinate_leader(), &mut failures);
    vectors += &check(coordinate_follower(), &mut failures);
    vectors += &check(arm_leader::<3, 6>("b2-planar-transport", PlanarLeader::new), &mut failures);
    vectors += &check(arm_follower::<3, 6>("b2-planar-transport", PlanarFollower::new), &mut failures);
    vectors += &check(arm_leader::<6, 9>("b3-spatial-transport", SpatialLeader::new), &mut failures);
    vectors += &check(arm_follower::<6, 9>("b3-spatial-transport", SpatialFollower::new), &mut failures);
    assert!(
        failures.is_empty(),
        "schema hashes out of date (set them in controllers/src/protocol/identity.rs):\n{}",
        failures.join("\n")
    );
    checked_in(docs().join("protocol-vectors.txt"), &vectors);
}
