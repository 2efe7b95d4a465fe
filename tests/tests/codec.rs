//! Frame codec robustness: round trips, garbage, bit flips, truncation.

use proptest::prelude::*;
use tacit_controllers::mobile::{ToFollower, ToLeader};
use tacit_controllers::protocol::wire::{encode, Decoder, Frame, FrameError, SeqPolicy, MAX_FRAME};
use tacit_controllers::*;

fn any_f32() -> impl Strategy<Value = f32> {
    prop_oneof![
        8 => -1.0e3f32..1.0e3,
        1 => any::<f32>(),
        1 => Just(f32::NAN),
        1 => Just(-0.0f32),
    ]
}

fn leader_sensors() -> impl Strategy<Value = LeaderSensors> {
    (any_f32(), any_f32(), any_f32(), any_f32()).prop_map(|(x_m, y_m, theta_rad, phi_l_rad)| LeaderSensors {
        x_m,
        y_m,
        theta_rad,
        phi_l_rad,
    })
}

fn follower_sensors() -> impl Strategy<Value = FollowerSensors> {
    (any_f32(), any_f32(), any_f32(), any_f32(), any_f32()).prop_map(|(a, b, c, d, e)| FollowerSensors {
        force_n: a,
        torque_nm: b,
        odom_x_m: c,
        odom_y_m: d,
        odom_theta_rad: e,
    })
}

fn command() -> impl Strategy<Value = Command> {
    (any_f32(), any_f32(), 0u8..5, any::<u16>(), any_f32(), any::<u16>()).prop_map(|(u, r, mode, flags, m, e)| {
        Command {
            u_mps: u,
            r_radps: r,
            status: Status {
                mode: [Mode::Unconfigured, Mode::Running, Mode::Stopped, Mode::Fault, Mode::Ready][mode as usize],
                flags,
                funnel_margin: m,
                frame_errors: e,
            },
        }
    })
}

fn leader_msg() -> impl Strategy<Value = ToLeader> {
    prop_oneof![
        leader_sensors().prop_map(ToLeader::Sensors),
        Just(ToLeader::Tick),
        (any_f32(), any_f32(), any_f32(), any_f32(), any_f32(), any_f32()).prop_map(|(r, k, a, b, c, d)| {
            ToLeader::Configure(Configure {
                control_rate_hz: r,
                hold_ticks: 20,
                params: LeaderParams::ClosedLoop(ClosedLoopParams {
                    k_per_s: k,
                    eigenvalues_per_s: [a, b, c],
                    stop_bound_m: d,
                    bar_length_desired_m: a,
                    bar_length_natural_m: b,
                    position_range_m: c,
                    shaping: Default::default(),
                }),
            })
        }),
        (any_f32(), any_f32(), 0u8..=4).prop_map(|(s, a, n)| {
            ToLeader::Configure(Configure {
                control_rate_hz: s,
                hold_ticks: n as u16,
                params: LeaderParams::Scripted(ScriptedParams {
                    speed_mps: s,
                    turns: [Turn { start_s: a, duration_s: s, angle_rad: a }; 4],
                    turn_count: n,
                    position_range_m: a,
                    shaping: Default::default(),
                }),
            })
        }),
    ]
}

fn follower_msg() -> impl Strategy<Value = ToFollower> {
    prop_oneof![
        follower_sensors().prop_map(ToFollower::Sensors),
        Just(ToFollower::Tick),
        (any_f32(), any_f32(), any_f32()).prop_map(|(a, b, c)| ToFollower::Configure(Configure {
            control_rate_hz: a,
            hold_ticks: 7,
            params: FollowerParams {
                force_desired_n: a,
                force_max_n: b,
                torque_max_nm: c,
                rho_f0_n: a,
                rho_f_inf_n: b,
                rho_f_decay_per_s: c,
                rho_tau0_nm: a,
                rho_tau_inf_nm: b,
                rho_tau_decay_per_s: c,
                k_f_mps: a,
                k_tau_radps: b,
                force_range_n: c,
                torque_range_nm: a,
                position_range_m: b,
            },
        })),
    ]
}

