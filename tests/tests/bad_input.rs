//! Bad input: NaN and infinite sensors, and invalid scenario files.

use proptest::prelude::*;
use tacit_controllers::*;
use tacit_sim::Scenario;
use tacit_tests::{load, scenario_path, MOBILE};

fn configured_follower() -> Follower {
    let sc = load("a1-follower-manoeuvres");
    let mut f = Follower::new();
    f.configure(&Configure { control_rate_hz: 5000.0, hold_ticks: sc.sim.hold_ticks, params: sc.follower }).unwrap();
    f
}

fn configured_leaders() -> Vec<Leader> {
    ["a1-follower-manoeuvres", "a2-open-loop-forward", "a5-closed-loop-backward-pos", "a8-closed-loop-tracking"]
        .iter()
        .map(|n| {
            let sc = load(n);
            let mut l = Leader::new();
            l.configure(&Configure {
                control_rate_hz: sc.sim.control_rate_hz as f32,
                hold_ticks: sc.sim.hold_ticks,
                params: sc.leader,
            })
            .unwrap();
            l
        })
        .collect()
}

const BAD: [f32; 3] = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY];

fn assert_fault(c: &Command, what: &str) {
    assert_eq!(c.status.mode, Mode::Fault, "{what}");
    assert!(c.status.flags & flags::SENSOR_FAULT != 0, "{what}");
    assert_eq!((c.u_mps, c.r_radps), (0.0, 0.0), "{what}");
}

#[test]
fn non_finite_sensors_give_a_fault_and_zero_commands() {
    let good = FollowerSensors { force_n: 40.0, torque_nm: 8.0, ..Default::default() };
    for bad in BAD {
        for field in 0..5 {
            let mut f = configured_follower();
            let mut s = good;
            match field {
                0 => s.force_n = bad,
                1 => s.torque_nm = bad,
                2 => s.odom_x_m = bad,
                3 => s.odom_y_m = bad,
                _ => s.odom_theta_rad = bad,
            }
            assert_fault(&f.step(&s), &format!("follower field {field} = {bad}"));
            // And it recovers on the next good sample.
            let c = f.step(&good);
            assert_eq!(c.status.mode, Mode::Running);
        }
    }
    let good = LeaderSensors { x_m: 4.0, y_m: 1.0, theta_rad: 0.3, phi_l_rad: 0.0 };
    for bad in BAD {
        for field in 0..4 {
            for mut l in configured_leaders() {
                let mut s = good;
                match field {
                    0 => s.x_m = bad,
                    1 => s.y_m = bad,
                    2 => s.theta_rad = bad,
                    _ => s.phi_l_rad = bad,
                }
                assert_fault(&l.step(&s), &format!("leader field {field} = {bad}"));
            }
        }
    }
}

#[test]
fn out_of_range_sensors_give_a_fault() {
    let mut f = configured_follower();
    assert_fault(&f.step(&FollowerSensors { force_n: 1.0e6, ..Default::default() }), "huge force");
    let mut l = configured_leaders().remove(2);
    assert_fault(&l.step(&LeaderSensors { x_m: 1.0e5, ..Default::default() }), "leader far away");
}

#[test]
fn unconfigured_controllers_command_zero() {
    let c = Follower::new().step(&FollowerSensors::default());
    assert_eq!((c.u_mps, c.r_radps, c.status.mode), (0.0, 0.0, Mode::Unconfigured));
    assert!(c.status.flags & flags::NOT_CONFIGURED != 0);
    let c = Leader::new().step(&LeaderSensors::default());
    assert_eq!((c.u_mps, c.r_radps, c.status.mode), (0.0, 0.0, Mode::Unconfigured));
}

proptest! {
    /// Any f32 sensor values: never a NaN or infinite command.
    #[test]
    fn commands_are_always_finite(a in any::<f32>(), b in any::<f32>(), c in any::<f32>(), d in any::<f32>(), e in any::<f32>(), n in 0u32..50) {
        let mut f = configured_follower();
        let mut leaders = configured_leaders();
        for _ in 0..n {
            f.step(&FollowerSensors { force_n: 40.0, torque_nm: 8.0, ..Default::default() });
        }
        let cmd = f.step(&FollowerSensors { force_n: a, torque_nm: b, odom_x_m: c, odom_y_m: d, odom_theta_rad: e });
        prop_assert!(cmd.u_mps.is_finite() && cmd.r_radps.is_finite());
        for l in leaders.iter_mut() {
            let cmd = l.step(&LeaderSensors { x_m: a, y_m: b, theta_rad: c, phi_l_rad: d });
            prop_assert!(cmd.u_mps.is_finite() && cmd.r_radps.is_finite(), "{:?}", cmd);
        }
    }

}

