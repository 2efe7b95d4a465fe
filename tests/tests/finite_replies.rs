//! No reply field is ever NaN or infinite (issue 30): the headings the Scenario A images range-check,
//! and a sweep of every image over extreme-but-accepted parameters and readings. (The B1 follower's
//! bounded estimator gain and target inertia are checked beside the law, in `controllers/tests/one_d.rs`.)

mod common;

use common::images::{self, Image};
use serde_json::Value;
use tacit_controllers::*;

fn leaders() -> Vec<(String, Leader)> {
    ["a1-follower-manoeuvres", "a2-open-loop-forward", "a5-closed-loop-backward-pos", "a8-closed-loop-tracking"]
        .iter()
        .map(|n| {
            let sc = tacit_tests::load(n);
            let mut l = Leader::new();
            let cfg = Configure { control_rate_hz: sc.sim.control_rate_hz as f32, hold_ticks: 20, params: sc.leader };
            l.configure(&cfg).unwrap();
            (n.to_string(), l)
        })
        .collect()
}

fn is_sensor_fault(c: &Command) -> bool {
    c.status.mode == Mode::Fault && c.status.flags & flags::SENSOR_FAULT != 0 && (c.u_mps, c.r_radps) == (0.0, 0.0)
}

/// The leader ran its law on θ_l = 10³⁰ rad (1.26 m/s commanded): a heading or φ_l beyond
/// ±4096 rad is now a sensor fault with a zero command, like a position beyond its range; so is
/// the follower's odometry heading. At the limit itself the law runs.
#[test]
fn headings_beyond_their_range_are_sensor_faults() {
    let good = LeaderSensors { x_m: 4.0, y_m: 1.0, theta_rad: 0.3, phi_l_rad: 0.1 };
    for (name, mut l) in leaders() {
        for bad in [1e30f32, -1e30, 4097.0, -4097.0] {
            let c = l.step(&LeaderSensors { theta_rad: bad, ..good });
            assert!(is_sensor_fault(&c), "{name}: θ_l = {bad}: {c:?}");
            let c = l.step(&LeaderSensors { phi_l_rad: bad, ..good });
            assert!(is_sensor_fault(&c), "{name}: φ_l = {bad}: {c:?}");
        }
        let c = l.step(&LeaderSensors { theta_rad: 4096.0, phi_l_rad: 0.0, ..good });
        assert!(c.status.flags & flags::SENSOR_FAULT == 0, "{name}: θ_l = 4096 is in range: {c:?}");
    }
    let sc = tacit_tests::load("a1-follower-manoeuvres");
    let mut f = Follower::new();
    f.configure(&Configure { control_rate_hz: 5000.0, hold_ticks: 20, params: sc.follower }).unwrap();
    let good = FollowerSensors { force_n: 40.0, torque_nm: 8.0, ..Default::default() };
    for bad in [1e30f32, -1e30, 4097.0] {
        let c = f.step(&FollowerSensors { odom_theta_rad: bad, ..good });
        assert!(is_sensor_fault(&c), "odometry θ = {bad}: {c:?}");
    }
    let c = f.step(&FollowerSensors { odom_theta_rad: -4096.0, ..good });
    assert_eq!(c.status.mode, Mode::Running, "{c:?}");
}

/// The readings a sweep steps on: each field alone at each extreme (then a zero frame, which shows
/// whether the bad one corrupted the state), and pseudo-random frames of extremes.
fn readings(n: usize, full: bool) -> Vec<Vec<f32>> {
    const X: [f32; 10] = [0.0, 1e-30, -1.0, 0.5, 1e3, -1e3, 1e30, -1e30, f32::INFINITY, f32::NAN];
    let mut out = vec![vec![0.0; n]];
    if full {
        for i in 0..n {
            for x in X {
                let mut r = vec![0.0; n];
                r[i] = x;
                out.push(r);
                out.push(vec![0.0; n]);
            }
        }
    }
    let mut seed = 0x2545_f491_4f6c_dd1du64;
    for _ in 0..12 {
        out.push(
            (0..n)
                .map(|_| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    X[(seed % X.len() as u64) as usize]
                })
                .collect(),
        );
        out.push(vec![0.0; n]);
    }
    out
}

/// A reply whose every f32 is finite (serde_json writes a non-finite one as `null`) and whose
/// margin, when the law did not run, is the defined 1.
fn check(reply: &Value) -> Result<(), String> {
    fn nulls(v: &Value) -> bool {
        match v {
            Value::Null => true,
            Value::Array(a) => a.iter().any(nulls),
            Value::Object(m) => m.values().any(nulls),
            _ => false,
        }
    }
    if nulls(reply) {
        return Err("a non-finite field".into());
    }
    let status = &reply["status"];
    if status["mode"] != "Running" && status["funnel_margin"] != 1.0 {
        return Err("a reply that did not run the law with a margin other than 1".into());
    }
    Ok(())
}

/// Every image, configured from every shipped file and from every one-leaf mutation of it that it
/// accepts (each numeric key at 0, −1, ±10⁻³⁰, ±10³⁰, ±∞, 3·10³⁸; each array cut), stepped on
/// extreme readings: every command and status field is finite, and a reply that did not run the
/// law carries funnel_margin = 1.
#[test]
fn every_reply_field_is_finite_over_extreme_parameters_and_readings() {
    let mut failures = Vec::new();
    let mut accepted = 0usize;
    for Image { name, sensors, configs } in images::images() {
        let (full, short) = (readings(sensors, true), readings(sensors, false));
        for (file, base) in &configs {
            let mut tried = vec![("as shipped".to_string(), base.clone(), &full)];
            tried.extend(images::mutations(base).into_iter().map(|(what, v)| (what, v, &short)));
            for (what, v, r) in tried {
                let Some(replies) = images::run(name, &v, r) else { continue };
                accepted += 1;
                for (k, reply) in replies.iter().enumerate() {
                    if let Err(e) = check(reply) {
                        failures.push(format!("{name} ({file}, {what}), reading {:?}: {e}: {reply}", r[k]));
                        break;
                    }
                }
            }
        }
    }
    assert!(accepted > 1000, "only {accepted} configurations accepted: the sweep does not reach the laws");
    assert!(
        failures.is_empty(),
        "{} failures, the first 20:\n{}",
        failures.len(),
        failures[..failures.len().min(20)].join("\n")
    );
}
