//! Faults: each kind injected by the simulator does what the guide's table (book/src/faults.md) says, the robots
//! answer missing frames by holding then braking (`LinkLost`) and recover, and nothing panics or
//! commands a NaN.

use std::cell::RefCell;
use std::rc::Rc;
use tacit_controllers::{flags, Configure, Controller, Follower, FollowerSensors, Mode};
use tacit_sim::link::faults::{Counts, Faults, FaultyLink, RobotFaults, SensorFault};
use tacit_sim::link::{LinkError, RobotLink};
use tacit_sim::{LinkKind, Record, Scenario, Simulation};
use tacit_tests::{load, scenario_path};

/// A link that records what reaches the robot and answers with a counter in `u_mps`.
struct Capture {
    got: Rc<RefCell<Vec<Option<FollowerSensors>>>>,
    pending: Option<FollowerSensors>,
    ticks: u32,
}

impl RobotLink<Follower> for Capture {
    fn configure(&mut self, _: &Configure<<Follower as Controller>::Params>) -> Result<(), LinkError> {
        Ok(())
    }
    fn send(&mut self, s: &FollowerSensors) -> Result<(), LinkError> {
        self.pending = Some(*s);
        Ok(())
    }
    fn receive(&mut self) -> Result<tacit_controllers::Command, LinkError> {
        self.got.borrow_mut().push(self.pending.take());
        self.ticks += 1;
        let mut c = tacit_controllers::Command::zero(Mode::Running, 0);
        c.u_mps = self.ticks as f32;
        Ok(c)
    }
}

/// Feeds `n` ticks of a constant clean frame through `f`; returns what reached the robot each tick
/// (None: nothing), the commands the actuators got, and the counts.
fn through(f: RobotFaults, n: usize) -> (Vec<Option<FollowerSensors>>, Vec<f32>, tacit_sim::link::faults::FaultCounts) {
    let got = Rc::new(RefCell::new(Vec::new()));
    let counts = Counts::default();
    let inner = Box::new(Capture { got: got.clone(), pending: None, ticks: 0 });
    let mut link = FaultyLink::<Follower>::new(inner, &f, 7, 1, 1000.0, counts.clone());
    let clean = FollowerSensors { force_n: 40.0, torque_nm: 1.0, odom_x_m: 0.5, odom_y_m: -0.25, odom_theta_rad: 0.1 };
    let mut cmds = Vec::new();
    for _ in 0..n {
        link.send(&clean).unwrap();
        cmds.push(link.receive().unwrap().u_mps);
    }
    let out = got.borrow().clone();
    let c = *counts.borrow();
    (out, cmds, c)
}

fn force(f: SensorFault) -> RobotFaults {
    RobotFaults { sensor: vec![f], ..Default::default() }
}

fn sensor(channel: &str) -> SensorFault {
    SensorFault::on(channel)
}

fn forces(got: &[Option<FollowerSensors>]) -> Vec<f64> {
    got.iter().map(|s| s.expect("delivered").force_n as f64).collect()
}

fn mean_std(v: &[f64]) -> (f64, f64) {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (m, (v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / v.len() as f64).sqrt())
}

/// Lag-1 autocorrelation.
fn lag1(v: &[f64]) -> f64 {
    let (m, s) = mean_std(v);
    v.windows(2).map(|w| (w[0] - m) * (w[1] - m)).sum::<f64>() / ((v.len() - 1) as f64 * s * s)
}

#[test]
fn white_and_band_limited_noise_have_the_set_sigma_and_spectrum() {
    let white = forces(&through(force(SensorFault { noise_sigma: 0.5, ..sensor("force_n") }), 20_000).0);
    let (m, s) = mean_std(&white);
    assert!((m - 40.0).abs() < 0.02 && (s - 0.5).abs() < 0.02, "white: mean {m}, σ {s}");
    assert!(lag1(&white).abs() < 0.03, "white noise is uncorrelated: {}", lag1(&white));
    let band = forces(
        &through(force(SensorFault { noise_sigma: 0.5, noise_bandwidth_hz: Some(10.0), ..sensor("force_n") }), 50_000)
            .0,
    );
    let (m, s) = mean_std(&band);
    assert!((m - 40.0).abs() < 0.1 && (s - 0.5).abs() < 0.05, "band-limited: mean {m}, σ {s}");
    // A first-order low-pass at 10 Hz sampled at 1 kHz: ρ(1) = e^(−2π·10/1000) ≈ 0.939.
    assert!((lag1(&band) - (-std::f64::consts::TAU * 0.01).exp()).abs() < 0.01, "ρ(1) = {}", lag1(&band));
    // The other channels are untouched.
    let got = through(force(SensorFault { noise_sigma: 0.5, ..sensor("force_n") }), 10).0;
    assert!(got.iter().all(|s| s.unwrap().torque_nm == 1.0 && s.unwrap().odom_theta_rad == 0.1));
}

