//! The endpoint parses `ToRobot`'s variant tags by hand (to decode a sensor frame without moving the
//! parameter-sized enum): the tags it expects must be the ones postcard writes.

use tacit_controllers::protocol::wire::ToRobot;
use tacit_controllers::Configure;

fn tag(m: &ToRobot<(), ()>) -> Vec<u8> {
    let mut buf = [0u8; 16];
    postcard::to_slice(m, &mut buf).expect("encodes").to_vec()
}

#[test]
fn to_robot_tags_are_configure_0_sensors_1_tick_2_hello_3() {
    let cfg = Configure { control_rate_hz: 1000.0, hold_ticks: 3, params: () };
    assert_eq!(tag(&ToRobot::Configure(cfg))[0], 0);
    assert_eq!(tag(&ToRobot::Sensors(())), [1]);
    assert_eq!(tag(&ToRobot::Tick), [2]);
    assert_eq!(tag(&ToRobot::Hello), [3]);
}