proptest! {
    /// B1 and B2 controllers, configured from the shipped files, over arbitrary f32 readings: never
    /// a NaN or infinite command.
    #[test]
    fn scenario_b_commands_are_always_finite(v in proptest::collection::vec(any::<f32>(), 15)) {
        use tacit_controllers::manip::one_d::{ManipFollower, ManipLeader, ManipSensors};
        use tacit_controllers::manip::arms::{ArmSensors, PlanarFollower, PlanarLeader};
        let dir = tacit_sim::default_scenario_dir().join("manipulator");
        let b1 = tacit_sim::one_d::pair::ManipScenario::load(&dir.join("b1-sinusoid-1d.toml")).unwrap();
        let mut ml = ManipLeader::new();
        ml.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: b1.leader }).unwrap();
        let mut mf = ManipFollower::new();
        mf.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: b1.follower }).unwrap();
        let s = ManipSensors { position_m: v[0], velocity_mps: v[1], force_n: v[2] };
        for c in [ml.step(&s), mf.step(&s)] {
            prop_assert!(c.force_n.is_finite() && c.desired_m.is_finite(), "{:?}", c);
        }
        let b2 = tacit_sim::arms::PlanarScenario::load(&dir.join("b2-planar-transport.toml")).unwrap();
        let mut pl = PlanarLeader::new();
        pl.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: b2.leader.clone() }).unwrap();
        let mut pf = PlanarFollower::new();
        pf.configure(&Configure { control_rate_hz: 1000.0, hold_ticks: 20, params: b2.follower.clone() }).unwrap();
        let s = ArmSensors::<3, 6> {
            q: nalgebra::SVector::from_fn(|k, _| v[k]),
            qd: nalgebra::SVector::from_fn(|k, _| v[6 + k]),
            wrench: nalgebra::SVector::from_fn(|k, _| v[12 + k]),
        };
        for c in [pl.step(&s), pf.step(&s)] {
            prop_assert!(c.torque.iter().chain(c.task_force.iter()).chain(c.desired.iter()).all(|x| x.is_finite()), "{:?}", c);
        }
    }
}

/// The follower's sensor frame has no field that could carry the leader's information: this
/// destructuring stops compiling if one is ever added.
#[test]
fn follower_frame_holds_only_its_own_sensors() {
    let FollowerSensors { force_n, torque_nm, odom_x_m, odom_y_m, odom_theta_rad } = FollowerSensors::default();
    assert_eq!([force_n, torque_nm, odom_x_m, odom_y_m, odom_theta_rad], [0.0; 5]);
}

fn mutate(name: &str, key: &str, value: &str) -> String {
    let text = std::fs::read_to_string(scenario_path(name)).unwrap();
    let mut found = false;
    let out: Vec<String> = text
        .lines()
        .map(|l| {
            if l.split('=').next().map(str::trim) == Some(key) && !found {
                found = true;
                format!("{key} = {value}")
            } else {
                l.to_string()
            }
        })
        .collect();
    assert!(found, "{name} has no key {key}");
    out.join("\n")
}