#[test]
fn bias_drift_and_quantisation() {
    let v = forces(&through(force(SensorFault { bias: 2.0, drift_per_s: 1.0, ..sensor("force_n") }), 1001).0);
    assert_eq!(v[0], 42.0);
    assert!((v[1000] - 43.0).abs() < 1e-4, "after 1 s of 1 N/s drift: {}", v[1000]);
    // A 4-bit ADC over [0, 75]: steps of 5 N; 40 N is on the grid, 40 + 1.2 rounds back to 40.
    let adc = |bias: f64| SensorFault { bias, adc_bits: Some(4), adc_range: Some([0.0, 75.0]), ..sensor("force_n") };
    assert!(forces(&through(force(adc(1.2)), 5).0).iter().all(|&f| f == 40.0));
    assert!(forces(&through(force(adc(3.0)), 5).0).iter().all(|&f| f == 45.0));
    // And clips at the range.
    assert!(forces(&through(force(adc(100.0)), 5).0).iter().all(|&f| f == 75.0));
}

#[test]
fn a_stuck_sensor_freezes_then_recovers() {
    let f = SensorFault { drift_per_s: 10.0, stuck_from_s: Some(0.1), stuck_until_s: Some(0.2), ..sensor("force_n") };
    let v = forces(&through(force(f), 300).0);
    assert!(v[99] < v[100] || (v[99] - 40.99).abs() < 1e-3);
    assert!(v[100..200].iter().all(|&x| x == v[100]), "frozen over [0.1, 0.2) s");
    assert!(v[200] > v[100] + 0.9, "moving again after: {} vs {}", v[200], v[100]);
}

#[test]
fn latency_delays_frames_and_commands() {
    let (got, cmds, _) = through(RobotFaults { latency_ticks: 3, command_latency_ticks: 2, ..Default::default() }, 10);
    assert!(got[..3].iter().all(Option::is_none) && got[3..].iter().all(Option::is_some), "{got:?}");
    // Commands: the k-th answer reaches the actuators 2 ticks later; zero before the first.
    assert_eq!(&cmds[..5], &[0.0, 0.0, 1.0, 2.0, 3.0]);
}

#[test]
fn drops_come_in_bursts_at_the_set_rate_in_both_directions() {
    let (got, _, c) =
        through(RobotFaults { drop_probability: 0.01, drop_burst_ticks: 5, ..Default::default() }, 100_000);
    let lost = got.iter().filter(|s| s.is_none()).count();
    assert_eq!(lost as u64, c.sensor_frames_dropped);
    // Each drop starts with probability p on a delivered frame and lasts 5: about 5p/(1 + 5p) lost.
    let expected = 100_000.0 * 0.05 / 1.05;
    assert!((lost as f64 - expected).abs() < 0.1 * expected, "lost {lost}, expected ≈ {expected}");
    let runs: Vec<usize> = got.split(|s| s.is_some()).map(|r| r.len()).filter(|&n| n > 0).collect();
    assert!(runs.iter().all(|&n| n % 5 == 0), "bursts of 5: {:?}", &runs[..runs.len().min(20)]);
    let (_, cmds, c) = through(RobotFaults { command_drop_probability: 0.2, ..Default::default() }, 10_000);
    assert!((c.commands_dropped as f64 - 2000.0).abs() < 200.0, "{}", c.commands_dropped);
    // A lost command leaves the actuators on the previous one: the counter repeats, never jumps back.
    assert!(cmds.windows(2).all(|w| w[1] >= w[0]) && cmds.windows(2).any(|w| w[1] == w[0]));
}

fn with_faults(name: &str, faults: &str) -> Scenario {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    Scenario::parse(&format!("{text}\n{faults}"), name).unwrap_or_else(|e| panic!("{e}"))
}

