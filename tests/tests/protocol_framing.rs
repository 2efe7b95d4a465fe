//! The frame format of the published protocol (`docs/protocol.md` §2) against the code: the CRC and
//! COBS as the document writes them out, the varint rules, and the largest frame any image takes.

use tacit_controllers::manip::arms;
use tacit_controllers::manip::arms::SpatialLeader;
use tacit_controllers::protocol::endpoint::Endpoint;
use tacit_controllers::protocol::wire;
use tacit_controllers::protocol::wire::{encode, Decoder, FromRobot, SeqPolicy, ToRobot, MAX_FRAME, MAX_PAYLOAD};
use tacit_controllers::*;
use tacit_tests::manip_path as manip;
use tacit_tests::wire_by_hand::{cobs, crc32, enc, frame_of};

type ArmSc<const R: usize, const N: usize> = tacit_sim::arms::ArmScenario<R, N>;

/// The written-out CRC and COBS (tacit_tests::wire_by_hand) agree with the codec: the document's description is the code's.
#[test]
fn crc_and_cobs_as_documented_are_the_codecs() {
    for seq in [0u32, 1, 127, 128, 300, 0xFFFF_FFFF] {
        let msg =
            ToRobot::<FollowerParams, FollowerSensors>::Sensors(FollowerSensors { force_n: 1.5, ..Default::default() });
        let body = postcard::to_allocvec(&wire::Frame { seq, msg }).unwrap();
        assert_eq!(frame_of(&body), enc(seq, &msg), "seq {seq}");
    }
    // A frame longer than one COBS block (a 254-byte run of non-zero bytes and more).
    let cfg = ToRobot::<LeaderParams, LeaderSensors>::Configure(Configure {
        control_rate_hz: 1000.0,
        hold_ticks: 3,
        params: tacit_tests::load("a8-closed-loop-tracking").leader,
    });
    let body = postcard::to_allocvec(&wire::Frame { seq: 0x0102_0304, msg: cfg }).unwrap();
    assert_eq!(frame_of(&body), enc(0x0102_0304, &cfg));
    for n in [253usize, 254, 255, 508, 600] {
        let data: Vec<u8> = (0..n).map(|i| (i % 255) as u8 + 1).collect();
        let mut want = vec![0u8; corncobs::max_encoded_len(n)];
        let k = corncobs::encode_buf(&data, &mut want);
        assert_eq!(cobs(&data), want[..k], "{n} non-zero bytes");
    }
    // CRC-32/ISO-HDLC's check value.
    assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
}

/// The varint rules of docs/protocol.md §2, on the decoder: a u16 above 65535 and a u32 varint of
/// more than 5 bytes are refused; a non-minimal encoding (`80 00` for 0) is accepted.
#[test]
fn varints_decode_as_documented() {
    let de16 = |b: &[u8]| postcard::from_bytes::<u16>(b).ok();
    let de32 = |b: &[u8]| postcard::from_bytes::<u32>(b).ok();
    assert_eq!(de32(&[0x80, 0x01]), Some(128));
    assert_eq!(de32(&[0xff, 0xff, 0xff, 0xff, 0x0f]), Some(u32::MAX));
    assert_eq!(de32(&[0xff, 0xff, 0xff, 0xff, 0x1f]), None, "above u32::MAX");
    assert_eq!(de32(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x00]), None, "six bytes");
    assert_eq!(de16(&[0xff, 0xff, 0x03]), Some(u16::MAX));
    assert_eq!(de16(&[0x80, 0x80, 0x04]), None, "65536 as a u16");
    assert_eq!(de32(&[0x80, 0x00]), Some(0), "non-minimal");
}

