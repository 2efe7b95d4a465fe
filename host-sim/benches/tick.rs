//! Timing on the host: one controller step, and one whole simulated tick (both controllers plus plant
//! integration) over `inproc` and `bytes`. Numbers are reported, never asserted.

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use std::path::Path;
use tacit_controllers::{Configure, Controller, Follower, FollowerSensors, Leader, LeaderSensors};
use tacit_sim::{LinkKind, Scenario, Simulation};

fn scenario(name: &str) -> Scenario {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenarios/mobile").join(format!("{name}.toml"));
    Scenario::load(&p).unwrap_or_else(|e| panic!("{e}"))
}

fn controllers(c: &mut Criterion) {
    let a5 = scenario("a5-closed-loop-backward-pos");
    let mut f = Follower::new();
    f.configure(&Configure { control_rate_hz: 20_000.0, hold_ticks: 20, params: a5.follower }).unwrap();
    let mut force = 10.05f32;
    c.bench_function("follower step", |b| {
        b.iter(|| {
            // Vary the input a little so nothing is hoisted out of the loop.
            force = if force > 10.09 { 10.01 } else { force + 1e-4 };
            black_box(f.step(black_box(&FollowerSensors { force_n: force, torque_nm: 0.01, ..Default::default() })))
        })
    });
    for name in ["a1-follower-manoeuvres", "a2-open-loop-forward", "a5-closed-loop-backward-pos"] {
        let sc = scenario(name);
        let mut l = Leader::new();
        l.configure(&Configure {
            control_rate_hz: sc.sim.control_rate_hz as f32,
            hold_ticks: sc.sim.hold_ticks,
            params: sc.leader,
        })
        .unwrap();
        let mut x = 3.0f32;
        c.bench_function(&format!("leader step ({})", sc.leader_law()), |b| {
            b.iter(|| {
                x = if x > 4.0 { 3.0 } else { x + 1e-4 };
                black_box(l.step(black_box(&LeaderSensors { x_m: x, y_m: 0.8, theta_rad: 0.25, phi_l_rad: 0.05 })))
            })
        });
    }
}

fn ticks(c: &mut Criterion) {
    let a5 = scenario("a5-closed-loop-backward-pos");
    for link in [LinkKind::InProc, LinkKind::Bytes] {
        let mut sim = Simulation::new(&a5, link).unwrap();
        c.bench_function(&format!("A5 tick ({})", link.name()), |b| {
            b.iter(|| match sim.step().unwrap() {
                Some(r) => {
                    black_box(r);
                }
                None => sim = Simulation::new(&a5, link).unwrap(),
            })
        });
    }
}

criterion_group!(benches, controllers, ticks);
criterion_main!(benches);