fn records(sc: &Scenario, link: LinkKind) -> (Vec<Record>, [tacit_sim::link::faults::FaultCounts; 2]) {
    let mut sim = Simulation::new(sc, link).unwrap();
    let mut out = Vec::new();
    while let Some(r) = sim.step().unwrap() {
        out.push(*r);
    }
    (out, sim.fault_counts())
}

fn finite(r: &Record) -> bool {
    [r.leader.u_mps, r.leader.r_radps, r.follower.u_mps, r.follower.r_radps].iter().all(|v| v.is_finite())
}

/// The lost link: the follower's link cut for 0.5 s in A5-1khz. Within `hold_ticks` the
/// follower brakes to zero and reports `LinkLost`; when frames return it runs again, and by the end
/// the closed loop has converged with the follower aligned and inside its funnels.
#[test]
fn a5_follower_link_cut_for_half_a_second_brakes_then_recovers() {
    let sc = with_faults(
        "a5-closed-loop-backward-pos-1khz",
        "[faults]\nseed = 1\n[faults.follower]\nsilent_s = [[5.0, 5.5]]\n",
    );
    let hold = sc.sim.hold_ticks as usize;
    let (recs, counts) = records(&sc, LinkKind::InProc);
    assert_eq!(counts[1].sensor_frames_silenced, 500);
    let cut = recs.iter().position(|r| r.t >= 5.0).unwrap();
    // Held for hold_ticks ticks (STALE), then zero and LinkLost until the frames return.
    for r in &recs[cut..cut + hold] {
        assert!(r.follower.status.mode == Mode::Running && r.follower.status.flags & flags::STALE != 0, "{r:?}");
    }
    for r in &recs[cut + hold..cut + 500] {
        let s = r.follower.status;
        assert!(s.mode == Mode::LinkLost && s.flags & flags::LINK_LOST != 0, "t = {}: {s:?}", r.t);
        assert!(r.follower.u_mps == 0.0 && r.follower.r_radps == 0.0, "braked to zero");
    }
    // The follower stands still while braked.
    let (a, b) = (&recs[cut + hold + 1].state, &recs[cut + 499].state);
    assert_eq!((a.x_f, a.y_f, a.theta_f), (b.x_f, b.y_f, b.theta_f));
    assert_eq!(recs[cut + 500].follower.status.mode, Mode::Running, "running again on the first frame back");
    assert!(recs.iter().all(finite));
    // By the end the claims hold again: converged, aligned, inside the funnels over the last 10 s.
    let f_d = sc.follower.force_desired_n as f64;
    let tail = &recs[recs.len() - 10_000..];
    assert!(tail.iter().all(|r| r.in_funnels(f_d)), "funnel broken in the last 10 s");
    let last = recs.last().unwrap();
    assert!(last.state.theta_l.abs() < 0.05 && last.derived.phi_l.abs() < 0.05, "{:?}", last.derived);
    assert!((last.state.x_l.powi(2) + last.state.y_l.powi(2)).sqrt() < 1.6, "leader near the goal: {:?}", last.state);
}