fn enc<M: serde::Serialize>(seq: u32, m: &M) -> Vec<u8> {
    let mut buf = [0u8; MAX_FRAME];
    let n = encode(seq, m, &mut buf).expect("every message fits a frame");
    buf[..n].to_vec()
}

/// Feeds bytes; returns every accepted frame and every error.
fn feed<M: serde::de::DeserializeOwned>(d: &mut Decoder, bytes: &[u8]) -> (Vec<Frame<M>>, Vec<FrameError>) {
    let (mut ok, mut err) = (Vec::new(), Vec::new());
    for &b in bytes {
        match d.push::<M>(b) {
            Some(Ok(f)) => ok.push(f),
            Some(Err(e)) => err.push(e),
            None => {}
        }
    }
    (ok, err)
}

/// Bitwise comparison through the encoding itself: equal frames encode to equal bytes.
fn same<M: serde::Serialize>(a: &Frame<M>, b: &Frame<M>) -> bool {
    enc(a.seq, &a.msg) == enc(b.seq, &b.msg)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    #[test]
    fn round_trip_leader(seq in any::<u32>(), m in leader_msg()) {
        let bytes = enc(seq, &m);
        prop_assert!(bytes.len() <= MAX_FRAME);
        prop_assert_eq!(*bytes.last().unwrap(), 0);
        prop_assert!(!bytes[..bytes.len() - 1].contains(&0));
        let (ok, err) = feed::<ToLeader>(&mut Decoder::new(SeqPolicy::Any), &bytes);
        prop_assert!(err.is_empty());
        prop_assert_eq!(ok.len(), 1);
        let want = Frame { seq, msg: m };
        prop_assert!(same(&ok[0], &want));
    }

    #[test]
    fn round_trip_follower_and_command(seq in any::<u32>(), m in follower_msg(), c in command()) {
        let (ok, _) = feed::<ToFollower>(&mut Decoder::new(SeqPolicy::Any), &enc(seq, &m));
        prop_assert_eq!(ok.len(), 1);
        let want = Frame { seq, msg: m };
        prop_assert!(same(&ok[0], &want));
        let (ok, _) = feed::<Command>(&mut Decoder::new(SeqPolicy::Any), &enc(seq, &c));
        prop_assert_eq!(ok.len(), 1);
        let want = Frame { seq, msg: c };
        prop_assert!(same(&ok[0], &want));
    }

    /// Arbitrary bytes never panic and never yield a frame (none was sent).
    #[test]
    fn garbage_yields_nothing(bytes in proptest::collection::vec(any::<u8>(), 0..2000)) {
        let mut d = Decoder::new(SeqPolicy::Session);
        let (ok, _) = feed::<ToFollower>(&mut d, &bytes);
        prop_assert!(ok.is_empty());
        let (ok, _) = feed::<Command>(&mut Decoder::new(SeqPolicy::Any), &bytes);
        prop_assert!(ok.is_empty());
    }

    /// Frames and garbage interleaved: every accepted frame is one that was sent, in order, and after
    /// a delimiter the decoder is back in step.
    #[test]
    fn garbage_between_frames_only_costs_the_frames_it_touches(
        msgs in proptest::collection::vec(follower_msg(), 1..8),
        junk in proptest::collection::vec(proptest::collection::vec(any::<u8>(), 0..40), 8),
    ) {
        let mut stream = Vec::new();
        let mut sent = Vec::new();
        for (i, m) in msgs.iter().enumerate() {
            stream.extend(&junk[i]);
            stream.push(0); // the sender's leading delimiter: resynchronise
            stream.extend(enc(i as u32, m));
            sent.push(Frame { seq: i as u32, msg: *m });
        }
        let (ok, _) = feed::<ToFollower>(&mut Decoder::new(SeqPolicy::Session), &stream);
        // The leading delimiter isolates each frame from the junk before it: all arrive.
        prop_assert_eq!(ok.len(), sent.len());
        for (a, b) in ok.iter().zip(&sent) {
            prop_assert!(same(a, b));
        }
    }

    /// Every single-bit flip anywhere in an encoded frame is rejected.
    #[test]
    fn every_single_bit_flip_is_rejected(seq in any::<u32>(), m in leader_msg()) {
        let bytes = enc(seq, &m);
        for i in 0..bytes.len() {
            for bit in 0..8 {
                let mut b = bytes.clone();
                b[i] ^= 1 << bit;
                b.push(0); // a following delimiter, as the next frame would bring
                let (ok, err) = feed::<ToLeader>(&mut Decoder::new(SeqPolicy::Any), &b);
                prop_assert!(ok.is_empty(), "flip of byte {} bit {} was accepted", i, bit);
                prop_assert!(!err.is_empty(), "flip of byte {} bit {} went unreported", i, bit);
            }
        }
    }

    /// Every truncation of a frame is rejected.
    #[test]
    fn truncated_frames_are_rejected(seq in any::<u32>(), m in follower_msg()) {
        let bytes = enc(seq, &m);
        for cut in 1..bytes.len() - 1 {
            let mut b = bytes[..cut].to_vec();
            b.push(0);
            let (ok, err) = feed::<ToFollower>(&mut Decoder::new(SeqPolicy::Any), &b);
            prop_assert!(ok.is_empty(), "truncation at {} accepted", cut);
            prop_assert_eq!(err.len(), 1);
        }
    }
}

