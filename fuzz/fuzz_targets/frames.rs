//! Arbitrary bytes into the frame decoder and into each Scenario A robot's endpoint.
//!
//! Invariants: nothing panics; a frame the decoder accepts re-encodes to a frame that decodes to
//! the same message (so nothing is accepted that an encoder could not have sent); every reply the
//! endpoint writes is a valid frame: a finite command, an identity or a rejection.
#![no_main]

use libfuzzer_sys::fuzz_target;
use tacit_controllers::mobile::{FromMobile, ToFollower, ToLeader};
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire::{encode, Decoder, FromRobot, SeqPolicy, MAX_FRAME};
use tacit_controllers::{Command, Follower, Leader};

fn reencodes<M: serde::Serialize + serde::de::DeserializeOwned + PartialEq + core::fmt::Debug>(data: &[u8]) {
    let mut d = Decoder::new(SeqPolicy::Any);
    let mut rest = data;
    while !rest.is_empty() {
        let (used, f) = d.feed::<M>(rest);
        rest = &rest[used.min(rest.len())..];
        if let Some(Ok(f)) = f {
            let mut out = [0u8; MAX_FRAME];
            let n = encode(f.seq, &f.msg, &mut out).expect("an accepted message re-encodes");
            let mut d2 = Decoder::new(SeqPolicy::Any);
            let (_, g) = d2.feed::<M>(&out[..n]);
            let g = g.expect("a whole frame").expect("its re-encoding decodes");
            assert_eq!(g.seq, f.seq);
            // NaN payloads compare unequal: compare the encodings instead.
            let mut again = [0u8; MAX_FRAME];
            let m = encode(g.seq, &g.msg, &mut again).unwrap();
            assert_eq!(&out[..n], &again[..m]);
        }
    }
}

fn endpoint_replies<C>(ctrl: C, data: &[u8])
where
    C: tacit_controllers::Controller<Command = Command>,
    C::Params: serde::de::DeserializeOwned,
    C::Sensors: serde::de::DeserializeOwned,
{
    let mut ep = Endpoint::new(ctrl);
    let mut out = [0u8; MAX_FRAME];
    let mut rest = data;
    while !rest.is_empty() {
        let (used, r) = ep.feed(rest, &mut out);
        rest = &rest[used.min(rest.len())..];
        if let Some(r) = r {
            if r.len > 0 {
                let mut d = Decoder::new(SeqPolicy::Any);
                let (_, f) = d.feed::<FromMobile>(&out[..r.len]);
                if let FromRobot::Command(c) = f.expect("a whole reply").expect("a valid reply").msg {
                    assert!(c.u_mps.is_finite() && c.r_radps.is_finite(), "{c:?}");
                }
            }
        }
    }
    let t = ep.tick(&mut out);
    assert!(t.len > 0);
}

fuzz_target!(|data: &[u8]| {
    reencodes::<ToFollower>(data);
    reencodes::<ToLeader>(data);
    endpoint_replies(Follower::new(), data);
    endpoint_replies(Leader::new(), data);
});