/// Every fault kind on a whole A5-1khz run over `bytes` (so byte damage applies): no panic, no
/// non-finite command, and each fault's trace in the counts and the status words.
#[test]
fn every_fault_kind_runs_without_panic_or_nan() {
    let cases = [
        ("noise", "[[faults.follower.sensor]]\nchannel = \"force_n\"\nnoise_sigma = 0.3\nnoise_bandwidth_hz = 50.0\n"),
        ("bias", "[[faults.follower.sensor]]\nchannel = \"torque_nm\"\nbias = 0.1\ndrift_per_s = 0.001\n"),
        ("adc", "[[faults.follower.sensor]]\nchannel = \"force_n\"\nadc_bits = 12\nadc_range = [0.0, 100.0]\n"),
        ("stuck", "[[faults.leader.sensor]]\nchannel = \"phi_l_rad\"\nstuck_from_s = 2.0\nstuck_until_s = 2.2\n"),
        ("latency", "[faults.follower]\nlatency_ticks = 2\ncommand_latency_ticks = 1\n"),
        (
            "drops",
            "[faults.follower]\ndrop_probability = 0.01\ndrop_burst_ticks = 3\ncommand_drop_probability = 0.01\n",
        ),
        ("damage", "[faults.follower]\nbit_flip_per_byte = 0.001\ngarbage_per_frame = 0.01\n"),
        ("silent", "[faults.leader]\nsilent_s = [[1.0, 1.1]]\n"),
    ];
    for (what, table) in cases {
        let mut sc = with_faults("a5-closed-loop-backward-pos-1khz", &format!("[faults]\nseed = 3\n{table}"));
        sc.sim.duration_s = 4.0;
        let (recs, counts) = records(&sc, LinkKind::Bytes);
        assert_eq!(recs.len(), 4000, "{what}");
        assert!(recs.iter().all(finite), "{what}: a non-finite command");
        let stale = |f: fn(&Record) -> u16| recs.iter().filter(|r| f(r) & flags::STALE != 0).count();
        match what {
            "drops" => {
                assert!(counts[1].sensor_frames_dropped > 0 && counts[1].commands_dropped > 0, "{counts:?}");
                // Each dropped frame is a held tick, except where the held command itself was lost.
                let held = stale(|r| r.follower.status.flags) as u64;
                let c = counts[1];
                assert!(
                    held <= c.sensor_frames_dropped && held + c.commands_dropped >= c.sensor_frames_dropped,
                    "{held} {c:?}"
                );
            }
            "damage" => {
                let rejected = recs.last().unwrap().follower.status.frame_errors as u64;
                assert!(counts[1].sensor_frames_damaged > 0 && rejected > 0, "{counts:?}");
                // Every damaged frame is rejected (garbage with a zero byte may split into two).
                assert!(rejected >= counts[1].sensor_frames_damaged, "{rejected} < {counts:?}");
            }
            "silent" => assert_eq!(counts[0].sensor_frames_silenced, 100),
            _ => {}
        }
    }
}

/// Impossible fault parameters are refused before the run, naming the key.
#[test]
fn bad_fault_parameters_are_refused_by_name() {
    let text = std::fs::read_to_string(scenario_path("a5-closed-loop-backward-pos-1khz")).unwrap();
    for (table, key) in [
        ("[faults.follower]\ndrop_probability = 1.5\n", "faults.follower.drop_probability"),
        ("[[faults.follower.sensor]]\nchannel = \"speed\"\n", "faults.follower.sensor[0].channel"),
        ("[[faults.leader.sensor]]\nchannel = \"x_m\"\nnoise_bandwidth_hz = 600.0\n", "noise_bandwidth_hz"),
        ("[[faults.leader.sensor]]\nchannel = \"x_m\"\nadc_bits = 12\n", "adc_bits"),
        ("[faults.leader]\nsilent_s = [[2.0, 1.0]]\n", "faults.leader.silent_s[0]"),
        ("[faults.leader]\ndrop_burst_ticks = 0\n", "drop_burst_ticks"),
    ] {
        let err = Scenario::parse(&format!("{text}\n[faults]\nseed = 0\n{table}"), "t.toml").expect_err(table);
        assert!(err.to_string().contains(key), "{table}: {err}");
    }
    // Byte damage needs bytes.
    let sc = with_faults(
        "a5-closed-loop-backward-pos-1khz",
        "[faults]\nseed = 0\n[faults.follower]\nbit_flip_per_byte = 0.01\n",
    );
    let err = Simulation::new(&sc, LinkKind::InProc).err().expect("refused on inproc");
    assert!(err.to_string().contains("--link bytes"), "{err}");
    let _ = load("a5-closed-loop-backward-pos-1khz");
}

/// The same seed gives the same faulty run, bit for bit; another seed does not.
#[test]
fn faulty_runs_are_reproducible() {
    let table = "[faults]\nseed = 11\n[faults.follower]\ndrop_probability = 0.02\n[[faults.follower.sensor]]\nchannel = \"force_n\"\nnoise_sigma = 0.2\n";
    let mut a = with_faults("a5-closed-loop-backward-pos-1khz", table);
    a.sim.duration_s = 2.0;
    let (ra, _) = records(&a, LinkKind::InProc);
    let (rb, _) = records(&a, LinkKind::InProc);
    let bits = |r: &[Record]| r.iter().flat_map(tacit_tests::record_bits).collect::<Vec<_>>();
    assert!(bits(&ra) == bits(&rb));
    let (rc, _) = records(&a, LinkKind::Bytes);
    assert!(bits(&ra) == bits(&rc), "inproc and bytes agree under the same faults");
    let mut other: Faults = a.faults.clone().unwrap();
    other.seed = 12;
    a.faults = Some(other);
    let (rd, _) = records(&a, LinkKind::InProc);
    assert!(bits(&ra) != bits(&rd));
}

