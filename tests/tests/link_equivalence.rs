//! `inproc` and `bytes` give bit-identical traces on every shipped scenario.

use tacit_sim::{LinkKind, Simulation};
use tacit_tests::{first_difference, load, MOBILE};

#[test]
fn inproc_and_bytes_are_bit_identical_on_every_shipped_scenario() {
    for name in MOBILE {
        let sc = load(name);
        let mut a = Simulation::new(&sc, LinkKind::InProc).unwrap();
        let mut b = Simulation::new(&sc, LinkKind::Bytes).unwrap();
        if let Some((tick, diff)) = first_difference(&mut a, &mut b) {
            panic!("{name}: traces differ at tick {tick}:\n{diff}");
        }
    }
}
