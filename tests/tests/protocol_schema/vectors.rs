//! The test vectors: one session with a freshly booted image, frame by frame, with the endpoint's
//! answers, each labelled with what it shows and the label checked against the answer.

use super::*;
use tacit_tests::wire_by_hand::{cobs, crc32, enc, frame_of};

impl<C> Subject<C>
where
    C: Controller,
    C::Params: Serialize + DeserializeOwned + Clone + Debug,
    C::Sensors: Serialize + DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    /// The test vectors: a session, frame by frame, with the endpoint's answers.
    pub(super) fn vectors(&self) -> String {
        let mut v = Vectors::new(Endpoint::new((self.ctrl)()));
        let s = &self.sensors;
        writeln!(v.out, "section {}", name::<C>()).unwrap();
        v.send("hello", 0, &To::<C>::Hello);
        v.send("configure-refused", 1, &To::<C>::Configure(self.bad.clone()));
        v.send("configure", 2, &To::<C>::Configure(self.cfgs[0].clone()));
        v.send("tick-before-sensors (Ready: idle command)", 3, &To::<C>::Tick);
        v.send("sensors", 4, &To::<C>::Sensors(s[0]));
        v.send("tick (steps on frame 4)", 5, &To::<C>::Tick);
        v.send("tick-without-sensors (held: STALE)", 6, &To::<C>::Tick);
        v.send("sensors-nan", 7, &To::<C>::Sensors(self.nan));
        v.send("tick (SENSOR_FAULT)", 8, &To::<C>::Tick);
        v.send("sensors", 9, &To::<C>::Sensors(s[1]));
        v.send("tick", 10, &To::<C>::Tick);
        // Rejected frames, each with the error it gives. The CRC vector's payload is intact and its
        // CRC wrong (the low byte's bits inverted, before COBS), so it is a CRC error and nothing else.
        let body = postcard::to_allocvec(&wire::Frame { seq: 11, msg: To::<C>::Sensors(s[1]) }).expect("encodes");
        let mut raw = body.clone();
        raw.extend((crc32(&body) ^ 0xFF).to_le_bytes());
        v.raw("sensors-crc-corrupted (the CRC's low byte inverted)", &cobs(&raw));
        v.send("sensors-replayed (seq 4 again)", 4, &To::<C>::Sensors(s[1]));
        v.raw("unknown-tag (tag 9)", &frame_of(&[12, 9]));
        v.raw("tick-with-trailing-byte", &frame_of(&[12, wire::tag::TICK, 0x55]));
        v.raw("too-short (3 bytes, no room for a CRC)", &[0x04, 0x01, 0x02, 0x03, 0x00]);
        v.raw("invalid-cobs (code 5, delimiter after 1 byte)", &[0x05, 0x01, 0x00]);
        let mut long = vec![0x01u8; MAX_FRAME + 1];
        long.push(0);
        v.raw(&format!("oversized ({} bytes of 0x01, then 0x00)", MAX_FRAME + 1), &long);
        v.raw("lone-delimiter (not a frame: no answer)", &[0x00]);
        v.send("tick (FRAME_ERROR, frame_errors 7, still held)", 12, &To::<C>::Tick);
        v.send("tick-without-sensors (held)", 13, &To::<C>::Tick);
        v.send("tick-without-sensors (held: the third, hold_ticks = 3)", 14, &To::<C>::Tick);
        v.send("tick-without-sensors (LinkLost: zero command, seq of the held frame)", 15, &To::<C>::Tick);
        v.send("sensors (frames return)", 16, &To::<C>::Sensors(s[2]));
        v.send("tick (steps on it: Running again)", 17, &To::<C>::Tick);
        // Serial-number arithmetic: up to 2³¹ − 1 ahead follows (a gap); 2³¹ ahead counts as behind.
        // The last accepted frame is 17.
        v.send("sensors (2^31 ahead of 17: not after it, rejected)", 17 + 0x8000_0000, &To::<C>::Sensors(s[2]));
        v.send("sensors (2^31 - 1 ahead of 17: a gap, accepted)", 16 + 0x8000_0000, &To::<C>::Sensors(s[2]));
        v.send("tick", 17 + 0x8000_0000, &To::<C>::Tick);
        // Sequence numbers wrap: 0xFFFF_FFFF is followed by 0.
        v.send("sensors", 0xFFFF_FFFE, &To::<C>::Sensors(s[3]));
        v.send("tick (seq 0xFFFF_FFFF)", 0xFFFF_FFFF, &To::<C>::Tick);
        v.send("sensors (seq 0: wraps)", 0, &To::<C>::Sensors(s[3]));
        v.send("tick", 1, &To::<C>::Tick);
        // A host that restarts: Hello and Configure are accepted at any sequence number and start it.
        v.send("hello (host restarted at 0)", 0, &To::<C>::Hello);
        v.send("configure (restarts the session)", 1, &To::<C>::Configure(self.cfgs[0].clone()));
        v.send("sensors", 2, &To::<C>::Sensors(s[4]));
        v.send("tick", 3, &To::<C>::Tick);
        for (k, c) in self.cfgs.iter().enumerate().skip(1) {
            v.send(&format!("configure (variant {k})"), 4 + k as u32, &To::<C>::Configure(c.clone()));
        }
        v.out
    }
}