/// `tacit robustness`'s study: reproducible, every claim holds on the clean point, and the heaviest
/// point of every axis but drops breaks at least one claim on A5-1khz (so the sweep reaches a limit).
#[test]
fn robustness_study_is_reproducible_and_finds_limits() {
    use tacit_sim::commands::robustness::{limits, study, Axis, Subject};
    let a5 = Subject::load(&scenario_path("a5-closed-loop-backward-pos-1khz")).unwrap();
    let p1 = study(&a5, 1, || {});
    let p2 = study(&a5, 1, || {});
    let flat = |p: &[tacit_sim::commands::robustness::Point]| format!("{p:?}");
    assert_eq!(flat(&p1), flat(&p2), "same seed, same study");
    for axis in Axis::ALL {
        let row: Vec<_> = p1.iter().filter(|p| p.axis == axis).collect();
        assert_eq!(row.len(), axis.grid().len());
        assert!(row.iter().all(|p| p.error.is_none()), "{row:?}");
        assert!(row.last().unwrap().claims.iter().any(|c| !c.1), "{axis:?}: nothing breaks at the top of the grid");
        if let Axis::NoiseAtLatency(_) = axis {
            // Latency alone already breaks this file's funnel: the combined axes fail at σ = 0.
            assert!(row[0].value == 0.0 && !row[0].claims[0].1, "{axis:?}: {:?}", row[0]);
        } else {
            assert!(row[0].value == 0.0 && row[0].claims.iter().all(|c| c.1), "{axis:?}: clean run fails {:?}", row[0]);
        }
    }
    // The funnel is the most fragile claim: one tick of latency already breaks it at 1 kHz.
    let l = limits(&p1, &a5.claim_names());
    assert_eq!(l[1].1[0], (Some(0.0), false), "{l:?}");
    let b1 = Subject::load(&tacit_sim::default_scenario_dir().join("manipulator/b1-sinusoid-1d.toml")).unwrap();
    let pb = study(&b1, 1, || {});
    assert!(pb.iter().filter(|p| p.value == 0.0).all(|p| p.claims.iter().all(|c| c.1)), "{pb:?}");
}

/// Issue 18's bar for the robot-grade files: with their 20 ms motor lag, every claim holds with white
/// force noise of σ = 0.5 N (0.25 N·m on the torque) and both robots' frames 2 ticks late, and at
/// every smaller σ of the grid. A scripted leader's third claim is the contact's, not a goal's.
#[test]
fn robot_grade_files_keep_every_claim_with_noise_latency_and_motor_lag_at_once() {
    use tacit_sim::commands::robustness::{limits, study, Axis, Subject};
    for name in
        ["a5-closed-loop-backward-pos-robot", "a5-closed-loop-backward-pos-robot-500hz", "a1-follower-manoeuvres-robot"]
    {
        let sc = load(name);
        assert_eq!(sc.plant.motor_lag_s, 0.02, "{name}");
        let subject = Subject::load(&scenario_path(name)).unwrap();
        let points = study(&subject, 1, || {});
        let claims = subject.claim_names();
        let (_, per_claim) = limits(&points, &claims).into_iter().find(|(a, _)| *a == Axis::NoiseAtLatency(2)).unwrap();
        for (claim, (last, all)) in claims.iter().zip(per_claim) {
            assert!(all || last.is_some_and(|v| v >= 0.5), "{name}: `{claim}` holds only up to σ = {last:?}");
        }
        if name.starts_with("a1") {
            assert_eq!(claims[2], "contact intact");
        }
        // The guide's table (book/src/faults.md) is this study's, verbatim.
        let page = tacit_tests::guide_page("faults.md");
        let table = tacit_sim::commands::robustness::table(&subject, &points);
        assert!(
            page.contains(&table),
            "book/src/faults.md's robustness table for {name} differs from the study's:\n{table}"
        );
    }
}