#[test]
fn oversized_and_out_of_order_frames_are_typed_errors() {
    let mut d = Decoder::new(SeqPolicy::Session);
    let long = vec![0x55u8; MAX_FRAME + 10];
    let (ok, err) = feed::<ToFollower>(&mut d, &[long.as_slice(), &[0]].concat());
    assert!(ok.is_empty());
    assert_eq!(err, vec![FrameError::Oversized]);
    let s = ToFollower::Sensors(FollowerSensors::default());
    let (ok, _) = feed::<ToFollower>(&mut d, &enc(5, &s));
    assert_eq!(ok.len(), 1);
    let (ok, err) = feed::<ToFollower>(&mut d, &enc(5, &s));
    assert!(ok.is_empty());
    assert_eq!(err, vec![FrameError::OutOfOrder { last: 5, got: 5 }]);
    let (ok, _) = feed::<ToFollower>(&mut d, &enc(9, &s));
    assert_eq!(ok.len(), 1);
    assert_eq!(d.stats().seq_gaps, 3);
    assert_eq!(d.stats().total_errors(), 2);
    // A frame of the wrong kind passes the CRC but not the decoder.
    let cmd = enc(10, &Command::default());
    let (ok, err) = feed::<ToLeader>(&mut Decoder::new(SeqPolicy::Any), &cmd);
    assert!(ok.is_empty());
    assert!(matches!(err[0], FrameError::Decode | FrameError::TrailingBytes { .. }), "{err:?}");
}

/// The endpoint parses `ToRobot`'s variant tag by hand: 0 Configure, 1 Sensors, 2 Tick, right after
/// the frame's varint `seq`, as postcard encodes them.
#[test]
fn torobot_variant_tags_are_what_the_endpoint_parses() {
    use tacit_controllers::protocol::wire::ToRobot;
    let cfg = tacit_controllers::Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: 7u8 };
    for (msg, tag) in [(ToRobot::Configure(cfg), 0u8), (ToRobot::Sensors(9u8), 1), (ToRobot::<u8, u8>::Tick, 2)] {
        let body = postcard::to_allocvec(&tacit_controllers::protocol::wire::Frame { seq: 5, msg }).unwrap();
        assert_eq!((body[0], body[1]), (5, tag), "{body:?}");
    }
}