type To<C> = ToRobot<<C as Controller>::Params, <C as Controller>::Sensors>;

fn hex(b: &[u8]) -> String {
    b.iter().map(|x| format!("{x:02x}")).collect()
}

struct Vectors<C: Controller> {
    ep: Endpoint<C>,
    out: String,
}

impl<C> Vectors<C>
where
    C: Controller,
    C::Params: DeserializeOwned + Debug,
    C::Sensors: DeserializeOwned + Debug,
    C::Command: Serialize + DeserializeOwned + Debug,
{
    fn new(ep: Endpoint<C>) -> Self {
        Vectors { ep, out: String::new() }
    }

    fn send<M: Serialize + Debug>(&mut self, what: &str, seq: u32, m: &M) {
        let bytes = enc(seq, m);
        self.exchange(what, &bytes, &format!("seq={seq} {m:?}"));
    }

    fn raw(&mut self, what: &str, bytes: &[u8]) {
        self.exchange(what, bytes, "(not a valid frame)");
    }

    fn exchange(&mut self, what: &str, bytes: &[u8], means: &str) {
        writeln!(self.out, "send {what}\n  hex {}\n  means {means}", hex(bytes)).unwrap();
        let mut buf = vec![0u8; MAX_FRAME];
        let mut rest = bytes;
        let mut answered = false;
        let mut rejected = Vec::new();
        while !rest.is_empty() {
            let (used, r) = self.ep.feed(rest, &mut buf);
            rest = &rest[used..];
            let Some(r) = r else { continue };
            if r.len == 0 {
                continue;
            }
            answered = true;
            let reply = &buf[..r.len];
            let mut d = Decoder::new(SeqPolicy::Any);
            let f = d.feed::<FromRobot<C::Command>>(reply).1.expect("one frame").expect("a valid reply");
            let note = match (&f.msg, r.event) {
                (FromRobot::Rejected(x), Event::Rejected(e)) => {
                    rejected.push(x.error);
                    format!(" [{}: {e}]", FrameError::kind_name(x.error))
                }
                (FromRobot::Refused(x), Event::Configured(Err(e))) => {
                    assert_eq!(x.to_string(), e.to_string(), "{what}: the wire's refusal reads as the image's");
                    format!(" [{x}]")
                }
                _ => String::new(),
            };
            writeln!(self.out, "reply\n  hex {}\n  means seq={} {:?}{note}", hex(reply), f.seq, f.msg).unwrap();
        }
        if !answered {
            writeln!(self.out, "reply none").unwrap();
        }
        // A vector says what happens to it: its label is checked against the endpoint's answer.
        if what.contains("rejected") {
            assert_eq!(rejected.len(), 1, "{what}: labelled rejected, answered {rejected:?}");
        } else if what.contains("accepted") {
            assert!(rejected.is_empty(), "{what}: labelled accepted, rejected as {rejected:?}");
        }
        if let Some(n) = what.split("frame_errors ").nth(1).and_then(|r| r.split(|c: char| !c.is_ascii_digit()).next())
        {
            assert_eq!(
                self.ep.frame_errors().to_string(),
                n,
                "{what}: labelled frame_errors {n}, the endpoint counts {}",
                self.ep.frame_errors()
            );
        }
        if what.contains("crc-corrupted") {
            assert_eq!(rejected, [3], "{what}: a CRC error and nothing else");
        }
    }
}