#[test]
fn invalid_scenarios_are_refused_naming_the_key() {
    let cases = [
        ("a1-follower-manoeuvres", "rho_f0_n", "5.0", "follower.rho_f0_n", "Assumption 2.1"),
        ("a1-follower-manoeuvres", "rho_tau0_nm", "4.0", "follower.rho_tau0_nm", "Assumption 2.2"),
        ("a1-follower-manoeuvres", "k_f_mps", "0.0", "follower.k_f_mps", "> 0"),
        ("a1-follower-manoeuvres", "k_tau_radps", "-1.0", "follower.k_tau_radps", "> 0"),
        ("a1-follower-manoeuvres", "rho_f_inf_n", "60.0", "follower.rho_f0_n", "rho_f_inf_n"),
        ("a1-follower-manoeuvres", "torque_max_nm", "45.0", "follower.torque_max_nm", ""),
        ("a1-follower-manoeuvres", "control_rate_hz", "0.0", "sim.control_rate_hz", "[1, 1e6]"),
        ("a1-follower-manoeuvres", "substeps", "0", "sim.substeps", ""),
        ("a1-follower-manoeuvres", "force_n", "60.0", "initial.force_n", ""),
        ("a1-follower-manoeuvres", "torque_nm", "41.0", "initial.torque_nm", ""),
        ("a1-follower-manoeuvres", "duration_s", "-1.0", "sim.duration_s", ""),
        ("a5-closed-loop-backward-pos", "k_per_s", "0.0", "leader.k_per_s", "> 0"),
        ("a5-closed-loop-backward-pos", "eigenvalues_per_s", "[-0.5, 0.5, -0.5]", "leader.eigenvalues_per_s", "< 0"),
        ("a5-closed-loop-backward-pos", "stop_bound_m", "0.0", "leader.stop_bound_m", ""),
        ("a5-closed-loop-backward-pos", "x_l_m", "0.9362", "initial.x_l_m", "Remark 2.18"),
        ("a2-open-loop-forward", "eigenvalues_per_s", "[-0.5, 0.0]", "leader.eigenvalues_per_s", ""),
        ("a2-open-loop-forward", "stop_epsilon_mps", "-0.01", "leader.stop_epsilon_mps", ""),
        ("a2-open-loop-forward", "x_l_m", "0.01", "initial.x_l_m", "ε"),
        ("a4-closed-loop-forward-pos", "max_compression_m", "2.0", "plant.max_compression_m", ""),
        ("a8-closed-loop-tracking", "k1_per_s", "0.0", "leader.k1_per_s", "> 0"),
        ("a8-closed-loop-tracking", "eigenvalues_per_m", "[-2.0, -2.0, 1.0]", "leader.eigenvalues_per_m", "< 0"),
        ("a8-closed-loop-tracking", "speed_x_mps", "-0.2", "leader.speed_x_mps", "> 0"),
        ("a8-closed-loop-tracking", "wavelength_m", "0.0", "leader.wavelength_m", "> 0"),
        ("a8-closed-loop-tracking", "start_x_m", "5000.0", "leader.start_x_m", "[-1000, 1000]"),
        (
            "a8-closed-loop-tracking",
            "bar_length_desired_m",
            "1.5",
            "leader.bar_length_desired_m",
            "bar_length_natural_m",
        ),
        ("a8-closed-loop-tracking", "theta_rad", "1.5707963", "initial.theta_rad", "(2.59)"),
    ];
    for (file, key, value, want_key, want_text) in cases {
        let text = mutate(file, key, value);
        let err = Scenario::parse(&text, file).expect_err(&format!("{file}: {key} = {value} was accepted"));
        assert_eq!(err.key(), Some(want_key), "{file}: {key} = {value}: {err}");
        let msg = err.to_string();
        assert!(msg.contains(want_key) && msg.contains(want_text), "{file}: message `{msg}` lacks `{want_text}`");
    }
}

#[test]
fn unknown_missing_and_mistyped_keys_are_refused_by_name() {
    let base = std::fs::read_to_string(scenario_path("a5-closed-loop-backward-pos")).unwrap();
    let unknown = base.replace("k_f_mps = 1.0", "k_f_mps = 1.0\nk_f_typo = 2.0");
    let e = Scenario::parse(&unknown, "x").unwrap_err().to_string();
    assert!(e.contains("k_f_typo"), "{e}");
    let missing = base.replace("k_f_mps = 1.0\n", "");
    let e = Scenario::parse(&missing, "x").unwrap_err().to_string();
    assert!(e.contains("k_f_mps"), "{e}");
    let typed = base.replace("k_f_mps = 1.0", "k_f_mps = \"fast\"");
    let e = Scenario::parse(&typed, "x").unwrap_err().to_string();
    assert!(e.contains("k_f_mps"), "{e}");
    let law = base.replace("law = \"closed-loop\"", "law = \"teleport\"");
    let e = Scenario::parse(&law, "x").unwrap_err().to_string();
    assert!(e.contains("teleport"), "{e}");
    // The tracking law's table refuses the same way.
    let base = std::fs::read_to_string(scenario_path("a8-closed-loop-tracking")).unwrap();
    for (from, to, want) in [
        ("wavelength_m = 6.0", "wavelength_m = 6.0\nwave_length_m = 2.0", "wave_length_m"),
        ("amplitude_m = 0.5\n", "", "amplitude_m"),
        // A mistyped value inside `[leader]` is refused at the table (serde reads the law's tag first),
        // as for the other laws.
        ("reverse = false", "reverse = \"yes\"", "expected a boolean"),
        // A closed-loop key does not belong in the tracking table.
        ("reverse = false", "reverse = false\nstop_bound_m = 0.01", "stop_bound_m"),
        // The reference must stay inside the leader's localisation range for the whole run.
        ("duration_s = 40.0", "duration_s = 10000.0", "reference reaches"),
    ] {
        assert!(base.contains(from), "{from}");
        let e = Scenario::parse(&base.replace(from, to), "x").unwrap_err().to_string();
        assert!(e.contains(want), "{from} -> {to}: {e}");
    }
}

#[test]
fn every_shipped_scenario_is_valid() {
    for n in MOBILE {
        load(n);
    }
}