/// The largest `Configure` any image takes, B3's spatial leader at full capacity (9 links, 8
/// waypoints, a potential field with 4 obstacles, the mass adaptation, the largest `hold_ticks` and
/// sequence number),
/// fits `MAX_PAYLOAD` and `MAX_FRAME` with room to spare, and the leader's endpoint (the code the
/// arm6-leader image runs) decodes and accepts it. The follower's, at its largest (9 links, the PPC
/// estimator, which is larger than the baseline), is smaller. The sizes are those docs/protocol.md
/// states.
#[test]
fn the_largest_spatial_configure_fits_the_frame_limit() {
    let sc = ArmSc::<6, 9>::load(&manip("b3-spatial-transport")).unwrap_or_else(|e| panic!("{e}"));
    let mut leader = sc.leader.clone();
    assert_eq!(leader.arm.robot.links.len(), 9, "B3 ships a 9-link arm");
    while !leader.path.waypoints.is_full() {
        let mut w = *leader.path.waypoints.last().unwrap();
        w.t_s += 1.0;
        leader.path.waypoints.push(w).unwrap();
    }
    let field = leader.path.field.as_mut().expect("B3 ships a potential field");
    while !field.obstacles.is_full() {
        field.obstacles.push([1.0, 2.0, 0.5]).unwrap();
    }
    let m = leader.arm.object.mass_kg;
    leader.mass_adaptation =
        Some(arms::MassAdaptation { gain: 0.05, min_kg: 0.5 * m, max_kg: 2.0 * m, followers_mass_kg: m });
    let mut out = [0u8; MAX_FRAME];
    let mut sizes = Vec::new();
    {
        let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: u16::MAX, params: leader.clone() };
        let msg = ToRobot::<_, arms::ArmSensors<6, 9>>::Configure(cfg);
        let n = encode(u32::MAX, &msg, &mut out).expect("the full B3 leader Configure encodes");
        let body = postcard::to_allocvec(&wire::Frame { seq: u32::MAX, msg }).unwrap().len();
        // The endpoint of the arm6-leader image decodes it and accepts it (the code the chip runs).
        let mut ep = Endpoint::new(SpatialLeader::new());
        let mut reply = vec![0u8; MAX_FRAME];
        let (used, r) = ep.feed(&out[..n], &mut reply);
        assert_eq!(used, n);
        let mut d = Decoder::new(SeqPolicy::Any);
        let f = d.feed::<FromRobot<arms::ArmCommand<6, 9>>>(&reply[..r.expect("a reply").len]).1;
        match f.expect("one frame").expect("a valid reply").msg {
            FromRobot::Command(c) => assert_eq!(c.status.mode, Mode::Ready, "{c:?}"),
            other => panic!("not a command: {other:?}"),
        }
        sizes.push(("leader", body + 4, n));
    }
    {
        let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: u16::MAX, params: sc.follower.clone() };
        let msg = ToRobot::<_, arms::ArmSensors<6, 9>>::Configure(cfg);
        let n = encode(u32::MAX, &msg, &mut out).expect("the B3 follower Configure encodes");
        let body = postcard::to_allocvec(&wire::Frame { seq: u32::MAX, msg }).unwrap().len();
        sizes.push(("follower", body + 4, n));
    }
    eprintln!("largest B3 Configure (body + CRC, encoded with delimiter): {sizes:?}");
    // What docs/protocol.md says: a 984-byte payload for the leader with the mass adaptation (it
    // depends only on the counts: every f32 is 4 bytes), so at most 989 bytes encoded with the
    // delimiter whatever the values (COBS adds a byte per 254), against 1024 and 1030.
    assert_eq!(sizes[0].1, 984, "{sizes:?}");
    assert_eq!(sizes[1].1, 741, "{sizes:?}");
    assert_eq!(corncobs::max_encoded_len(sizes[0].1), 989);
    for (who, payload, frame) in sizes {
        assert!(frame <= corncobs::max_encoded_len(payload), "{who}: {frame} bytes encoded");
        assert!(payload <= MAX_PAYLOAD && corncobs::max_encoded_len(payload) <= MAX_FRAME, "{who}: {payload} bytes");
    }
}
